"""Episodes: schema, determinism, and instability detection."""

import numpy as np
import pytest

from cablefx.config import CableSpec, SimulationError
from cablefx.sim.config import SimSettings, get_preset
from cablefx.sim.episode import run_episode


@pytest.fixture(scope="module")
def short():
    return get_preset("quick").replace(
        episode_duration=1.0,
        sim=SimSettings(settle_time=0.2),
        cable=CableSpec(n_segments=20),
    )


def test_episode_follows_the_schema_and_is_deterministic(short):
    a = run_episode(short, 3)
    a.validate(21)
    assert a.arrays["time"].shape == (20,)
    b = run_episode(short, 3)
    for k in a.arrays:
        np.testing.assert_array_equal(a.arrays[k], b.arrays[k])
    c = run_episode(short, 4)
    assert not np.array_equal(a.arrays["node_pos"], c.arrays["node_pos"])
    assert a.meta["n_frames"] == 20 and a.meta["index"] == 3


def test_sensors_only_before_records_record_the_same_data(short, monkeypatch):
    import mujoco

    import cablefx.sim.episode as episode

    gated = run_episode(short, 3)
    monkeypatch.setattr(episode, "SENSORS_EVERY_STEP", True)
    every = run_episode(short, 3)
    for k in gated.arrays:
        np.testing.assert_array_equal(gated.arrays[k], every.arrays[k])
    # and the cached model is left with its sensors on
    scene = episode._scene(short.cable, short.sim)
    assert not scene.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_SENSOR
    assert scene.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ISLAND


def test_recorded_wrench_is_plausible(short):
    r = run_episode(short, 0).arrays
    f = np.linalg.norm(r["wrench"][:, :3], axis=1)
    # a 1.5 kg cable clamped at both ends: the gripper carries a sizeable share of its weight
    assert 2.0 < f.mean() < 40.0
    # the gripper clamp is node 0, and the robot tracks its reference closely
    np.testing.assert_allclose(r["node_pos"][:, 0], r["clamp_pos"], atol=1e-9)
    assert np.max(np.abs(r["q"] - r["q_ref"])) < 0.05
    # the wrist sensor sees gripper weight (0.9 kg) on top of the cable
    assert np.mean(r["wrist_wrench"][:, 2] - r["wrench"][:, 2]) == pytest.approx(
        -0.9 * 9.81, abs=1.5
    )


def test_unstable_physics_is_detected(short):
    # no armature and a far too stiff cable at 1 kHz: the zig-zag mode explodes
    bad = short.replace(
        cable=CableSpec(n_segments=20, bend_stiffness=500.0, twist_stiffness=500.0, damping=0.0),
        sim=SimSettings(cable_armature=0.0, settle_time=0.2),
    )
    with pytest.raises(SimulationError, match="unstable"):
        run_episode(bad, 0)

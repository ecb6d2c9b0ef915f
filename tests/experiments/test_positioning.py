"""Positioning benchmark in MuJoCo: torque limits, refused states, steady error, and a
measurement path for drsmc that only ever sees measured feature points (the 10 Hz white-noise
source here; the camera sources in test_feature_sources.py)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from cablefx.config.errors import ConfigError, SimulationError
from cablefx.config.robot import UR5E
from cablefx.experiments.control_estimators import ConstantEstimator
from cablefx.experiments.feature_sources import WhiteNoiseSource
from cablefx.experiments.positioning import PositioningBench, PositioningTask
from cablefx.sim.scene import Scene

# One 0.27 m move and a short hold: a few thousand ticks per run.
SHORT = PositioningTask(targets=((0.45, -0.15, 0.35),), hold=0.8, initial_hold=0.1, settle_time=0.3)


@pytest.fixture(scope="module")
def free_bench():
    return PositioningBench(SHORT, cable=False)


@pytest.fixture(scope="module")
def cable_bench():
    return PositioningBench(SHORT, cable=True, source="white")


def test_reference_moves_at_the_requested_average_speed(free_bench):
    seg = free_bench.ref.segments[0]
    duration = seg["t_arrive"] - seg["t_move"]
    assert seg["length"] / duration == pytest.approx(0.8, rel=0.01)
    # the reference's clamp orientation is tool down all along, and it ends on the target
    assert np.linalg.norm(free_bench.ref.pos[-1] - np.array(SHORT.targets[0])) < 1e-8
    assert np.abs(free_bench.ref.qd[-1]).max() == 0.0


def test_torque_scene_has_motors_at_the_torque_limits_and_no_gravcomp(cable_bench):
    m = cable_bench.scene.model
    assert m.nu == 6
    np.testing.assert_allclose(m.actuator_ctrlrange[:, 1], UR5E.torque_limit)
    assert not m.jnt_actgravcomp.any() and not m.body_gravcomp.any()


def test_torque_limits_respected_in_the_mujoco_loop(cable_bench):
    limit = 0.3 * UR5E.torque_limit  # tight enough that the move saturates
    run = cable_bench.run("drsmc-nomodel", torque_limit=limit)
    assert np.isclose(np.abs(run.tau), limit).any()  # it did saturate
    assert (np.abs(run.tau) <= limit + 1e-12).all()
    # MuJoCo clips whatever reaches the motors at the real limits
    d = cable_bench.scene.data
    cable_bench.scene.apply_torque(np.full(6, 1e4))
    mujoco.mj_forward(cable_bench.scene.model, d)
    np.testing.assert_allclose(d.actuator_force, UR5E.torque_limit)


def test_non_finite_state_is_refused(free_bench):
    saved = free_bench._qpos.copy()
    try:
        free_bench._qpos[free_bench.scene.robot_qpos_index[2]] = np.nan
        with pytest.raises(SimulationError, match="non-finite"):
            free_bench.run("pid")
    finally:
        free_bench._qpos[:] = saved


def test_short_run_without_cable_reaches_a_small_steady_error(free_bench):
    run = free_bench.run("drsmc-nomodel")
    m = run.metrics[0]
    assert m["steady_error_mm"] < 0.01
    assert np.isfinite(m["settling_time_s"]) and m["settling_time_s"] < 0.5


def test_drsmc_needs_an_estimator(cable_bench):
    with pytest.raises(ConfigError, match="estimator"):
        cable_bench.run("drsmc")


def test_white_noise_source_noise_and_drops(cable_bench):
    src = WhiteNoiseSource(noise=0.005, drop=0.1, rate=10.0)
    src.start(cable_bench.scene, [0, 10, 25, 40, 50], seed=1)
    true = cable_bench.scene.data.xpos[cable_bench.scene.node_body_ids[[0, 10, 25, 40, 50]]]
    frames = []
    for k in range(4000):
        src._next = 0.0  # a frame at every call: the statistics need many
        frames.append(src.poll(k, 0.0).positions - true)
    frames = np.array(frames)
    lost = np.isnan(frames[..., 0])
    assert not lost[:, 0].any()  # the gripper node is never dropped
    assert lost[:, 1:].mean() == pytest.approx(0.1, abs=0.01)
    assert np.nanstd(frames) == pytest.approx(0.005, rel=0.03)


def test_drsmc_sees_only_noisy_10hz_measurements_never_the_true_wrench(cable_bench, monkeypatch):
    def forbidden(self):
        raise AssertionError("drsmc's measurement path read the simulator's cable wrench")

    monkeypatch.setattr(Scene, "cable_wrench", forbidden)
    est = ConstantEstimator([1.0, 2.0, -3.0, 0.1, 0.2, 0.0], node_indices=(0, 12, 25, 38, 50))
    run = cable_bench.run("drsmc", estimator=est, seed=3)
    times = np.array([c[0] for c in est.calls])
    np.testing.assert_allclose(np.diff(times), 0.1, atol=1e-9)  # 10 Hz
    assert times[0] == 0.0 and len(times) == int(run.t[-1] / 0.1) + 1
    pts = np.array([c[1] for c in est.calls])
    assert not np.isnan(pts[:, 0]).any()
    # node 0 is the clamp origin: measured minus true clamp position is the 5 mm noise
    ticks = np.round(times / 0.001).astype(int)
    resid = pts[:, 0] - run.pos[ticks]
    assert 0.002 < resid.std() < 0.009 and np.abs(resid.mean(axis=0)).max() < 0.004
    # consecutive frames differ (fresh noise each time), and the wrench handed over is the output
    assert not np.allclose(pts[0, 0], pts[1, 0])
    np.testing.assert_allclose(run.wrench[ticks[1]], est.wrench)


def test_oracle_gets_the_true_wrench_every_tick(cable_bench):
    run = cable_bench.run("drsmc-oracle")
    w = run.wrench[10:]
    assert np.isfinite(w).all() and np.abs(np.diff(w[:200], axis=0)).max() > 0


def test_cable_scene_sags_pid_but_not_drsmc_oracle(cable_bench):
    pid = cable_bench.run("pid").metrics[0]["steady_error_mm"]
    oracle = cable_bench.run("drsmc-oracle", wrench_filter=0.0, wrench_filter_hold=0.0)
    assert pid > 0.1
    assert oracle.metrics[0]["steady_error_mm"] < 0.01


class _Recorder(ConstantEstimator):
    """A stand-in trained on the twist or with the tool axis: ``step`` requires that one
    keyword (``twist=`` or ``orientation=``) and records what it was given."""

    def __init__(self, needs: str) -> None:
        super().__init__([0.0] * 6, node_indices=(0, 12, 25, 38, 50))
        self.gripper_velocity = "twist" if needs == "twist" else "difference"
        self.tool_axis = needs == "orientation"
        self.needs, self.seen = needs, []

    def step(self, t, positions, *, frame_time, **given):
        self.seen.append(np.asarray(given[self.needs], float).copy())
        return super().step(t, positions, frame_time=frame_time)


def test_twist_run_gets_the_clamp_twist_with_every_frame(cable_bench):
    est = _Recorder("twist")
    run = cable_bench.run("drsmc", estimator=est, seed=3)
    tw = np.array(est.seen)
    assert tw.shape == (len(est.calls), 6) and np.isfinite(tw).all()
    # The linear part is the clamp's velocity: compare with the logged clamp path.
    ticks = np.round(np.array([c[0] for c in est.calls]) / 0.001).astype(int)[1:-1]
    v = (run.pos[ticks + 1] - run.pos[ticks - 1]) / 0.002
    assert np.abs(v).max() > 0.1  # the move is in there
    np.testing.assert_allclose(tw[1:-1, :3], v, atol=0.02)


def test_tool_axis_run_gets_the_clamp_rotation_with_every_frame(cable_bench):
    from cablefx.sim.trajectory import DOWN

    est = _Recorder("orientation")
    cable_bench.run("drsmc", estimator=est, seed=3)
    r = np.array(est.seen)
    assert r.shape == (len(est.calls), 3, 3)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape),
                               atol=1e-9)  # fmt: skip
    # The move holds the tool down (the reference's orientation): the clamp's +x axis.
    np.testing.assert_allclose(r[:, :, 0], np.broadcast_to(DOWN[:, 0], (len(r), 3)), atol=0.05)

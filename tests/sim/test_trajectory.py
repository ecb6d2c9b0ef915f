import numpy as np
import pytest

from cablefx.robot.kinematics import clamp_pose
from cablefx.sim.config import TrajectoryConfig
from cablefx.sim.trajectory import chaotic_orbit, clamp_path, joint_trajectory


@pytest.mark.parametrize("system", ["lorenz", "chen", "logistic"])
def test_orbits_are_bounded_and_deterministic(system):
    a = chaotic_orbit(system, 3000, np.random.default_rng(1))
    b = chaotic_orbit(system, 3000, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a) <= 1.3) and a.std(axis=0).min() > 0.1


def test_clamp_path_stays_in_the_workspace():
    cfg = TrajectoryConfig()
    _, p, rot = clamp_path(cfg, 10.0, 0.3, np.random.default_rng(2))
    lo = np.asarray(cfg.center) - 1.3 * np.asarray(cfg.half_size) - 1e-9
    hi = np.asarray(cfg.center) + 1.3 * np.asarray(cfg.half_size) + 1e-9
    assert np.all(p >= lo) and np.all(p <= hi)
    # the tool axis stays within the tilt of straight down
    down = np.array([0, 0, -1.0])
    angles = np.arccos(np.clip(rot[:, :, 0] @ down, -1, 1))
    assert angles.max() <= np.sqrt(2) * cfg.tilt + 1e-6


def test_joint_trajectory_respects_limits_and_tracks_the_path():
    cfg = TrajectoryConfig()
    tr = joint_trajectory(cfg, 6.0, 1.0, np.random.default_rng(3))
    assert np.abs(tr.qd).max() <= 1.005 * cfg.max_joint_velocity
    acc = np.diff(tr.qd, axis=0) / 0.001
    assert np.abs(acc).max() <= 1.05 * cfg.max_joint_acceleration
    assert tr.time_scale >= 1.0 and 0.05 < tr.clamp_speed < 1.0
    p = np.array([clamp_pose(q)[:3, 3] for q in tr.q[::500]])
    assert np.all(np.abs(p - np.asarray(cfg.center)) <= 1.3 * np.asarray(cfg.half_size) + 0.01)

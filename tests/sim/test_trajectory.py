import numpy as np
import pytest

from cablefx.robot.kinematics import clamp_pose
from cablefx.sim.config import TrajectoryConfig
from cablefx.sim.trajectory import chaotic_orbit, clamp_path, joint_trajectory, path_ik


@pytest.mark.parametrize("system", ["lorenz", "chen", "logistic"])
def test_orbits_are_bounded_and_deterministic(system):
    a = chaotic_orbit(system, 3000, np.random.default_rng(1))
    b = chaotic_orbit(system, 3000, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a) <= 1.3) and a.std(axis=0).min() > 0.1


@pytest.mark.parametrize("system", ["lorenz", "chen", "logistic"])
def test_clamp_path_stays_in_the_workspace(system):
    cfg = TrajectoryConfig(system=system)
    path = clamp_path(cfg, 10.0, np.random.default_rng(2))
    assert path.s[-1] >= 10.0 - 1e-9
    # arc-length grid: successive points ARC_STEP apart (chords are shorter in tight turns)
    step = np.linalg.norm(np.diff(path.pos, axis=0), axis=1) / (path.s[1] - path.s[0])
    assert abs(np.median(step) - 1) < 0.002 and 0.85 < step.min() and step.max() < 1.005
    # B-spline convex hull: inside the box mapped from [-1.3, 1.3]^3
    lo = np.asarray(cfg.center) - 1.3 * np.asarray(cfg.half_size) - 1e-9
    hi = np.asarray(cfg.center) + 1.3 * np.asarray(cfg.half_size) + 1e-9
    assert np.all(path.pos >= lo) and np.all(path.pos <= hi)
    # the tool axis stays within the tilt of straight down
    angles = np.arccos(np.clip(path.rot[:, :, 0] @ np.array([0, 0, -1.0]), -1, 1))
    assert angles.max() <= np.sqrt(2) * cfg.tilt + 1e-6


def test_path_ik_reaches_every_pose():
    path = clamp_path(TrajectoryConfig(), 5.0, np.random.default_rng(4))
    q = path_ik(path)
    for k in range(0, len(q), 50):
        pose = clamp_pose(q[k])
        np.testing.assert_allclose(pose[:3, 3], path.pos[k], atol=1e-9)
        np.testing.assert_allclose(pose[:3, :3], path.rot[k], atol=1e-9)
    assert np.abs(np.diff(q, axis=0)).max() < 0.2  # one continuous branch


def test_joint_trajectory_respects_limits_and_tracks_the_path():
    cfg = TrajectoryConfig()
    tr = joint_trajectory(cfg, 6.0, 1.0, np.random.default_rng(3))
    assert np.abs(tr.qd).max() <= 1.005 * cfg.max_joint_velocity
    acc = np.diff(tr.qd, axis=0) / 0.001
    limit = np.array([cfg.max_joint_acceleration] * 3 + [cfg.max_wrist_acceleration] * 3)
    assert np.all(np.abs(acc).max(axis=0) <= 1.05 * limit)
    # the reference's own velocity is the derivative of its positions
    np.testing.assert_allclose(np.gradient(tr.q, 0.001, axis=0)[1:-1], tr.qd[1:-1], atol=2e-3)
    assert tr.time_scale >= 1.0 and 0.05 < tr.clamp_speed < 1.1
    np.testing.assert_allclose(tr.qd[0], 0.0, atol=1e-6)  # starts from rest (settled scene)
    p = np.array([clamp_pose(q)[:3, 3] for q in tr.q[::500]])
    assert np.all(np.abs(p - np.asarray(cfg.center)) <= 1.3 * np.asarray(cfg.half_size) + 0.01)

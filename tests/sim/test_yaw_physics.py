"""The simulated cable's physics is invariant under turns about the vertical (what
cablefx.models.augment.YawAugment relies on).

A bare clamp moves along a path from a generic start with the fixture off to one side; then
the whole scene (start, path, fixture) turned about the world z axis moves along the turned
path, its fixture pose turned too. The second run's wrenches, turned back, must be the first
run's: the initial shape and the dynamics turn with the scene (gravity is along -z). (The
fixture's pose is turned by hand: under the default "fixed" rule it keeps its world orientation,
which does not turn with a scene; the "untwisted" rule's pose does, tests/sim/test_initial_twist.)
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from tests.sim.clamp_paths import wobble

from cablefx.sim.config import get_preset
from cablefx.sim.episode import fixture_pose
from cablefx.sim.scene import Scene

FIXTURE = np.array([0.35, -0.12, -0.3])
#: A start with the cable's way out (the clamp's x axis) tilted off the vertical planes.
_A, _B = 0.4, 2.0
START = (
    np.array([[np.cos(_A), -np.sin(_A), 0], [np.sin(_A), np.cos(_A), 0], [0, 0, 1]])
    @ np.array([[np.cos(_B), 0, np.sin(_B)], [0, 1, 0], [-np.sin(_B), 0, np.cos(_B)]])
    @ np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])
)


def _yaw(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _clamp_poses(cfg, R: np.ndarray) -> list[np.ndarray]:
    """1 kHz clamp poses: a 3-D wobble with tilts about x and y, the scene turned by R."""
    poses = wobble(cfg, START)
    for pose in poses:
        pose[:3, :3], pose[:3, 3] = R @ pose[:3, :3], R @ pose[:3, 3]
    return poses


def _fixture(scene: Scene, cfg) -> np.ndarray:
    """The fixture pose of the unturned scene (default rule, a 0.1 rad roll)."""
    mujoco.mj_resetData(scene.model, scene.data)
    scene.set_clamp_pose(_clamp_poses(cfg, np.eye(3))[0])
    mujoco.mj_kinematics(scene.model, scene.data)
    return fixture_pose(scene, FIXTURE, 0.1)


def _run(scene: Scene, cfg, R: np.ndarray, fixture: np.ndarray) -> np.ndarray:
    """The cable wrench at the record rate, turned back by R^T."""
    every, settle = cfg.sim.steps_per_record, int(round(0.5 / cfg.sim.timestep))
    poses = _clamp_poses(cfg, R)
    m, d = scene.model, scene.data
    mujoco.mj_resetData(m, d)
    scene.set_clamp_pose(poses[0])
    mujoco.mj_kinematics(m, d)
    pose = fixture.copy()
    pose[:3, :3], pose[:3, 3] = R @ fixture[:3, :3], R @ fixture[:3, 3]
    scene.set_fixture_pose(pose)
    scene.shape_cable()
    scene.step(settle)
    w = scene.follow_clamp(poses, every)
    return np.concatenate([w[:, :3] @ R, w[:, 3:] @ R], axis=1)  # each row turned by R^T


@pytest.mark.parametrize("theta", [0.7, np.pi / 2, -2.5])
def test_the_turned_scene_gives_the_turned_wrench(theta):
    cfg = get_preset("quick")
    scene = Scene(cfg.cable, cfg.sim, robot=None)
    fixture = _fixture(scene, cfg)
    w = _run(scene, cfg, np.eye(3), fixture)
    back = _run(scene, cfg, _yaw(theta), fixture)
    f_scale = np.linalg.norm(w[:, :3], axis=1).mean()
    t_scale = np.linalg.norm(w[:, 3:], axis=1).mean()
    # The wrench is far from turning into itself: the test can tell a turned scene apart ...
    turned = np.concatenate([w[:, :3] @ _yaw(theta).T, w[:, 3:] @ _yaw(theta).T], axis=1)
    assert np.abs(turned[:, :2] - w[:, :2]).max() > 0.05 * f_scale
    # ... and the turned scene reproduces the turned wrench, to rounding.
    print(f"theta {theta:.3f}: max |dF| {np.abs(back[:, :3] - w[:, :3]).max() / f_scale:.2e} "
          f"|dT| {np.abs(back[:, 3:] - w[:, 3:]).max() / t_scale:.2e} of the means")  # fmt: skip
    assert np.abs(back[:, :3] - w[:, :3]).max() < 1e-4 * f_scale
    assert np.abs(back[:, 3:] - w[:, 3:]).max() < 1e-4 * t_scale


def test_follow_clamp_refuses_a_bad_stride():
    from cablefx.config.errors import ConfigError

    cfg = get_preset("quick")
    scene = Scene(cfg.cable, cfg.sim, robot=None)
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ConfigError, match="every"):
            scene.follow_clamp([np.eye(4)], bad)

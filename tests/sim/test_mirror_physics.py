"""The simulated cable obeys mirror-symmetric physics (what cablefx.data.mirror relies on).

A bare clamp starts from a state that is its own mirror image (clamp and fixture in the
y = 0 plane, the cable untwisted in it) and moves along a path that breaks the symmetry, then
along the mirror image of that path. The second run's wrenches, mirrored back, must be the
first run's.
"""

from __future__ import annotations

import mujoco
import numpy as np
from tests.sim.clamp_paths import wobble

from cablefx.data.mirror import mirror_episode
from cablefx.sim.config import get_preset
from cablefx.sim.episode import fixture_pose
from cablefx.sim.scene import Scene

M = np.diag([1.0, -1.0, 1.0])
#: A start whose initial shape (sim.initial_shape) lies in the y = 0 plane: the clamp's x axis
#: (the cable's way out) up and back, about y only, the fixture behind it. Starts that need
#: the shape's sideways bulge are not their own mirror images (the bulge side is a choice).
_B = 2.0
START = np.array([[np.cos(_B), 0, np.sin(_B)], [0, 1, 0], [-np.sin(_B), 0, np.cos(_B)]]) @ (
    np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])
)
FIXTURE = np.array([-0.3, 0.0, -0.3])


def _clamp_poses(cfg, mirrored: bool) -> list[np.ndarray]:
    """1 kHz clamp poses: a 3-D wobble with tilts about x and y, from a y = 0 start."""
    poses = wobble(cfg, START)
    if mirrored:
        for pose in poses:
            pose[:3, :3], pose[:3, 3] = M @ pose[:3, :3] @ M, M @ pose[:3, 3]
    return poses


def _run(scene: Scene, poses: list[np.ndarray], every: int, settle: int) -> np.ndarray:
    m, d = scene.model, scene.data
    mujoco.mj_resetData(m, d)
    scene.set_clamp_pose(poses[0])
    mujoco.mj_kinematics(m, d)
    scene.set_fixture_pose(fixture_pose(scene, FIXTURE, 0.0))
    scene.shape_cable()
    assert np.abs(scene.node_positions()[:, 1]).max() < 1e-9  # its own mirror image
    scene.step(settle)
    return scene.follow_clamp(poses, every)


def test_the_mirrored_motion_gives_the_mirrored_wrench():
    cfg = get_preset("quick")
    scene = Scene(cfg.cable, cfg.sim, robot=None)
    every, settle = cfg.sim.steps_per_record, int(round(0.5 / cfg.sim.timestep))
    w = _run(scene, _clamp_poses(cfg, False), every, settle)
    back = mirror_episode({"wrench": _run(scene, _clamp_poses(cfg, True), every, settle)})
    f_scale = np.linalg.norm(w[:, :3], axis=1).mean()
    t_scale = np.linalg.norm(w[:, 3:], axis=1).mean()
    # The motion breaks the symmetry: the wrench is far from its own mirror image ...
    own = mirror_episode({"wrench": w})["wrench"]
    assert np.abs(own[:, 1] - w[:, 1]).max() > 0.05 * f_scale
    # ... and the mirrored motion reproduces its mirror image to rounding.
    assert np.abs(back["wrench"][:, :3] - w[:, :3]).max() < 1e-4 * f_scale
    assert np.abs(back["wrench"][:, 3:] - w[:, 3:]).max() < 1e-4 * t_scale

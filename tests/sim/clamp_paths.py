"""Clamp paths shared by the simulator's symmetry tests (mirror, turns about the vertical)."""

from __future__ import annotations

import numpy as np

#: Seconds of motion.
MOTION_S = 1.5


def wobble(cfg, start: np.ndarray) -> list[np.ndarray]:
    """1 kHz clamp poses (4, 4): a 3-D wobble of the position with tilts about x and y applied
    to the ``start`` orientation (3, 3); new arrays, free to be transformed in place."""
    t = np.arange(int(MOTION_S / cfg.sim.timestep)) * cfg.sim.timestep
    w = 2 * np.pi * 0.5
    pos = np.stack([0.45 + 0.06 * np.sin(w * t), 0.1 * np.sin(1.3 * w * t),
                    0.35 + 0.05 * np.sin(0.7 * w * t)], axis=1)  # fmt: skip
    poses = []
    for p, a, b in zip(pos, 0.3 * np.sin(w * t), 0.2 * np.sin(1.7 * w * t), strict=True):
        rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
        pose = np.eye(4)
        pose[:3, :3], pose[:3, 3] = rx @ ry @ start, p
        poses.append(pose)
    return poses

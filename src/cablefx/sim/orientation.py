"""Tool orientations drawn independently of the path (plain NumPy/SciPy).

The tool's +x axis (the cable's way out of the clamp) points straight down, tilted by an angle
about world x and another about world y, and spun about its own axis (yaw). The three angles
are three independent random processes over the path's arc length: knots every
``orientation_spacing`` m, each angle drawn uniformly in its range, joined by a clamped cubic
B-spline (C2, so joint accelerations stay continuous; by the convex-hull property the angles
never leave their ranges). See docs/trajectories.md, "Orientation".
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline

from cablefx.sim.config import TrajectoryConfig

# Clamp x axis straight down, y along world +y, z = x cross y = world +x ... (right-handed).
#: Inner edge of the band an edge-held tilt axis keeps to, as a fraction of the tilt range
#: (0.6 x 24 deg = 14.4 deg: the frames sit at 15-24 deg, where uniform knots rarely go).
EDGE_BAND = 0.6
DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def axis_rotation(angle: np.ndarray, axis: int) -> np.ndarray:
    """Rotations (K, 3, 3) by ``angle`` (K,), rad, about the coordinate axis 0 (x) or 1 (y)."""
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros((len(c), 3, 3))
    r[:, axis, axis] = 1.0
    i, j = (1, 2) if axis == 0 else (2, 0)  # cyclic order keeps the sign pattern one formula
    r[:, i, i], r[:, j, j], r[:, i, j], r[:, j, i] = c, c, -s, s
    return r


def tool_rotation(tilt_x: np.ndarray, tilt_y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Tool rotations (K, 3, 3): DOWN tilted about world x then y, spun about its own axis.

    Parameters
    ----------
    tilt_x, tilt_y, yaw : ndarray (K,)
        rad.
    """
    rx, ry, rspin = (axis_rotation(a, k) for a, k in ((tilt_x, 0), (tilt_y, 1), (yaw, 0)))
    return rx @ ry @ DOWN @ rspin


def tool_angles(rot: np.ndarray) -> np.ndarray:
    """Inverse of :func:`tool_rotation`: (tilt_x, tilt_y, yaw) (K, 3), rad, of rotations (K, 3, 3).

    The tool axis of ``Rx(a) Ry(b) DOWN`` is (-sin b, cos b sin a, -cos b cos a), which gives
    a and b; the yaw is what remains after undoing the tilt.
    """
    axis = rot[:, :, 0]
    ty = np.arcsin(np.clip(-axis[:, 0], -1.0, 1.0))
    tx = np.arctan2(axis[:, 1], -axis[:, 2])
    spin = np.swapaxes(tool_rotation(tx, ty, np.zeros_like(tx)), 1, 2) @ rot
    return np.stack([tx, ty, np.arctan2(spin[:, 2, 1], spin[:, 1, 1])], axis=1)


def _knots(cfg: TrajectoryConfig, n: int, rng: np.random.Generator) -> np.ndarray:
    """Knot angles (n, 3): tilt x, tilt y, yaw, rad, independent uniform draws (a tilt axis
    may keep to the edge of its range for the episode, see ``TrajectoryConfig.tilt_edge``)."""
    if cfg.tilt_floor > 0:
        # edge of the range: |tilt| in [floor, 1] x tilt, one sign per axis and episode (a sign
        # change inside would pass through the middle the held-out test wants to avoid)
        sign = rng.choice([-1.0, 1.0], size=2)
        tilt = sign * cfg.tilt * rng.uniform(cfg.tilt_floor, 1.0, (n, 2))
    elif cfg.tilt_edge > 0:
        # per axis and episode, with probability tilt_edge the knots keep to the outer band
        # [EDGE_BAND, 1] x tilt on one side: uniform knots reach the edge of the range in ~2 % of
        # the frames only (the spline averages neighbouring knots), a held tilt is a real use
        edge = rng.uniform(size=2) < cfg.tilt_edge
        sign = rng.choice([-1.0, 1.0], size=2)
        band = sign * rng.uniform(EDGE_BAND, 1.0, (n, 2))
        tilt = cfg.tilt * np.where(edge, band, rng.uniform(-1.0, 1.0, (n, 2)))
    else:
        tilt = cfg.tilt * rng.uniform(-1.0, 1.0, (n, 2))
    return np.hstack([tilt, cfg.yaw * rng.uniform(-1.0, 1.0, (n, 1))])


def orientation_along(cfg: TrajectoryConfig, s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Tool rotations (N, 3, 3) along arc length ``s`` (N,), m, non-decreasing from 0.

    Independent of the path's shape: only its length enters (so the tool turns while the
    clamp moves and holds still while it rests).
    """
    s = np.asarray(s, dtype=float)
    n_span = max(1, int(np.ceil(s[-1] / cfg.orientation_spacing)))
    ctrl = _knots(cfg, n_span + 3, rng)
    knots = np.concatenate([[0.0] * 3, np.arange(n_span + 1.0), [float(n_span)] * 3])
    u = np.clip(s / cfg.orientation_spacing, 0.0, n_span)
    ang = BSpline(knots, ctrl, 3)(u)
    return tool_rotation(ang[:, 0], ang[:, 1], ang[:, 2])

"""What a measurement makes of the true node states, at load time.

Measurement noise, missing points and re-derived velocities (:func:`apply_measurement`), or
what a camera saw (:func:`apply_camera`), applied to one decoded episode in place and
deterministically from the load's seed, so that one clean data set serves every noise level.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

# Node 0 sits in the gripper clamp: its pose comes from the robot's joint encoders and forward
# kinematics, not from the camera, so it is neither noisy nor ever missing.
KNOWN_NODES = (0,)

# Independent random streams per purpose, so that e.g. the split does not change with the noise
# level and the missing-point pattern is the same at every noise level.
_STREAM_SPLIT, _STREAM_NOISE, _STREAM_MISSING, _STREAM_CAMERA = 0, 1, 2, 3


def derive_velocities(pos: np.ndarray, t: np.ndarray, scheme: str = "backward") -> np.ndarray:
    """Velocities from positions by finite differences along time.

    Parameters
    ----------
    pos : ndarray, shape (T, N, 3)
        Positions, m (NaN where missing).
    t : ndarray, shape (T,)
        Frame times, s.
    scheme : {'backward', 'central'}
        'backward' is the paper's ``v(t) = (p(t) - p(t - dt)) / dt`` (eq. 4), with frame 0 taking
        the forward difference; 'central' is second-order central differences (one-sided at the
        ends), which amplify noise less.

    Returns
    -------
    ndarray, shape (T, N, 3)
        m/s; NaN wherever a position used is missing.
    """
    if len(t) < 2:
        return np.full_like(pos, np.nan)
    if scheme == "central":
        return np.gradient(pos, t, axis=0)
    vel = np.empty_like(pos)
    vel[1:] = np.diff(pos, axis=0) / np.diff(t)[:, None, None]
    vel[0] = vel[1]
    return vel


def apply_measurement(
    ep: dict[str, np.ndarray],
    index: int,
    noise_mm: float,
    missing: float,
    seed: int,
    velocity_filter: str | None,
) -> dict[str, np.ndarray]:
    """Apply noise / missing points / re-derived velocities to one episode (in place).

    Noise is ``noise_mm * z / 1000`` m with ``z`` standard normal drawn from
    ``default_rng([seed, 1, index])``; a node-frame is missing (NaN position) with probability
    ``missing`` from ``default_rng([seed, 2, index])``. The nodes in ``KNOWN_NODES`` are exempt.
    """
    pos = ep["node_pos"]
    n_t, n = pos.shape[:2]
    measured = np.ones(n, dtype=bool)
    measured[list(KNOWN_NODES)] = False
    if noise_mm > 0:
        z = np.random.default_rng([seed, _STREAM_NOISE, index]).standard_normal(pos.shape)
        pos[:, measured] += (noise_mm * 1e-3) * z[:, measured]
    mask = None
    if missing > 0:
        mask = np.random.default_rng([seed, _STREAM_MISSING, index]).random((n_t, n)) < missing
        mask[:, ~measured] = False
        pos[mask] = np.nan
    if "node_vel" in ep:
        vel = ep["node_vel"]
        if velocity_filter != "simulator":
            derived = derive_velocities(pos, ep["time"], velocity_filter or "backward")
            vel[:, measured] = derived[:, measured]
        elif mask is not None:
            vel[mask] = np.nan
    return ep


def apply_camera(ep: dict[str, np.ndarray], camera_nodes: Sequence[int]) -> dict[str, np.ndarray]:
    """Replace the true node states by what the camera measured (in place).

    The cube nodes take ``camera_pos`` (NaN where not detected); the clamped end nodes (node 0
    in the gripper, the last node in the fixture) keep their true states, known from the robot
    and fixture poses; every other node becomes NaN (nothing measures it). Velocities of the
    cube nodes are backward differences over the *camera* timestamps, since consecutive records
    can report frames 1/30 s or 2/30 s apart.

    Parameters
    ----------
    ep : dict
        Needs ``node_pos`` (T, N, 3) m, ``camera_pos`` (T, M, 3) m, ``camera_time`` (T,) s;
        ``node_vel`` (T, N, 3) m/s when loaded.
    camera_nodes : sequence of int
        The M cube nodes.
    """
    pos = ep["node_pos"]
    n = pos.shape[1]
    nodes = list(camera_nodes)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    cam = ep["camera_pos"]
    pos[:, ~keep] = np.nan
    pos[:, nodes] = cam
    # The capture time of the measured points: the feature path differences over it.
    ep["frame_time"] = np.asarray(ep["camera_time"], dtype=np.float64)
    if "node_vel" in ep:
        vel = ep["node_vel"]
        vel[:, ~keep] = np.nan
        tc = ep["camera_time"]
        v = np.full_like(cam, np.nan)
        if len(tc) > 1:
            dt = np.diff(tc)
            with np.errstate(invalid="ignore", divide="ignore"):
                v[1:] = np.diff(cam, axis=0) / dt[:, None, None]
            # A repeated frame (camera slower than the records) carries the last velocity.
            for k in np.flatnonzero(~(dt > 0)):
                v[k + 1] = v[k]
            v[0] = v[1]
        vel[:, nodes] = v
    return ep

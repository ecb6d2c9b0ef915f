"""The mirror image of an episode: the same physics seen in a mirror through the y = 0 plane.

The cable, the gripper and the fixture obey mirror-symmetric laws (gravity along −z lies in
the mirror plane; the cable's bending and twisting stiffness are isotropic; nothing collides),
so the mirror image of a recorded episode is itself a physical episode: the clamp moving along
the mirrored path, the cable in the mirrored shape, the wrench mirrored. Measured in the
simulator (docs/trajectories.md, "Mirror images as training data"): a bare clamp driven along a
recorded path and along its mirror image gives wrenches that agree to 1e-6 N once the two
starting shapes' transients have decayed, against 1e-6 N between two runs whose fixtures
differ by 1e-7 m.

How each kind of quantity maps, with M = diag(1, −1, 1):

* points and their velocities, forces, linear velocities (polar vectors): v → M v;
* torques and angular velocities (axial vectors): w → −M w;
* orientations: R → M R M, i.e. the quaternion (w, x, y, z) → (w, −x, y, −z).

Only the y = 0 plane of the robot base frame is offered: it is the symmetry plane of the
generator's default workspace, fixture and tilt ranges (all centred on y = 0), so the mirror
images are drawn from the training distribution itself. For other set-ups the images are
still physical but widen the distribution (``train`` records that ``mirror`` was used).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from cablefx.config.errors import DataError

_M = np.array([1.0, -1.0, 1.0])
_QUAT = np.array([1.0, -1.0, 1.0, -1.0])
#: Per-frame columns that mirror as points / polar vectors (last axis 3).
POLAR = ("node_pos", "node_vel", "clamp_pos", "fixture_pos")
#: Columns of 6 that are [polar (3); axial (3)]: twists [v; ω] and wrenches [F; T].
POLAR_AXIAL = ("wrench", "fixture_wrench", "wrist_wrench", "clamp_twist")
#: Quaternion columns (w, x, y, z).
QUATERNIONS = ("clamp_quat",)
#: Columns a mirror leaves as they are.
INVARIANT = ("time",)


def mirror_episode(episode: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The episode seen in a mirror through the y = 0 plane of the base frame.

    Parameters
    ----------
    episode : mapping of str to array_like
        Per-frame columns as ``load_dataset`` returns them: ``node_pos``/``node_vel``
        (T, N, 3) m and m/s, ``wrench`` (T, 6) [N; N·m], ``clamp_pos`` (T, 3) m,
        ``clamp_quat`` (T, 4) (w, x, y, z), ``clamp_twist`` (T, 6) [m/s; rad/s], ``time`` (T,) s,
        and the other columns named in this module. NaN (missing points) stay NaN.

    Returns
    -------
    dict of str to ndarray
        New arrays; the input is not modified.

    Raises
    ------
    DataError
        For a column whose mirror image is not defined here (joint angles, joint torques:
        a UR arm is not mirror-symmetric), or one of the wrong shape.
    """
    out: dict[str, np.ndarray] = {}
    for key, value in episode.items():
        a = np.asarray(value, dtype=float)
        if key in INVARIANT:
            out[key] = a.copy()
        elif key in POLAR:
            _check_last(key, a, 3)
            out[key] = a * _M
        elif key in POLAR_AXIAL:
            _check_last(key, a, 6)
            out[key] = np.concatenate([a[..., :3] * _M, -a[..., 3:] * _M], axis=-1)
        elif key in QUATERNIONS:
            _check_last(key, a, 4)
            out[key] = a * _QUAT
        else:
            known = sorted((*INVARIANT, *POLAR, *POLAR_AXIAL, *QUATERNIONS))
            raise DataError(
                f"cannot mirror the episode column {key!r}: mirror images are defined for "
                f"{known} (load the episodes with those features only)"
            )
    return out


def _check_last(key: str, a: np.ndarray, n: int) -> None:
    if a.ndim < 1 or a.shape[-1] != n:
        raise DataError(f"episode column {key!r} must end in an axis of {n}, got {a.shape}")

"""The tool (clamp) axis as one more feature point (docs/estimator.md, "The tool axis").

The robot knows the gripper clamp's orientation exactly (forward kinematics), while the feature
points carry it poorly: the chord from the gripper point to the first feature point is ~13° off
the clamp axis in the training data (docs/trajectories.md, section 12). A run trained with
``tool_axis=True`` therefore gets one *virtual* point on the clamp's +x axis (the cable's way
out of the clamp), right after the gripper point:

    a = p₀ + d · x̂,    v_a = v₀ + ω × (d · x̂)    (twist runs; ω from the twist),

with ``d`` the arc length from the gripper to the first real feature point. A run that
differences node 0 (``gripper_velocity="difference"``) differences ``a`` too, so it needs no
twist. Every representation takes the m + 1 points as it takes m, so the ONNX export and the
model layouts need no change.

Plain NumPy; the orientation a caller passes is validated here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError

#: Largest accepted deviation of a quaternion's norm from 1 (float32 round-off is ~1e-7; a
#: quaternion far from unit is a wrong convention or units, not a rotation).
QUAT_TOL = 1e-3
#: Largest accepted entry of ``RᵀR − I`` of a rotation matrix.
ROT_TOL = 1e-3
#: How a caller gets the orientation a tool-axis run needs (named in every refusal).
ORIENTATION_HOWTO = (
    "pass orientation= with every frame: the gripper clamp's (TCP's) orientation in the world "
    "frame, a unit quaternion [w, x, y, z] or a 3×3 rotation matrix (RobotState.tcp_pose[:3, "
    ":3], or cablefx.robot.clamp_pose(q)[:3, :3] from the joint angles; data sets: "
    "clamp_quat); "
    "or train the run without the tool axis (--no-tool-axis, train(..., tool_axis=False))"
)


def axis_of_quat(quat: np.ndarray) -> np.ndarray:
    """The clamp's +x axis of unit quaternions.

    Parameters
    ----------
    quat : ndarray, shape (..., 4)
        w, x, y, z (normalised here).

    Returns
    -------
    ndarray, shape (..., 3)
        First column of the rotation matrix, world frame, unit length.
    """
    q = np.asarray(quat, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], -1)


def check_orientation(orientation: Any, n: int | None) -> np.ndarray:
    """Validated clamp orientation(s) → the clamp's +x axis.

    Parameters
    ----------
    orientation : array_like
        One frame (``n`` None): shape (4,) quaternion w x y z or (3, 3) rotation matrix; a
        batch: (n, 4) or (n, 3, 3). World frame.
    n : int or None

    Returns
    -------
    ndarray, shape (3,) or (n, 3)
        Unit clamp axes.

    Raises
    ------
    DataError
        Not real, wrong shape, not finite, a quaternion off unit norm by more than
        ``QUAT_TOL`` or a matrix that is not a proper rotation (``ROT_TOL``).
    """
    from cablefx.estimator.validation import real_array

    a = real_array("orientation", orientation)
    lead = () if n is None else (n,)
    if a.shape not in ((*lead, 4), (*lead, 3, 3)):
        raise DataError(
            f"orientation must be shaped {(*lead, 4)} (quaternion w x y z) or {(*lead, 3, 3)} "
            f"(rotation matrix), got {a.shape}"
        )
    if not np.isfinite(a).all():
        raise DataError("orientation must be finite (the robot's kinematics always know it)")
    if a.shape[-1] == 4:
        dev = np.abs(np.linalg.norm(a, axis=-1) - 1.0).max(initial=0.0)
        if dev > QUAT_TOL:
            raise DataError(
                f"orientation quaternion is {dev:.3g} off unit norm: not a rotation (w x y z?)"
            )
        return axis_of_quat(a)
    eye = np.swapaxes(a, -1, -2) @ a - np.eye(3)
    if np.abs(eye).max(initial=0.0) > ROT_TOL or (np.linalg.det(a) <= 0).any():
        raise DataError("orientation matrix is not a rotation (RᵀR ≠ I or det ≤ 0)")
    return a[..., :, 0].copy()


#: Squared-norm bounds of an accepted quaternion (``QUAT_TOL`` on the norm itself).
_N2_LO, _N2_HI = (1.0 - QUAT_TOL) ** 2, (1.0 + QUAT_TOL) ** 2


def fast_axis(orientation: Any) -> np.ndarray:
    """:func:`check_orientation` of one frame, with a scalar fast path for float64 arrays.

    The real-time ``step`` calls this every frame: a (4,) quaternion or a (3, 3) rotation in
    float64 is checked and turned into the axis in plain floats (a few µs instead of ~50 µs of
    small NumPy calls). NaN or ±inf fails every comparison here, so such an input takes the
    precise path, which raises the error naming it.
    """
    if type(orientation) is np.ndarray and orientation.dtype == np.float64:
        if orientation.shape == (4,):
            w, x, y, z = orientation.tolist()
            n2 = w * w + x * x + y * y + z * z
            if _N2_LO <= n2 <= _N2_HI:
                s = 2.0 / n2  # the rotation of the normalised quaternion
                return np.array(
                    [1.0 - s * (y * y + z * z), s * (x * y + w * z), s * (x * z - w * y)]
                )
        elif orientation.shape == (3, 3):
            r = orientation.tolist()
            a, b, c = r[0], r[1], r[2]
            cols = [[a[j], b[j], c[j]] for j in range(3)]
            gram_ok = all(
                abs(sum(u * v for u, v in zip(cols[i], cols[j], strict=True)) - (i == j)) <= ROT_TOL
                for i in range(3)
                for j in range(i, 3)
            )
            det = (
                a[0] * (b[1] * c[2] - b[2] * c[1])
                - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0])
            )
            if gram_ok and det > 0:
                return np.array(cols[0])
    return check_orientation(orientation, None)


def tool_length(
    node_indices: Sequence[int],
    n_nodes: int | None,
    cable_length: float,
    arc: np.ndarray | None,
) -> float:
    """The virtual point's distance from the gripper, m: the arc length to feature point 1.

    ``arc`` (a recording's markers' arc lengths, m) when given, else the simulated cable's
    node spacing ``L / (n_nodes − 1)`` times the node gap.
    """
    if arc is not None:
        d = float(arc[1] - arc[0])
    elif n_nodes is not None and n_nodes >= 2:
        d = (node_indices[1] - node_indices[0]) * float(cable_length) / (int(n_nodes) - 1)
    else:
        raise ConfigError("tool_axis needs the cable's n_nodes or the points' arc lengths")
    if not (np.isfinite(d) and d > 0):
        raise ConfigError(f"tool_axis length must be a positive length in m, got {d!r}")
    return d


def settings(
    tool_axis: Any,
    length: float | None,
    node_indices: Sequence[int],
    n_nodes: int | None,
    cable_length: float,
    arc: np.ndarray | None,
) -> tuple[bool, float | None]:
    """A feature path's validated tool-axis settings: (on, distance on the trained cable, m).

    Raises
    ------
    ConfigError
        ``tool_axis`` not a bool, the gripper (node 0) not feature point 0, or no positive
        distance to be had.
    """
    if not isinstance(tool_axis, (bool, np.bool_)):
        raise ConfigError(f"tool_axis must be True or False, got {tool_axis!r}")
    if not tool_axis:
        return False, None
    if node_indices[0] != 0:
        raise ConfigError(
            "tool_axis needs node 0 (the gripper) as feature point 0; add node 0 or train "
            "without the tool axis (--no-tool-axis)"
        )
    if length is None:
        length = tool_length(node_indices, n_nodes, cable_length, arc)
    if not (isinstance(length, (int, float)) and np.isfinite(length) and length > 0):
        raise ConfigError(f"tool_length must be a positive length in m, got {length!r}")
    return True, float(length)


def stream_point(
    pf: np.ndarray,
    vf: np.ndarray,
    t: float,
    twist: np.ndarray | None,
    axis: np.ndarray,
    d: float,
    last: tuple[np.ndarray, float] | None,
) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, float]]:
    """One stream frame's (m, 3) states → (m + 1, 3) with the axis point, and its record.

    ``twist`` (6,) when node 0's velocity is the twist (ω from it), else None: the point is
    differenced against ``last`` (its previous position and frame time; zero on the first
    frame), with the same operations as the offline ``np.diff``, so both agree to the bit.
    Plain floats where NumPy's small calls would dominate (``np.cross`` costs ~10 µs).
    """
    a = pf[0] + d * axis
    if twist is not None:
        wx, wy, wz = twist[3:].tolist()
        ax, ay, az = axis.tolist()
        va = vf[0] + d * np.array([wy * az - wz * ay, wz * ax - wx * az, wx * ay - wy * ax])
    elif last is None:
        va = np.zeros(3)
    else:
        va = (a - last[0]) / (t - last[1])
    p2 = np.empty((len(pf) + 1, 3))
    v2 = np.empty_like(p2)
    p2[0], p2[1], p2[2:] = pf[0], a, pf[1:]
    v2[0], v2[1], v2[2:] = vf[0], va, vf[1:]
    return p2, v2, (a, t)


def axis_point(p0: np.ndarray, axis: np.ndarray, d: float) -> np.ndarray:
    """(…, 3) gripper points and unit clamp axes → the virtual points ``p₀ + d·x̂``, m."""
    return p0 + d * axis


def axis_velocity(
    v0: np.ndarray, axis: np.ndarray, d: float, omega: np.ndarray | None
) -> np.ndarray:
    """``v₀ + ω × (d·x̂)``, m/s, (…, 3); ``omega`` None is a pure translation (ω = 0)."""
    if omega is None:
        return v0.copy()
    return v0 + d * np.cross(omega, axis)


def insert(p: np.ndarray, v: np.ndarray, a: np.ndarray, va: np.ndarray) -> tuple[np.ndarray, ...]:
    """(K, m, 3) states and (K, 3) virtual points → (K, m + 1, 3), the point at index 1."""
    pa = np.concatenate([p[:, :1], a[:, None], p[:, 1:]], axis=1)
    vb = np.concatenate([v[:, :1], va[:, None], v[:, 1:]], axis=1)
    return pa, vb

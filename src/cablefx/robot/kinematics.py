"""Forward kinematics, geometric Jacobian and inverse kinematics (standard DH).

The one home of the arm's kinematics: single-pose FK / Jacobian / damped least-squares IK for
the controllers, and the batched FK and closed-form IK that the trajectory generator runs on
thousands of path poses at once (``fk_batch``, ``ik_branch_batch``).
"""

from __future__ import annotations

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.robot import UR5E, RobotSpec


def _check_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (6,):
        raise ConfigError(f"joint vector must have shape (6,), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ConfigError("joint vector contains NaN or inf")
    return q


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Rz(theta) Tz(d) Tx(a) Rx(alpha) as a 4x4 matrix (one pose of :func:`dh_batch`)."""
    return dh_batch(np.array([float(theta)]), d, a, alpha)[0]


def fk_frames(q: np.ndarray, robot: RobotSpec = UR5E) -> np.ndarray:
    """DH frames 0..6 in the base frame, shape (7, 4, 4); frame 6 is the flange."""
    q = _check_q(q)
    frames = np.empty((7, 4, 4))
    frames[0] = np.eye(4)
    for i in range(6):
        frames[i + 1] = frames[i] @ dh_transform(q[i], robot.d[i], robot.a[i], robot.alpha[i])
    return frames


def flange_to_clamp(robot: RobotSpec = UR5E) -> np.ndarray:
    """Clamp frame in the flange frame (4, 4): origin at the TCP, +x along the flange +z."""
    t = np.eye(4)
    # columns: clamp x = flange z, clamp y = flange y, clamp z = -flange x (right-handed)
    t[:3, :3] = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    t[:3, 3] = robot.gripper.tcp
    return t


def clamp_pose(
    q: np.ndarray, robot: RobotSpec = UR5E, base: np.ndarray | None = None
) -> np.ndarray:
    """World pose (4, 4) of the gripper's cable clamp for joint angles ``q`` (rad)."""
    t = fk_frames(q, robot)[6] @ flange_to_clamp(robot)
    return t if base is None else base @ t


def jacobian(q: np.ndarray, point: np.ndarray | None = None, robot: RobotSpec = UR5E) -> np.ndarray:
    """Geometric Jacobian (6, 6) in the base frame: rows [v (m/s); omega (rad/s)].

    ``point`` (3,) is the base-frame point whose linear velocity the top rows give; the clamp
    origin by default.
    """
    frames = fk_frames(q, robot)
    if point is None:
        point = (frames[6] @ flange_to_clamp(robot))[:3, 3]
    z = frames[:6, :3, 2]
    lever = point - frames[:6, :3, 3]
    lin = np.stack(
        [
            z[:, 1] * lever[:, 2] - z[:, 2] * lever[:, 1],
            z[:, 2] * lever[:, 0] - z[:, 0] * lever[:, 2],
            z[:, 0] * lever[:, 1] - z[:, 1] * lever[:, 0],
        ]
    )
    return np.concatenate([lin, z.T])


def _rot_error(r_cur: np.ndarray, r_des: np.ndarray) -> np.ndarray:
    """Axis-angle vector (3,) rotating r_cur onto r_des, world frame."""
    r = r_des @ r_cur.T
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0))
    if angle < 1e-9:
        return np.zeros(3)
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if np.sin(angle) < 1e-6:
        # near pi: use the symmetric part
        w, v = np.linalg.eigh((r + r.T) / 2)
        axis = v[:, np.argmax(w)]
        return axis * angle
    return axis / (2 * np.sin(angle)) * angle


def ik_position(
    target: np.ndarray,
    q0: np.ndarray,
    robot: RobotSpec = UR5E,
    tol: float = 1e-6,
    max_iter: int = 100,
    damping: float = 1e-3,
) -> tuple[np.ndarray, bool]:
    """Joint angles that put the clamp at pose ``target`` (4, 4), starting from ``q0``.

    Damped least squares; returns ``(q, converged)``. Starting from the previous waypoint's
    solution keeps successive solutions on the same branch, which is what smooth trajectories
    need.
    """
    target = np.asarray(target, dtype=float)
    if target.shape != (4, 4) or not np.all(np.isfinite(target)):
        raise ConfigError(f"target must be a finite (4, 4) pose, got shape {target.shape}")
    q = _check_q(q0).copy()
    for _ in range(max_iter):
        t = clamp_pose(q, robot)
        err = np.concatenate([target[:3, 3] - t[:3, 3], _rot_error(t[:3, :3], target[:3, :3])])
        if np.linalg.norm(err) < tol:
            return q, True
        jac = jacobian(q, t[:3, 3], robot)
        dq = jac.T @ np.linalg.solve(jac @ jac.T + damping**2 * np.eye(6), err)
        q = q + dq
    return q, False


# -- batched (K poses at once): the trajectory generator ------------------------------------
def dh_batch(theta: np.ndarray, d: float, a: float, alpha: float) -> np.ndarray:
    """Standard DH transforms Rz(theta) Tz(d) Tx(a) Rx(alpha), shape (K, 4, 4); theta (K,), rad."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    t = np.zeros((len(theta), 4, 4))
    t[:, 0, 0], t[:, 0, 1], t[:, 0, 2], t[:, 0, 3] = ct, -st * ca, st * sa, a * ct
    t[:, 1, 0], t[:, 1, 1], t[:, 1, 2], t[:, 1, 3] = st, ct * ca, -ct * sa, a * st
    t[:, 2, 1], t[:, 2, 2], t[:, 2, 3], t[:, 3, 3] = sa, ca, d, 1.0
    return t


def _inv(t: np.ndarray) -> np.ndarray:
    """Inverses of rigid transforms (K, 4, 4), without a general matrix inverse."""
    out = np.zeros_like(t)
    rt = np.swapaxes(t[:, :3, :3], 1, 2)
    out[:, :3, :3], out[:, :3, 3], out[:, 3, 3] = rt, -np.einsum("kij,kj->ki", rt, t[:, :3, 3]), 1
    return out


def fk_batch(q: np.ndarray, robot: RobotSpec = UR5E) -> np.ndarray:
    """Flange poses (K, 4, 4), m, for joint angles q (K, 6), rad (no input checks: hot path)."""
    t = dh_batch(q[:, 0], robot.d[0], robot.a[0], robot.alpha[0])
    for i in range(1, 6):
        t = t @ dh_batch(q[:, i], robot.d[i], robot.a[i], robot.alpha[i])
    return t


def ik_branch_batch(
    flange: np.ndarray, robot: RobotSpec, flags: tuple[int, int, int]
) -> np.ndarray:
    """Closed-form UR inverse kinematics (Hawkins 2013) on one branch, q (K, 6) in (-pi, pi].

    ``flags`` = (shoulder, wrist, elbow) signs pick one of the eight solutions; NaN where the
    pose is out of reach. Needs the UR geometry: a1 = a4 = a5 = a6 = 0, parallel joints 2-4.
    """
    d1, d4, d5, d6 = robot.d[0], robot.d[3], robot.d[4], robot.d[5]
    a2, a3 = robot.a[1], robot.a[2]
    p, rot = flange[:, :3, 3], flange[:, :3, :3]
    p05 = p - d6 * rot[:, :, 2]
    with np.errstate(invalid="ignore"):
        q1 = (
            np.arctan2(p05[:, 1], p05[:, 0])
            + flags[0] * np.arccos(d4 / np.hypot(p05[:, 0], p05[:, 1]))
            + np.pi / 2
        )
        s1, c1 = np.sin(q1), np.cos(q1)
        q5 = flags[1] * np.arccos((p[:, 0] * s1 - p[:, 1] * c1 - d4) / d6)
        s5 = np.sin(q5)
        # rows 0 and 1 of R06 are the x and y columns of its inverse (Hawkins' X60, Y60)
        q6 = np.arctan2(
            (-rot[:, 0, 1] * s1 + rot[:, 1, 1] * c1) / s5,
            (rot[:, 0, 0] * s1 - rot[:, 1, 0] * c1) / s5,
        )
        t14 = (
            _inv(dh_batch(q1, d1, 0.0, robot.alpha[0]))
            @ flange
            @ _inv(dh_batch(q5, d5, 0.0, robot.alpha[4]) @ dh_batch(q6, d6, 0.0, robot.alpha[5]))
        )
        # joints 2-4 are parallel: a planar two-link arm in the x-y plane of frame 1
        px, py = t14[:, 0, 3], t14[:, 1, 3]
        q3 = flags[2] * np.arccos((px**2 + py**2 - a2**2 - a3**2) / (2 * a2 * a3))
        q2 = np.arctan2(py, px) - np.arctan2(a3 * np.sin(q3), a2 + a3 * np.cos(q3))
        t34 = _inv(dh_batch(q2, 0.0, a2, 0.0) @ dh_batch(q3, 0.0, a3, 0.0)) @ t14
        q4 = np.arctan2(t34[:, 1, 0], t34[:, 0, 0])
    return np.stack([q1, q2, q3, q4, q5, q6], axis=1)

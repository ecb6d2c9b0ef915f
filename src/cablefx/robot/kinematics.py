"""Forward kinematics, geometric Jacobian and numerical inverse kinematics (standard DH)."""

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
    """Rz(theta) Tz(d) Tx(a) Rx(alpha) as a 4x4 matrix."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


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

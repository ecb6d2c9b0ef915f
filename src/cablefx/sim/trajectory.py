"""Chaotic gripper trajectories (plain NumPy/SciPy; no physics here).

Following the paper ("we use a chaotic sequence to generate robot trajectories with a setting
region"), the clamp follows the orbit of a chaotic system mapped into a workspace box:

* ``lorenz``: dx/dt = s(y - x), dy/dt = x(r - z) - y, dz/dt = xy - bz with s = 10, r = 28,
  b = 8/3 (the classic butterfly);
* ``chen``: dx/dt = a(y - x), dy/dt = (c - a)x - xz + cy, dz/dt = xy - bz, a = 35, b = 3, c = 28;
* ``logistic``: three logistic maps x <- 4x(1 - x), sampled as waypoints joined by a smoothing
  spline (it is a discrete sequence).

The orbit is normalised to [-1, 1] per axis by the attractor's extent, scaled into the box and
traversed at a constant mean Cartesian speed (arc-length parametrisation, smooth start). The tool
axis tilts from straight down by up to ``tilt`` following a second orbit. Inverse kinematics at
100 Hz, a cubic spline in joint space, and a uniform slow-down if a joint would exceed its
velocity or acceleration limit. See docs/trajectories.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

from cablefx.config.errors import SimulationError
from cablefx.config.robot import UR5E, RobotSpec
from cablefx.robot.kinematics import clamp_pose, ik_position
from cablefx.sim.config import TrajectoryConfig

# Clamp x axis straight down, y along world +y, z = x cross y = world +x ... (right-handed).
DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
Q_HOME = np.array([np.pi, -1.6, 2.2, -2.2, -1.57, 0.0])
PEAK_ACC = 6.0  # m/s², largest clamp acceleration of a waypoint-to-waypoint move
IK_RATE = 20.0  # Hz: the path is smooth on this scale, the joint spline fills in


def _lorenz(u: np.ndarray) -> np.ndarray:
    x, y, z = u
    return np.array([10.0 * (y - x), x * (28.0 - z) - y, x * y - 8.0 / 3.0 * z])


def _chen(u: np.ndarray) -> np.ndarray:
    x, y, z = u
    return np.array([35.0 * (y - x), (28.0 - 35.0) * x - x * z + 28.0 * y, x * y - 3.0 * z])


_EXTENT = {  # centre and half-range of each attractor, per axis
    "lorenz": (np.array([0.0, 0.0, 25.0]), np.array([20.0, 27.0, 25.0])),
    "chen": (np.array([0.0, 0.0, 24.0]), np.array([25.0, 27.0, 18.0])),
}
ORBIT_DT = {"lorenz": 0.005, "chen": 0.002}  # fixed RK4 step, in the system's time units


def _rk4(rhs, u: np.ndarray, h: float, n: int) -> np.ndarray:
    out = np.empty((n, 3))
    for k in range(n):
        k1 = rhs(u)
        k2 = rhs(u + 0.5 * h * k1)
        k3 = rhs(u + 0.5 * h * k2)
        k4 = rhs(u + h * k3)
        u = u + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        out[k] = u
    return out


def chaotic_orbit(system: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """A normalised chaotic curve (n, 3), values in about [-1, 1], densely sampled.

    Fixed-step RK4 (deterministic to the bit for a given seed, unlike adaptive steppers whose
    step choice could change with library versions).
    """
    if system == "logistic":
        x = rng.uniform(0.05, 0.95, 3)
        pts = np.empty((max(8, n // 40), 3))
        for k in range(len(pts)):
            x = 4.0 * x * (1.0 - x)
            pts[k] = x
        s = np.linspace(0.0, 1.0, len(pts))
        fine = np.linspace(0.0, 1.0, n)
        return np.stack([np.interp(fine, s, 2 * pts[:, k] - 1) for k in range(3)], axis=1)
    rhs = _lorenz if system == "lorenz" else _chen
    centre, half = _EXTENT[system]
    u0 = centre + half * rng.uniform(-0.5, 0.5, 3)
    h = ORBIT_DT[system]
    # Burn in onto the attractor first so every episode starts "inside" the chaos.
    burn = _rk4(rhs, u0, h, int(3.0 / h))[-1]
    return ((_rk4(rhs, burn, h, n) - centre) / half).clip(-1.3, 1.3)


@dataclass
class JointTrajectory:
    """A joint reference sampled at the physics rate.

    Attributes
    ----------
    t : ndarray (K,)
        s.
    q, qd : ndarray (K, 6)
        rad, rad/s.
    clamp_speed : float
        Mean Cartesian clamp speed actually achieved, m/s.
    time_scale : float
        Slow-down factor applied to meet the joint limits (1 = none).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    clamp_speed: float
    time_scale: float


def _tilted(ux: float, uy: float, spin: float, tilt: float) -> np.ndarray:
    # Tilt the tool axis by rotating DOWN about world x and y, then spin it about its own axis.
    ax, ay = tilt * np.clip(ux, -1, 1), tilt * np.clip(uy, -1, 1)
    cx, sx, cy, sy = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    cs, ss = np.cos(spin), np.sin(spin)
    rspin = np.array([[1, 0, 0], [0, cs, -ss], [0, ss, cs]])
    return rx @ ry @ DOWN @ rspin


def _min_jerk(x: np.ndarray) -> np.ndarray:
    return x**3 * (10.0 - 15.0 * x + 6.0 * x * x)


def clamp_path(
    cfg: TrajectoryConfig, duration: float, speed: float, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clamp poses visiting a chaotic sequence of waypoints, sampled at ``IK_RATE``.

    The waypoints are successive states of the chaotic orbit, taken every time the orbit has
    travelled ``waypoint_spacing`` (in the box), the paper's "chaotic sequence". Between two
    waypoints the clamp moves on a minimum-jerk profile lasting
    ``max(D / speed, sqrt(5.77 D / PEAK_ACC))``, so the mean speed is ``speed`` unless the
    acceleration would exceed ``PEAK_ACC``; the tool tilt follows a second orbit the same way.

    Returns
    -------
    t : ndarray (K,)
        s
    pos : ndarray (K, 3)
        m, robot base frame.
    rot : ndarray (K, 3, 3)
    """
    t = np.arange(0.0, duration + 1e-9, 1.0 / IK_RATE)
    n_dense = 2000
    while True:
        state = rng.bit_generator.state
        orbit = chaotic_orbit(cfg.system, n_dense, rng)
        dense = np.asarray(cfg.center) + np.asarray(cfg.half_size) * orbit
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        idx = np.searchsorted(arc, np.arange(0.0, arc[-1], cfg.waypoint_spacing))
        way = dense[idx.clip(0, n_dense - 1)]
        dist = np.linalg.norm(np.diff(way, axis=0), axis=1)
        seg_t = np.maximum(dist / speed, np.sqrt(5.77 * dist / PEAK_ACC)).clip(min=0.05)
        if seg_t.sum() > duration + 1.0:
            break
        if n_dense > 4_000_000:
            raise SimulationError("chaotic orbit too short for this duration and speed")
        rng.bit_generator.state = state  # the same orbit, only longer
        n_dense = int(n_dense * 1.5 * (duration + 1.0) / max(seg_t.sum(), 1e-3)) + 5000
    wobble = chaotic_orbit(cfg.system, n_dense, rng)
    way_w = wobble[idx.clip(0, n_dense - 1)]
    starts = np.concatenate([[0.0], np.cumsum(seg_t)])
    k = np.searchsorted(starts, t, side="right") - 1
    x = _min_jerk(((t - starts[k]) / seg_t[k]).clip(0.0, 1.0))[:, None]
    p = way[k] + x * (way[k + 1] - way[k])
    w = way_w[k] + x * (way_w[k + 1] - way_w[k])
    # The tool orientation wanders on a slower clock than the position: scale its excursion.
    rot = np.stack([_tilted(wi[0], wi[1], 0.5 * wi[2], cfg.tilt) for wi in 0.5 * w])
    return t, p, rot


def joint_trajectory(
    cfg: TrajectoryConfig,
    duration: float,
    speed: float,
    rng: np.random.Generator,
    dt: float = 0.001,
    robot: RobotSpec = UR5E,
    q_start: np.ndarray = Q_HOME,
) -> JointTrajectory:
    """Chaotic clamp path turned into a smooth joint reference at the physics rate ``dt``."""
    t_ik, pos, rot = clamp_path(cfg, duration, speed, rng)
    q = np.empty((len(t_ik), 6))
    prev = np.asarray(q_start, dtype=float)
    for k in range(len(t_ik)):
        target = np.eye(4)
        target[:3, :3], target[:3, 3] = rot[k], pos[k]
        sol, ok = ik_position(target, prev, robot, max_iter=200 if k == 0 else 50)
        if not ok:
            sol, ok = ik_position(target, prev, robot, max_iter=1000, damping=0.02)
        if not ok:
            raise SimulationError(f"inverse kinematics failed at t = {t_ik[k]:.2f} s for {pos[k]}")
        q[k] = prev = sol
    spline = CubicSpline(t_ik, q, axis=0)
    # check the limits between the knots too, where the spline peaks
    grid = np.linspace(t_ik[0], t_ik[-1], 10 * len(t_ik))
    vmax = float(np.max(np.abs(spline(grid, 1))))
    amax = float(np.max(np.abs(spline(grid, 2))))
    scale = max(1.0, vmax / cfg.max_joint_velocity, np.sqrt(amax / cfg.max_joint_acceleration))
    t = np.arange(0.0, duration + 1e-9, dt)
    # Slowing down by `scale` traverses only duration/scale of the path in the same time.
    tau = t / scale
    q_ref = spline(tau)
    qd_ref = spline(tau, 1) / scale
    path = np.array([clamp_pose(qq, robot)[:3, 3] for qq in q_ref[:: int(0.05 / dt)]])
    dist = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    return JointTrajectory(t, q_ref, qd_ref, dist / duration, scale)

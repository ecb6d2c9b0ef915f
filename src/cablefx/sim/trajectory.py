"""Chaotic gripper trajectories, the paper's motion family (plain NumPy/SciPy; no physics).

Following the paper ("we use a chaotic sequence to generate robot trajectories with a setting
region"), the clamp visits a chaotic sequence of places inside a workspace box:

* ``lorenz``: dx/dt = s(y - x), dy/dt = x(r - z) - y, dz/dt = xy - bz with s = 10, r = 28,
  b = 8/3 (the classic butterfly);
* ``chen``: dx/dt = a(y - x), dy/dt = (c - a)x - xz + cy, dz/dt = xy - bz, a = 35, b = 3, c = 28;
* ``logistic``: three logistic maps x <- 4x(1 - x) (a discrete sequence).

The orbit is normalised to about [-1, 1] per axis and scaled into the box; waypoints are orbit
points at least ``waypoint_spacing`` apart that turn by at most ``MAX_TURN``. They are the
control points of a cubic B-spline, which the clamp follows without stopping; the
tool orientation is drawn independently of the path (``cablefx.sim.orientation``; the
legacy ``orientation='orbit'`` tilts it following the same orbit read earlier).
Closed-form inverse kinematics on a 1 cm arc-length grid, then a speed profile along the path
that honours the requested mean speed and the Cartesian and joint velocity/acceleration
limits. See docs/trajectories.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline, CubicHermiteSpline, CubicSpline
from scipy.ndimage import minimum_filter1d, uniform_filter1d

from cablefx.config.errors import SimulationError
from cablefx.config.robot import UR5E, RobotSpec
from cablefx.robot.kinematics import fk_batch, flange_to_clamp, ik_branch_batch
from cablefx.sim.config import TrajectoryConfig
from cablefx.sim.orientation import DOWN, orientation_along, tool_rotation

__all__ = [
    "DOWN",
    "Q_HOME",
    "ClampPath",
    "JointTrajectory",
    "clamp_distance",
    "clamp_path",
    "joint_trajectory",
]

Q_HOME = np.array([np.pi, -1.6, 2.2, -2.2, -1.57, 0.0])
ARC_STEP = 0.01  # m: path grid for IK and the speed profile (joint angles vary smoothly on it)
SMOOTH = 0.03  # m: width of the filter that makes the path acceleration continuous
LATERAL_SHARE = 0.7  # share of an acceleration limit given to the curvature term, rest tangential
MAX_TURN = np.radians(100.0)  # largest turn of the waypoint polygon, rad
SEARCH = 400  # orbit samples searched for the next waypoint
TILT_LAG = 600  # orbit samples between the tilt and the position reading
MAX_JOINT_STEP = 0.2  # rad between two 1 cm grid points: more means a singularity / branch flip


def _lorenz(x: float, y: float, z: float) -> tuple[float, float, float]:
    return 10.0 * (y - x), x * (28.0 - z) - y, x * y - 8.0 / 3.0 * z


def _chen(x: float, y: float, z: float) -> tuple[float, float, float]:
    return 35.0 * (y - x), (28.0 - 35.0) * x - x * z + 28.0 * y, x * y - 3.0 * z


_Rhs = Callable[[float, float, float], tuple[float, float, float]]
_RHS: dict[str, _Rhs] = {"lorenz": _lorenz, "chen": _chen}
_EXTENT = {  # centre and half-range of each attractor, per axis
    "lorenz": (np.array([0.0, 0.0, 25.0]), np.array([20.0, 27.0, 25.0])),
    "chen": (np.array([0.0, 0.0, 24.0]), np.array([25.0, 27.0, 18.0])),
}
ORBIT_DT = {"lorenz": 0.01, "chen": 0.004}  # fixed RK4 step, in the system's time units
BURN_IN = 3.0  # system time units integrated before the orbit is used


def _rk4(rhs: _Rhs, u: np.ndarray, h: float, n: int) -> np.ndarray:
    """``n`` fixed RK4 steps of ``rhs`` from ``u``, states after each step, shape (n, 3).

    Plain Python floats: a 3-state system gains nothing from NumPy, whose per-call overhead
    made this 10x slower; IEEE float arithmetic keeps it deterministic to the bit.
    """
    x, y, z = (float(v) for v in u)
    hh, h6 = 0.5 * h, h / 6.0
    out = [(0.0, 0.0, 0.0)] * n
    for k in range(n):
        a1, b1, c1 = rhs(x, y, z)
        a2, b2, c2 = rhs(x + hh * a1, y + hh * b1, z + hh * c1)
        a3, b3, c3 = rhs(x + hh * a2, y + hh * b2, z + hh * c2)
        a4, b4, c4 = rhs(x + h * a3, y + h * b3, z + h * c3)
        x += h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        y += h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        z += h6 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
        out[k] = (x, y, z)
    return np.array(out)


class _Orbit:
    """A chaotic orbit that can be extended, normalised to about [-1, 1] per axis."""

    def __init__(self, system: str, rng: np.random.Generator) -> None:
        self.system = system
        if system == "logistic":
            self.state = rng.uniform(0.05, 0.95, 3)
            return
        centre, half = _EXTENT[system]
        h = ORBIT_DT[system]
        u0 = centre + half * rng.uniform(-0.5, 0.5, 3)
        # Burn in onto the attractor first so every episode starts "inside" the chaos.
        self.state = _rk4(_RHS[system], u0, h, int(BURN_IN / h))[-1]

    def advance(self, n: int) -> np.ndarray:
        """The next ``n`` samples (n, 3), clipped to [-1.3, 1.3]."""
        if self.system == "logistic":
            x = [float(v) for v in self.state]
            out = np.empty((n, 3))
            for k in range(n):
                x = [4.0 * v * (1.0 - v) for v in x]
                out[k] = x
            self.state = out[-1]
            return 2.0 * out - 1.0
        centre, half = _EXTENT[self.system]
        raw = _rk4(_RHS[self.system], self.state, ORBIT_DT[self.system], n)
        self.state = raw[-1]
        return ((raw - centre) / half).clip(-1.3, 1.3)


def chaotic_orbit(system: str, n: int, rng: np.random.Generator) -> np.ndarray:
    """A normalised chaotic curve (n, 3), values in about [-1, 1].

    Fixed-step RK4 for the flows (deterministic to the bit for a given seed, unlike adaptive
    steppers whose step choice could change with library versions); successive iterates for
    the logistic map.
    """
    return _Orbit(system, rng).advance(n)


def _waypoints(cfg: TrajectoryConfig, rng: np.random.Generator, n_way: int) -> np.ndarray:
    """``n_way`` chaotic waypoints (n_way, 6): box position, m, and the tilt orbit (about ±1).

    Walking along the orbit, the next waypoint is the first orbit point at least
    ``waypoint_spacing`` away from the last one whose direction turns by at most ``MAX_TURN``
    (a sharper turn folds the B-spline into a cusp the clamp must crawl through); where none
    comes within ``SEARCH`` samples (heading out of the box), the gentlest turn among them.
    The tool tilt reads the same orbit ``TILT_LAG`` samples earlier: a few Lyapunov times
    apart, chaos has decorrelated the two, at no extra integration.
    """
    centre, half = np.asarray(cfg.center), np.asarray(cfg.half_size)
    orbit = _Orbit(cfg.system, rng)
    search, lag = (64, 8) if cfg.system == "logistic" else (SEARCH, TILT_LAG)
    u = orbit.advance(lag + search)
    way = [lag]
    cos_turn = np.cos(MAX_TURN)
    while len(way) < n_way:
        if len(u) > 1000 * search * n_way:
            raise SimulationError(f"the {cfg.system} orbit does not travel; cannot place waypoints")
        start = way[-1] + 1
        if len(u) < start + search:
            u = np.vstack([u, orbit.advance(max(search, len(u) // 2))])
        last = centre + half * u[way[-1]]
        step = centre + half * u[start : start + search] - last
        dist = np.linalg.norm(step, axis=1)
        far = dist >= cfg.waypoint_spacing
        if len(way) > 1 and far.any():
            prev = last - (centre + half * u[way[-2]])
            cos = step @ prev / np.maximum(dist * np.linalg.norm(prev), 1e-12)
            ok = far & (cos >= cos_turn)
            k = int(np.argmax(ok)) if ok.any() else int(np.argmax(np.where(far, cos, -2.0)))
        else:
            k = int(np.argmax(far)) if far.any() else int(np.argmax(dist))
        way.append(start + k)
    idx = np.asarray(way)
    return np.hstack([centre + half * u[idx], u[idx - lag]])


@dataclass
class ClampPath:
    """The clamp's path sampled every ``ARC_STEP`` of arc length (robot base frame).

    Attributes
    ----------
    s : ndarray (N,)
        Arc length, m.
    pos : ndarray (N, 3)
        Clamp origin, m.
    rot : ndarray (N, 3, 3)
        Clamp orientation (columns: clamp axes in the base frame).
    curvature : ndarray (N,)
        1/m.
    """

    s: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    curvature: np.ndarray


def clamp_path(cfg: TrajectoryConfig, length: float, rng: np.random.Generator) -> ClampPath:
    """A smooth chaotic clamp path at least ``length`` m long (starting at its first waypoint).

    The waypoints are the control points of a clamped uniform cubic B-spline: the path is C2,
    starts at the first waypoint and, by the convex-hull property, never leaves the hull of
    the waypoints (so it stays inside the box mapped from [-1.3, 1.3]^3).
    """
    if not length > 0:
        raise SimulationError(f"path length must be > 0 m, got {length}")
    n_way = int(np.ceil(1.2 * length / cfg.waypoint_spacing)) + 8
    start = rng.bit_generator.state
    for _ in range(8):
        rng.bit_generator.state = start  # a retry draws the same orbit, only longer
        way = _waypoints(cfg, rng, n_way)
        n = len(way)
        knots = np.concatenate([[0.0] * 3, np.arange(n - 2.0), [n - 3.0] * 3])
        spline = BSpline(knots, way, 3)
        u = np.linspace(0.0, n - 3.0, 100 * (n - 3) + 1)  # fine: s(u) is inverted linearly
        d1 = spline(u, 1)[:, :3]
        speed_u = np.linalg.norm(d1, axis=1)
        s_u = np.concatenate([[0.0], np.cumsum(0.5 * (speed_u[1:] + speed_u[:-1]) * np.diff(u))])
        if s_u[-1] >= length:
            break
        n_way = int(n_way * 1.5 * length / max(s_u[-1], 1e-3)) + 8
    else:
        raise SimulationError("could not build a chaotic path of the required length")
    s = np.arange(0.0, length + 0.5 * ARC_STEP, ARC_STEP)
    us = np.interp(s, s_u, u)
    val, d1, d2 = spline(us), spline(us, 1)[:, :3], spline(us, 2)[:, :3]
    nd1 = np.maximum(np.linalg.norm(d1, axis=1), 1e-9)
    curvature = np.linalg.norm(np.cross(d1, d2), axis=1) / nd1**3
    if cfg.orientation == "orbit":  # legacy: the tilt reads the orbit (docs/trajectories.md)
        w = 0.5 * val[:, 3:]  # the orientation wanders less than the position: halve its orbit
        tx, ty = (cfg.tilt * np.clip(w[:, k], -1, 1) for k in (0, 1))
        rot = tool_rotation(tx, ty, 0.5 * w[:, 2])
    else:
        rot = orientation_along(cfg, s, rng)
    return ClampPath(s, val[:, :3], rot, curvature)


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def path_ik(path: ClampPath, robot: RobotSpec = UR5E, q_start: np.ndarray = Q_HOME) -> np.ndarray:
    """Joint angles (N, 6), rad, along the path, on the branch closest to ``q_start``.

    One closed-form branch for the whole path, unwrapped to be continuous; each joint is
    shifted by whole turns to start nearest ``q_start``. Checked by forward kinematics.

    Raises
    ------
    SimulationError
        Where the path leaves the reach or passes a singularity (a branch flip).
    """
    poses = np.zeros((len(path.s), 4, 4))
    poses[:, :3, :3], poses[:, :3, 3], poses[:, 3, 3] = path.rot, path.pos, 1.0
    flange = poses @ np.linalg.inv(flange_to_clamp(robot))
    q_start = np.asarray(q_start, dtype=float)
    branches = [(a, b, c) for a in (1, -1) for b in (1, -1) for c in (1, -1)]
    first = [ik_branch_batch(flange[:1], robot, f)[0] for f in branches]
    cost = [np.abs(_wrap(q - q_start)).sum() if np.all(np.isfinite(q)) else np.inf for q in first]
    if not np.isfinite(min(cost)):
        raise SimulationError(f"the path start {path.pos[0]} is out of the robot's reach")
    q = ik_branch_batch(flange, robot, branches[int(np.argmin(cost))])
    bad = ~np.all(np.isfinite(q), axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise SimulationError(f"the path leaves the robot's reach at s = {path.s[k]:.2f} m")
    q = np.unwrap(q, axis=0)
    q += 2 * np.pi * np.round((q_start - q[0]) / (2 * np.pi))
    jump = np.abs(np.diff(q, axis=0)).max(axis=1)
    if jump.size and jump.max() > MAX_JOINT_STEP:
        k = int(np.argmax(jump))
        raise SimulationError(
            f"the path passes a singularity near s = {path.s[k]:.2f} m, {path.pos[k]} "
            f"(a joint moves {jump[k]:.2f} rad in {ARC_STEP * 100:g} cm)"
        )
    err = np.abs(fk_batch(q, robot)[:, :3] - flange[:, :3]).max()
    if not err < 1e-6:
        raise SimulationError(f"inverse kinematics check failed (residual {err:.2e})")
    return q


def _profile(cap2: np.ndarray, acc: np.ndarray, ds: float) -> np.ndarray:
    """Fastest squared speed w = v² under ``w <= cap2`` and ``|dw/ds| <= 2 acc``, from rest.

    The forward pass w_i = min(cap2_i, w_{i-1} + 2 a_{i-1} ds) unrolls to
    A_i + min_{j<=i}(cap2_j - A_j) with A the running sum of 2 a ds (and the backward pass
    likewise), so both are one ``minimum.accumulate`` instead of a Python loop.
    """
    a_sum = np.concatenate([[0.0], np.cumsum(2.0 * acc[:-1] * ds)])
    cap2 = cap2.copy()
    cap2[0] = 0.0  # the robot settles at the first pose: start from rest
    fwd = a_sum + np.minimum.accumulate(cap2 - a_sum)
    return -a_sum + np.minimum.accumulate((fwd + a_sum)[::-1])[::-1]


def _smooth(w: np.ndarray, ds: float) -> np.ndarray:
    """A min filter, then a box filter of the same width: the result stays below ``w``.

    Every eroded sample is at most the original over its window, so their mean at i is at
    most w_i; the box filter makes dw/ds (the path acceleration) continuous.
    """
    n = max(1, int(round(SMOOTH / ds))) | 1
    return uniform_filter1d(minimum_filter1d(w, n, mode="nearest"), n, mode="nearest")


def _times(s: np.ndarray, v: np.ndarray) -> np.ndarray:
    # constant acceleration between grid points: dt = 2 ds / (v_i + v_{i+1})
    return np.concatenate([[0.0], np.cumsum(2.0 * np.diff(s) / (v[1:] + v[:-1]))])


@dataclass
class JointTrajectory:
    """A joint reference sampled at the physics rate.

    Attributes
    ----------
    t : ndarray (K,)
        s.
    q, qd, qdd : ndarray (K, 6)
        rad, rad/s, rad/s².
    clamp_speed : float
        Mean Cartesian clamp speed of the reference (forward kinematics), m/s.
    time_scale : float
        Uniform slow-down applied on top of the speed profile to meet the joint limits
        (1 = none; a safety net, the profile already respects them to within its smoothing).
    cruise_speed : float
        Speed on the unconstrained stretches of the path, m/s.
    motion : dict
        How the motion was made (JSON-ready): ``family`` and its parameters.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    clamp_speed: float
    time_scale: float
    qdd: np.ndarray | None = None
    cruise_speed: float = float("nan")
    motion: dict = field(default_factory=dict)


def joint_trajectory(
    cfg: TrajectoryConfig,
    duration: float,
    speed: float,
    rng: np.random.Generator,
    dt: float = 0.001,
    robot: RobotSpec = UR5E,
    q_start: np.ndarray = Q_HOME,
) -> JointTrajectory:
    """Chaotic clamp path and its timing as a smooth joint reference at the physics rate.

    Parameters
    ----------
    cfg : TrajectoryConfig
        Workspace box, chaotic system and limits.
    duration : float
        Length of the reference, s.
    speed : float
        Requested mean Cartesian clamp speed over ``duration``, m/s.
    rng : numpy.random.Generator
        Source of the chaotic start states (the result is deterministic given its state).
    dt : float
        Sampling step of the reference, s.
    robot : RobotSpec
        Kinematics for the inverse kinematics.
    q_start : ndarray (6,)
        Joint angles, rad, that pick the IK branch (each joint starts nearest to them).

    Returns
    -------
    JointTrajectory
        The reference; its ``clamp_speed`` is ``speed`` unless the limits do not allow it.

    Raises
    ------
    SimulationError
        On bad arguments, or a path out of reach / through a singularity.
    """
    for name, val in (("duration", duration), ("speed", speed), ("dt", dt)):
        if not (isinstance(val, (int, float)) and np.isfinite(val) and val > 0):
            raise SimulationError(f"{name} must be a finite number > 0, got {val!r}")
    # The profile covers speed * duration m when the limits allow: a little more path suffices.
    path = clamp_path(cfg, speed * duration + 0.5, rng)
    q_path = path_ik(path, robot, q_start)
    ds, qs = ARC_STEP, CubicSpline(path.s, q_path, axis=0)
    vj, ac = cfg.max_joint_velocity, cfg.max_clamp_acceleration
    aj = np.array([cfg.max_joint_acceleration] * 3 + [cfg.max_wrist_acceleration] * 3)
    d1 = np.maximum(np.abs(qs(path.s, 1)), 1e-9)  # rad/m
    d2 = np.maximum(np.abs(qs(path.s, 2)), 1e-9)  # rad/m²
    lat, tan = LATERAL_SHARE, 1.0 - LATERAL_SHARE
    # |q''| v² + |q'| |a| <= aj is met by giving the two terms their shares; same in Cartesian.
    limit2 = np.minimum.reduce(
        [
            (vj / d1.max(axis=1)) ** 2,
            (lat * aj / d2).min(axis=1),
            lat * ac / np.maximum(path.curvature, 1e-9),
        ]
    )
    acc = np.minimum(tan * ac, (tan * aj / d1).min(axis=1))

    def timed(cruise: float) -> tuple[np.ndarray, np.ndarray]:
        v = np.sqrt(np.maximum(_smooth(_profile(np.minimum(limit2, cruise**2), acc, ds), ds), 0))
        return v, _times(path.s, v)

    def covered(cruise: float) -> float:
        v, t = timed(cruise)
        return float(np.interp(duration, t, path.s, right=np.inf))

    # The slow-downs in curves cost time: cruise faster on the straights (up to
    # max_cruise_ratio x speed) so that speed * duration is covered. Bisection: monotone.
    lo, hi = speed, speed * cfg.max_cruise_ratio
    if covered(hi) <= speed * duration:
        lo = hi
    for _ in range(40):
        if hi - lo < 1e-4 * speed:
            break
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if covered(mid) < speed * duration else (lo, mid)
    v, t_path = timed(lo)
    if v[1:].min() <= 0 or t_path[-1] < duration:
        raise SimulationError("the speed profile stalls or runs out of path before the end")
    s_of_t = CubicHermiteSpline(t_path, path.s, v)  # exact for constant acceleration pieces
    t = np.arange(0.0, duration + 1e-9, dt)
    scale = 1.0
    for _ in range(6):  # a last uniform slow-down catches what the smoothing let through
        tau = t / scale
        s, sd, sdd = s_of_t(tau), s_of_t(tau, 1) / scale, s_of_t(tau, 2) / scale**2
        qd = qs(s, 1) * sd[:, None]
        qdd = qs(s, 2) * (sd**2)[:, None] + qs(s, 1) * sdd[:, None]
        excess = max(np.abs(qd).max() / vj, np.sqrt((np.abs(qdd) / aj).max()))
        if excess <= 1.0:
            break
        scale *= excess * 1.001
    else:
        raise SimulationError(f"the reference stays {excess:.3f}x above the joint limits")
    q = qs(s)
    motion = {"family": "chaotic", "system": cfg.system, "cruise_speed": lo}
    return JointTrajectory(
        t, q, qd, clamp_distance(q, dt, robot) / duration, scale, qdd, lo, motion
    )


def clamp_distance(q: np.ndarray, dt: float, robot: RobotSpec = UR5E) -> float:
    """Path length of the clamp origin along a joint reference, m.

    Sampled at 50 Hz (every ``0.02 / dt``-th row): the recording rate is 20 Hz, so 50 Hz resolves
    the path the data sees while costing a fiftieth of FK at the 1 kHz physics rate.

    Parameters
    ----------
    q : ndarray (T, 6)
        Joint angles, rad, one row every ``dt`` s.
    dt : float
        Step of ``q``, s.
    robot : RobotSpec
        Kinematics of the forward kinematics.

    Returns
    -------
    float
        Summed straight-line distance between the sampled clamp positions, m.
    """
    pos = fk_batch(q[:: max(1, int(round(0.02 / dt)))], robot) @ flange_to_clamp(robot)
    return float(np.linalg.norm(np.diff(pos[:, :3, 3], axis=0), axis=1).sum())

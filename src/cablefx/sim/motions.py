"""Motion families and the open registry of trajectory generators (plain NumPy/SciPy).

A *trajectory generator* is anything that satisfies :class:`Trajectory`: a ``name`` and a
call ``(cfg, duration, speed, rng, dt, robot, q_start) -> JointTrajectory``. Built in:

* ``chaotic``: the paper's chaotic sequence (:func:`cablefx.sim.trajectory.joint_trajectory`);
* ``lissajous``: smooth closed curves x_i = c_i + A_i sin(k_i w t + phi_i) with integer
  frequency ratios k (figure-eights for k = (1, 2, .)); each axis stops and reverses;
* ``point_to_point``: straight minimum-jerk moves between random targets with rests at each
  (the speed goes to zero), sometimes straight back to the previous target (a reversal).

The last two are *timed* families: they give the clamp position as a function of time, and
:func:`timed_reference` turns that into a joint reference (independent orientation, IK, the
joint limits by a uniform slow-down). A user's generator can do the same: produce positions in
time and call :func:`timed_reference`, then :func:`register_trajectory` it (or pass it to
``cablefx.data.generate.generate(..., trajectory=...)``). See docs/trajectories.md.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np
from scipy.interpolate import CubicSpline

from cablefx.config.errors import ConfigError, SimulationError
from cablefx.config.robot import UR5E, RobotSpec
from cablefx.sim.config import TrajectoryConfig
from cablefx.sim.orientation import orientation_along
from cablefx.sim.trajectory import (
    Q_HOME,
    ClampPath,
    JointTrajectory,
    clamp_distance,
    joint_trajectory,
    path_ik,
)

IK_DT = 0.01  # s: grid of the timed families' IK (1 cm at 1 m/s, as the chaotic path's grid)
RAMP = 1.0  # s: the timed families ease in from rest over this time (the scene settles at rest)
MAX_SLOWDOWN = 3.0  # largest uniform slow-down to meet the limits (recorded as time_scale)
PEAK_SPEED = 1.5  # m/s: the point-to-point moves' top speed (the chaotic family cruises <= 1.8)


@runtime_checkable
class Trajectory(Protocol):
    """What a trajectory generator provides (the hook for user motions).

    Attributes
    ----------
    name : str
        Recorded in each episode's metadata and in ``meta/info.json``.
    """

    name: str

    def __call__(
        self,
        cfg: TrajectoryConfig,
        duration: float,
        speed: float,
        rng: np.random.Generator,
        dt: float = 0.001,
        robot: RobotSpec = UR5E,
        q_start: np.ndarray = Q_HOME,
    ) -> JointTrajectory:
        """A joint reference of ``duration`` s at about ``speed`` m/s mean clamp speed.

        Deterministic given ``rng``'s state; raise ``SimulationError`` where the motion cannot
        be made (the episode is then discarded and counted).
        """
        ...


_REGISTRY: dict[str, Trajectory] = {}


def register_trajectory(name: str, generator: Trajectory, overwrite: bool = False) -> None:
    """Make ``generator`` usable by name in ``TrajectoryConfig.motions``.

    Parameters
    ----------
    name : str
    generator : Trajectory
        Must be importable in worker processes: register it in a module the workers import
        too, or pass the object itself to ``generate(..., trajectory=...)``.
    overwrite : bool
        Replace an existing entry (else a ConfigError).
    """
    if not isinstance(name, str) or not name:
        raise ConfigError(f"a trajectory name must be a non-empty string, got {name!r}")
    if not callable(generator):
        raise ConfigError(f"trajectory {name!r} is not callable: {generator!r}")
    if name in _REGISTRY and not overwrite:
        raise ConfigError(f"trajectory {name!r} is already registered (pass overwrite=True)")
    _REGISTRY[name] = generator


def get_trajectory(name: str) -> Trajectory:
    """The registered generator ``name``; an unknown name lists the valid ones."""
    check_names([name])
    return _REGISTRY[name]


def trajectory_names() -> list[str]:
    """Registered generator names, sorted."""
    return sorted(_REGISTRY)


def check_names(names: list[str]) -> None:
    """ConfigError naming the unknown ones among ``names`` and the valid ones."""
    bad = [n for n in names if n not in _REGISTRY]
    if bad:
        raise ConfigError(f"unknown motion family {bad}; valid: {trajectory_names()}")


def choose_family(cfg: TrajectoryConfig, rng: np.random.Generator) -> str:
    """Draw one family of ``cfg.motions`` by weight (no draw when there is only one)."""
    if len(cfg.motions) == 1:  # keeps a one-family data set's random stream as before
        return cfg.motions[0][0]
    names = [n for n, _ in cfg.motions]
    w = np.array([w for _, w in cfg.motions], dtype=float)
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def episode_region(cfg: TrajectoryConfig, rng: np.random.Generator) -> TrajectoryConfig:
    """The episode's workspace region: ``cfg`` with a sub-box of its box (``region_scale``).

    The half-size is the box's times a factor uniform in ``cfg.region_scale``; the centre is
    uniform where the sub-box fits inside the box. ``region_scale = (1, 1)`` returns ``cfg``
    unchanged and draws nothing (older data sets keep their random stream).

    Returns
    -------
    TrajectoryConfig
        With ``center``/``half_size`` of the region (m) and ``region_scale = (1, 1)``, so that
        a generator handed it draws no region again.
    """
    if tuple(cfg.region_scale) == (1.0, 1.0):
        return cfg
    from dataclasses import replace

    scale = float(rng.uniform(*cfg.region_scale))
    half = np.asarray(cfg.half_size, dtype=float)
    centre = np.asarray(cfg.center, dtype=float) + (1.0 - scale) * half * rng.uniform(-1, 1, 3)
    return replace(
        cfg,
        center=tuple(float(c) for c in centre),
        half_size=tuple(float(h) for h in scale * half),
        region_scale=(1.0, 1.0),
    )


def describe(generator: Any) -> dict[str, Any]:
    """JSON description of a generator for ``meta/info.json``: name and class."""
    cls = type(generator)
    name = getattr(generator, "name", getattr(generator, "__name__", cls.__name__))
    where = getattr(generator, "__module__", cls.__module__)
    qual = getattr(generator, "__qualname__", cls.__qualname__)
    return {"name": str(name), "object": f"{where}.{qual}"}


def _ease(t: np.ndarray) -> np.ndarray:
    """Time warp that starts from rest: w'(0) = w''(0) = 0, w'(t) = 1 after ``RAMP`` s."""
    x = np.clip(t / RAMP, 0.0, 1.0)
    return np.where(t < RAMP, RAMP * (x**3 - 0.5 * x**4), t - 0.5 * RAMP)


def timed_reference(
    cfg: TrajectoryConfig,
    position: Callable[[np.ndarray], np.ndarray],
    duration: float,
    rng: np.random.Generator,
    motion: dict[str, Any],
    dt: float = 0.001,
    robot: RobotSpec = UR5E,
    q_start: np.ndarray = Q_HOME,
) -> JointTrajectory:
    """Joint reference for a clamp position given in time (the timed families' common part).

    Parameters
    ----------
    cfg : TrajectoryConfig
        Orientation ranges and the joint / clamp limits.
    position : callable
        ``position(t)`` (K,) s -> (K, 3) clamp origin, m, defined on [0, MAX_SLOWDOWN x
        duration]. It should start at rest; an ease-in over ``RAMP`` s is applied on top.
    duration : float
        s.
    rng : numpy.random.Generator
        Draws the orientation (independent of the path).
    motion : dict
        The family and its parameters, recorded as ``JointTrajectory.motion``.
    dt : float
        Sampling step, s.
    robot, q_start
        Kinematics and the IK branch choice (as :func:`joint_trajectory`).

    Returns
    -------
    JointTrajectory

    Raises
    ------
    SimulationError
        Out of reach, a singularity, or limits that need more than ``MAX_SLOWDOWN``.
    """
    t = np.arange(0.0, duration + 1e-9, dt)
    seed = int(rng.integers(2**63))  # one orientation draw, the same on every IK pass
    scale, horizon = 1.0, duration
    for _ in range(6):  # IK over what the slowed-down reference reaches, then check the limits
        tg = np.arange(0.0, horizon + 2 * IK_DT, IK_DT)
        pos = np.asarray(position(_ease(tg)), dtype=float)
        if pos.shape != (len(tg), 3) or not np.all(np.isfinite(pos)):
            raise SimulationError(f"the {motion.get('family')} position is not finite (K, 3)")
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])
        rot = orientation_along(cfg, s, np.random.default_rng(seed))
        q_grid = path_ik(ClampPath(s, pos, rot, np.zeros(len(s))), robot, q_start)
        qs = CubicSpline(tg, q_grid, axis=0, bc_type="clamped")  # from rest
        scale, tau = _slowdown(cfg, qs, CubicSpline(tg, pos, axis=0), t, scale)
        if scale * duration <= horizon + 1e-9:
            break
        if scale > MAX_SLOWDOWN:
            raise SimulationError(
                f"the {motion.get('family')} motion needs a {scale:.2f}x slow-down for the limits"
            )
        horizon = 1.1 * scale * duration  # a margin: the next pass may need a little more
    else:
        raise SimulationError(f"the {motion.get('family')} reference does not settle its timing")
    qd, qdd = qs(tau, 1) / scale, qs(tau, 2) / scale**2
    q = qs(tau)
    speed = clamp_distance(q, dt, robot) / duration
    return JointTrajectory(t, q, qd, speed, scale, qdd, float("nan"), dict(motion))


def _slowdown(cfg, qs, ps, t, scale):
    """Smallest uniform slow-down >= ``scale`` that meets the joint and clamp limits."""
    aj = np.array([cfg.max_joint_acceleration] * 3 + [cfg.max_wrist_acceleration] * 3)
    for _ in range(8):
        tau = t / scale
        qd, qdd = qs(tau, 1) / scale, qs(tau, 2) / scale**2
        acc = np.linalg.norm(ps(tau[::10], 2), axis=1).max() / scale**2
        excess = max(
            np.abs(qd).max() / cfg.max_joint_velocity,
            np.sqrt((np.abs(qdd) / aj).max()),
            np.sqrt(acc / cfg.max_clamp_acceleration),
        )
        if excess <= 1.0:
            return scale, tau
        scale *= excess * 1.001
    raise SimulationError(f"the reference stays {excess:.3f}x above the limits")


def _mean_speed(position: Callable[[np.ndarray], np.ndarray], duration: float) -> float:
    t = np.arange(0.0, duration, IK_DT)
    p = position(_ease(t))
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum() / duration)


class Lissajous:
    """Smooth closed curves: x_i = c_i + A_i h_i sin(k_i w t + phi_i), i = x, y, z.

    Integer ratios k in {1, 2, 3} per axis (k = (1, 2, .) is a figure-eight), amplitudes
    A_i in [amplitude_range] of the box half-size (scaled into the box's inscribed
    ellipsoid: the box corners are out of the arm's reach), w set so that the mean speed over the
    episode is the requested one. Each axis stops and reverses twice per period.
    """

    name = "lissajous"

    def __init__(self, amplitude_range: tuple[float, float] = (0.4, 0.9)) -> None:
        self.amplitude_range = amplitude_range

    def __call__(self, cfg, duration, speed, rng, dt=0.001, robot=UR5E, q_start=Q_HOME):
        """See :class:`Trajectory`."""
        k = rng.integers(1, 4, 3).astype(float)
        amp = rng.uniform(*self.amplitude_range, 3)
        # inside the ellipsoid inscribed in the box: its corners are beyond the arm's reach
        amp = amp / max(1.0, float(np.linalg.norm(amp))) * np.asarray(cfg.half_size)
        phase = rng.uniform(-np.pi, np.pi, 3)
        centre = np.asarray(cfg.center)

        def at(w: float) -> Callable[[np.ndarray], np.ndarray]:
            return lambda t: centre + amp * np.sin(np.outer(t, k * w) + phase)

        w = 1.0
        for _ in range(3):  # the mean speed is linear in w up to the partial last period
            w *= speed / max(_mean_speed(at(w), duration), 1e-9)
        motion = {
            "family": self.name,
            "ratios": k.tolist(),
            "amplitude_m": amp.tolist(),
            "phase_rad": phase.tolist(),
            "omega_rad_s": w,
        }
        return timed_reference(cfg, at(w), duration, rng, motion, dt, robot, q_start)


class PointToPoint:
    """Straight minimum-jerk moves between random targets, resting at each.

    Targets are uniform in the ellipsoid inscribed in the workspace box (its corners are out
    of the arm's reach).

    The clamp stops at every target for a rest drawn in ``rest_range`` s; with probability
    ``reverse_probability`` the next target is the previous one (straight back: a reversal).
    Moves run at ``move_speed_ratio`` x the requested speed on average, which puts the mean
    over moves and rests near the requested speed.
    """

    name = "point_to_point"

    def __init__(
        self,
        rest_range: tuple[float, float] = (0.1, 0.7),
        reverse_probability: float = 0.3,
        move_speed_ratio: float = 1.6,
    ) -> None:
        self.rest_range = rest_range
        self.reverse_probability = reverse_probability
        self.move_speed_ratio = move_speed_ratio

    @staticmethod
    def _move_time(cfg: TrajectoryConfig, dist: float, v: float) -> float:
        """Move time, s: ``dist / v``, at least what keeps the minimum-jerk peak speed
        (1.875 x mean) below ``PEAK_SPEED`` and its peak acceleration (5.77 d / T²) within
        half the clamp limit (the orientation and the joints need the rest)."""
        t_acc = np.sqrt(5.77 * dist / (0.5 * cfg.max_clamp_acceleration))
        return float(max(dist / v, 1.875 * dist / PEAK_SPEED, t_acc, 0.3))

    def _plan(self, cfg, horizon, speed, rng):
        centre, half = np.asarray(cfg.center), np.asarray(cfg.half_size)

        def target() -> np.ndarray:
            # uniform in the ellipsoid inscribed in the box (its corners are out of reach)
            u = rng.normal(size=3)
            return centre + half * u / np.linalg.norm(u) * rng.uniform() ** (1 / 3)

        pts = [target()]
        times, n_rev, t = [0.0], 0, 0.0
        v = self.move_speed_ratio * speed
        while t < horizon:
            if len(pts) > 1 and rng.uniform() < self.reverse_probability:
                nxt, n_rev = pts[-2], n_rev + 1
            else:
                nxt = target()
            move = self._move_time(cfg, np.linalg.norm(nxt - pts[-1]), v)
            t += move + rng.uniform(*self.rest_range)
            pts.append(nxt)
            times.append(t)
        return np.array(pts), np.array(times), n_rev

    def __call__(self, cfg, duration, speed, rng, dt=0.001, robot=UR5E, q_start=Q_HOME):
        """See :class:`Trajectory`."""
        pts, ends, n_rev = self._plan(cfg, MAX_SLOWDOWN * duration + RAMP, speed, rng)
        v = self.move_speed_ratio * speed
        moves = np.array(
            [
                self._move_time(cfg, np.linalg.norm(b - a), v)
                for a, b in zip(pts[:-1], pts[1:], strict=True)
            ]
        )
        starts = ends[:-1]  # segment i: the move from target i, then the rest at target i + 1

        def position(t: np.ndarray) -> np.ndarray:
            i = np.clip(np.searchsorted(ends, t, side="right") - 1, 0, len(moves) - 1)
            x = np.clip((t - starts[i]) / moves[i], 0.0, 1.0)
            blend = 10 * x**3 - 15 * x**4 + 6 * x**5  # minimum jerk: rest to rest
            return pts[i] + blend[:, None] * (pts[i + 1] - pts[i])

        motion = {
            "family": self.name,
            "n_targets": len(pts),
            "n_reversals": n_rev,
            "rest_range_s": list(self.rest_range),
            "move_speed_m_s": v,
        }
        return timed_reference(cfg, position, duration, rng, motion, dt, robot, q_start)


class Chaotic:
    """The paper's chaotic family (:func:`cablefx.sim.trajectory.joint_trajectory`)."""

    name = "chaotic"

    def __call__(self, cfg, duration, speed, rng, dt=0.001, robot=UR5E, q_start=Q_HOME):
        """See :class:`Trajectory`."""
        return joint_trajectory(cfg, duration, speed, rng, dt, robot, q_start)


for _gen in (Chaotic(), Lissajous(), PointToPoint()):
    register_trajectory(_gen.name, _gen)
#: The families that draw their workspace region per episode (:func:`episode_region`).
BUILTIN_FAMILIES = ("chaotic", "lissajous", "point_to_point")

"""Positioning metrics of a hold: steady error, settling time, overshoot, RMS error."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.robot import UR5E, RobotSpec
from cablefx.robot.kinematics import clamp_pose


def clamp_positions(q: np.ndarray, robot: RobotSpec = UR5E) -> np.ndarray:
    """Clamp-origin positions (N, 3), m, for joint trajectories ``q`` (N, 6) rad."""
    q = np.atleast_2d(np.asarray(q, float))
    return np.array([clamp_pose(qk, robot)[:3, 3] for qk in q])


def clamp_position_error(q: np.ndarray, q_ref: np.ndarray, robot: RobotSpec = UR5E) -> np.ndarray:
    """Distance (N,), m, between the clamp at ``q`` (N, 6) and at ``q_ref`` (N, 6) or (6,)."""
    p = clamp_positions(q, robot)
    q_ref = np.asarray(q_ref, float)
    p_ref = (
        clamp_positions(q_ref, robot) if q_ref.ndim == 2 else clamp_positions(q_ref[None], robot)
    )
    return np.linalg.norm(p - p_ref, axis=1)


@dataclass(frozen=True)
class PositioningMetrics:
    """One hold of a point-to-point move (lengths in mm, times in s).

    Attributes
    ----------
    steady_error_mm : float
        Mean distance to the target over the last ``window`` s of the hold.
    settling_time_s : float
        Time from ``t_start`` after which the distance stays within ``tol_mm`` (NaN: never).
    overshoot_mm : float
        Largest excursion past the target along the direction of the move (0 if none).
    overshoot_pct : float
        The same, in % of the move length.
    rms_error_mm : float
        RMS distance to the (moving) reference over the segment.
    rms_move_mm : float
        RMS distance to the reference during the move: from ``t_start`` to ``transient`` s
        after the reference arrives (NaN when ``t_arrive`` is not given).
    """

    steady_error_mm: float
    settling_time_s: float
    overshoot_mm: float
    overshoot_pct: float
    rms_error_mm: float
    rms_move_mm: float = float("nan")


def positioning_metrics(
    t: np.ndarray,
    pos: np.ndarray,
    target: np.ndarray,
    t_start: float,
    t_end: float,
    start: np.ndarray | None = None,
    ref_pos: np.ndarray | None = None,
    window: float = 0.2,
    tol_mm: float = 0.1,
    t_arrive: float | None = None,
    transient: float = 0.5,
) -> PositioningMetrics:
    """Metrics of the segment ``[t_start, t_end]`` of a move to ``target``.

    Parameters
    ----------
    t : ndarray, shape (N,)
        s.
    pos : ndarray, shape (N, 3)
        Measured positions (clamp or cable end), m.
    target : ndarray, shape (3,)
        Position held at the end of the segment, m.
    t_start, t_end : float
        Segment bounds, s (``t_start``: when the move toward ``target`` begins).
    start : ndarray, shape (3,), optional
        Where the move began (defaults to ``pos`` at ``t_start``); sets the overshoot direction.
    ref_pos : ndarray, shape (N, 3), optional
        Reference positions for the RMS tracking error (defaults to ``target``).
    window : float
        Averaging window at the end of the hold, s.
    tol_mm : float
        Settling band, mm.
    t_arrive : float, optional
        When the reference reaches ``target``, s (``t_start <= t_arrive <= t_end``).
    transient : float
        How long after ``t_arrive`` the move's transient (the overshoot, the cable's swing)
        is counted in ``rms_move_mm``, s.
    """
    t = np.asarray(t, float)
    pos = np.asarray(pos, float)
    target = np.asarray(target, float)
    seg = (t >= t_start - 1e-12) & (t <= t_end + 1e-12)
    if seg.sum() < 2:
        raise ConfigError(f"segment [{t_start}, {t_end}] s holds fewer than two samples")
    ts, ps = t[seg], pos[seg]
    dist = np.linalg.norm(ps - target, axis=1) * 1e3
    tail = ts >= t_end - window - 1e-12
    steady = float(dist[tail].mean())
    outside = np.nonzero(dist > tol_mm)[0]
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == dist.size - 1:
        settling = float("nan")
    else:
        settling = float(ts[outside[-1] + 1] - t_start)
    p0 = ps[0] if start is None else np.asarray(start, float)
    move = target - p0
    length = float(np.linalg.norm(move))
    if length > 0:
        past = (ps - target) @ (move / length) * 1e3
        over = max(0.0, float(past.max()))
        over_pct = 100.0 * over / (length * 1e3)
    else:
        over, over_pct = 0.0, 0.0
    ref = target if ref_pos is None else np.asarray(ref_pos, float)[seg]
    sq = np.sum((ps - ref) ** 2, axis=-1)
    rms = float(np.sqrt(np.mean(sq))) * 1e3
    rms_move = float("nan")
    if t_arrive is not None:
        if not (np.isfinite(t_arrive) and t_start <= t_arrive <= t_end):
            raise ConfigError(
                f"t_arrive {t_arrive} s lies outside the segment [{t_start}, {t_end}] s"
            )
        if not (np.isfinite(transient) and transient >= 0):
            raise ConfigError(f"transient must be a time >= 0 s, got {transient}")
        rms_move = float(np.sqrt(np.mean(sq[ts <= t_arrive + transient + 1e-12]))) * 1e3
    return PositioningMetrics(steady, settling, over, over_pct, rms, rms_move)

"""Input and output checks at the estimator's public boundary (docs/estimator.md, "Refused").

Everything here refuses rather than coerces: only real floating or integer arrays, finite
where a value is required, within the plausibility bounds of :class:`FeaturePath`. The
estimator's hot path (one complete float64 frame per ``step``) has fused fast checks that fall
back to the precise ones, which name the problem, only when they fail.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from cablefx.config.errors import DataError
from cablefx.estimator.feature_path import (
    LEGACY_GRIPPER_VELOCITY,
    SPEED_LIMIT,
    TWIST_HOWTO,
    TWIST_LIMITS,
    FeaturePath,
)
from cablefx.estimator.history import HISTORY_GAP_RTOL
from cablefx.representation import interpolation_weights


class EstimatorInputError(DataError):
    """Too many feature points are missing for a trustworthy estimate."""


TOO_FAST = (
    f"a feature point moves faster than {SPEED_LIMIT:g} m/s (frame times too close, or a "
    "glitch): not a motion of the cable"
)
_LIN2, _ANG2 = TWIST_LIMITS[0] ** 2, TWIST_LIMITS[1] ** 2


def real_array(name: str, a: Any) -> np.ndarray:
    """``a`` as float64, refusing every dtype that is not real floating or integer.

    Parameters
    ----------
    name : str
        Named in the error.
    a : array_like

    Returns
    -------
    ndarray, float64

    Raises
    ------
    DataError
        Complex, bool, timedelta64, datetime64, object, string or otherwise non-numeric input.
    """
    arr = a if isinstance(a, np.ndarray) else None
    if arr is None:
        try:
            arr = np.asarray(a)
        except (TypeError, ValueError) as exc:
            raise DataError(f"{name} must be a numeric array: {exc}") from None
    if arr.dtype.kind not in "fiu":
        raise DataError(
            f"{name} must be a real floating or integer array, got dtype {arr.dtype} "
            "(complex, bool, timedelta64, datetime64, object and strings are refused)"
        )
    if arr.dtype == np.float64:
        return arr
    with np.errstate(over="ignore"):
        out = arr.astype(np.float64)
    return out


def check_twist(twist: Any, n: int | None) -> np.ndarray:
    """Validated gripper twist(s): (6,) when ``n`` is None, else (n, 6); finite, in range."""
    tw = real_array("twist", twist)
    want = (6,) if n is None else (n, 6)
    if tw.shape != want:
        raise DataError(f"twist must be shaped {want} ([v; ω], m/s and rad/s), got {tw.shape}")
    if not np.isfinite(tw).all():
        raise DataError("twist must be finite (the robot's encoders always know it)")
    lin = np.linalg.norm(tw[..., :3], axis=-1)
    ang = np.linalg.norm(tw[..., 3:], axis=-1)
    if (lin > TWIST_LIMITS[0]).any() or (ang > TWIST_LIMITS[1]).any():
        raise DataError(
            f"twist exceeds {TWIST_LIMITS[0]:g} m/s or {TWIST_LIMITS[1]:g} rad/s: not a gripper "
            "motion (is it in m/s and rad/s?)"
        )
    return tw


def fast_twist(twist: Any) -> np.ndarray:
    """:func:`check_twist` of one twist (6,), with a scalar fast path for float64 arrays.

    Squared norms of NaN or ±inf never pass ``<=``, so such a twist takes the precise path,
    which raises the error naming it.
    """
    if type(twist) is np.ndarray and twist.dtype == np.float64 and twist.shape == (6,):
        a, b, c, d, e, f = twist.tolist()
        if a * a + b * b + c * c <= _LIN2 and d * d + e * e + f * f <= _ANG2:
            return twist
    return check_twist(twist, None)


def points_array(name: str, a: Any, m: int, ndims: tuple[int, ...]) -> np.ndarray:
    """``a`` as float64 (…, m, 3) with ``ndim`` in ``ndims``; NaN allowed (missing), ±inf not."""
    arr = real_array(name, a)
    if arr.ndim not in ndims or arr.shape[-2:] != (m, 3):
        want = " or ".join("(m, 3)" if n == 2 else "(B, m, 3)" for n in ndims)
        raise DataError(f"{name} must be shaped {want} with m = {m}, got shape {arr.shape}")
    if np.isinf(arr).any():
        where = tuple(int(i) for i in np.argwhere(np.isinf(arr))[0])
        raise DataError(f"{name} holds an infinite value at index {where} (NaN = missing)")
    return arr


def fast_frame_ok(path: FeaturePath, p: np.ndarray) -> bool:
    """Whether a float64 (m, 3) frame is complete *and* plausible, in one fused pass.

    Two reductions give the bounding box; NaN or ±inf anywhere makes the squared span NaN or
    inf, which fails the span test, so False means "run the precise checks", never "bad".
    """
    hi, lo = p.max(axis=0).tolist(), p.min(axis=0).tolist()
    lim = path._coord_lim
    if not (max(hi) <= lim and -min(lo) <= lim):
        return False
    s2 = (hi[0] - lo[0]) ** 2 + (hi[1] - lo[1]) ** 2 + (hi[2] - lo[2]) ** 2
    return path._span_lo**2 <= s2 <= path._span_hi**2


def screen(path: FeaturePath, p: np.ndarray, pm: np.ndarray, what: str, raise_: bool) -> np.ndarray:
    """(B, m, 3) positions, (B, m) measured → (B,) usable frames; raises when ``raise_``.

    Usable: enough points measured (:meth:`FeaturePath.usable`) and plausible.
    """
    enough = path.usable(pm)
    plausible, reasons = path.plausible(p, pm)
    usable = enough & plausible
    if not usable.all() and raise_:
        first = int(np.argmin(usable))
        if not enough[first]:
            why = (
                f"fewer than {path.min_points} of {path.m} feature points measured or both "
                "cable ends missing; the estimate would be a guess"
            )
        else:
            why = reasons[int(np.flatnonzero(~plausible).tolist().index(first))]
            why = f"not a measurement of this cable ({why})"
        raise EstimatorInputError(
            f"{what}: {int((~usable).sum())} frame(s) refused, first {first}: {why} "
            "(on_insufficient='nan' returns NaN instead)"
        )
    return usable


def scatter_checked(
    w: np.ndarray, usable: np.ndarray, what: str, raise_: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Usable rows' wrenches (K, 6) → (B, 6) and the final usable mask (B,).

    A non-finite estimate is refused like an unusable frame: raised when ``raise_``, else NaN.
    """
    out = np.full((len(usable), 6), np.nan)
    out[usable] = w
    bad = usable & ~np.isfinite(out).all(axis=1)
    if bad.any():
        if raise_:
            raise EstimatorInputError(
                f"{what}: the model's estimate is not finite for {int(bad.sum())} frame(s) "
                f"(first {int(np.argmax(bad))}); the input lies outside what it can answer"
            )
        out[bad] = np.nan
        usable = usable & ~bad
    return out, usable


def fill_frames(a: np.ndarray, measured: np.ndarray, arc: np.ndarray) -> np.ndarray:
    """Pure Bézier fill (μ = 0) of independent frames (B, m, 3); unusable rows left as 0."""
    if measured.all():
        return a.copy()
    out = np.where(measured[..., None], a, 0.0)
    patterns, inverse = np.unique(measured, axis=0, return_inverse=True)
    for k, pat in enumerate(patterns):
        if pat.all() or pat.sum() < 2:
            continue
        rows = np.flatnonzero(inverse.reshape(-1) == k)
        out[rows] = interpolation_weights(pat, arc) @ out[rows]
    return out


def time_value(name: str, t: Any) -> float:
    """A real, finite time in s as float; bool and non-numbers are refused."""
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, float, np.floating, np.integer)):
        raise DataError(f"{name} must be a real number of seconds, got {type(t).__name__}")
    if not math.isfinite(t):
        raise DataError(f"{name} must be a finite time in s, got {t!r}")
    return float(t)


def finite32(x: np.ndarray) -> np.ndarray:
    """Refuse a float32 model input that overflowed (or is NaN)."""
    if not np.isfinite(x).all():
        raise EstimatorInputError("the encoded input is not finite in float32 (absurd velocities?)")
    return x


def missing_twist(path: FeaturePath, warned: bool) -> bool:
    """No twist given where node 0's velocity is derived: a twist run raises (saying how to get
    one), a legacy run warns once (returns True once it has warned), a difference run is fine.
    """
    if path.needs_twist:
        raise DataError(f"this run was trained with gripper_velocity='twist': {TWIST_HOWTO}")
    if path.gripper_velocity == LEGACY_GRIPPER_VELOCITY and not warned:
        warnings.warn(
            "run saved before gripper_velocity was recorded: it was trained on the "
            "simulator's node-0 velocity; without twist= node 0 is differenced instead "
            "(docs/estimator.md, 'Runs saved before')",
            stacklevel=4,
        )
        return True
    return warned


def warn_unmatched_history(history: int, dt: float, error: float, where: str) -> bool:
    """Warn when a history run's frames cannot give it the history it learned.

    A history run (``efm_seq``, ``efm_stack``) stacks the frames nearest to ``dt``, 2 ``dt``,
    … before each frame (:mod:`cablefx.estimator.history`), so any camera at the run's rate or
    faster serves it. Frames too sparse for that (a slower camera, a long drop) leave a lag
    more than ``HISTORY_GAP_RTOL`` ``dt`` from any frame. Warns (``RuntimeWarning``), never
    refuses.

    Parameters
    ----------
    history : int
        Frames per sample; 1 never warns.
    dt : float
        The run's frame period, s.
    error : float
        The largest distance of a chosen frame from its lag's time, in ``dt``
        (:func:`~cablefx.estimator.history.lag_error`).
    where : str
        Names the call in the message.

    Returns
    -------
    bool
        Whether it warned.
    """
    if history <= 1 or not error > HISTORY_GAP_RTOL:
        return False
    warnings.warn(
        f"{where}: this run stacks {history} frames {dt:.4g} s apart (its data's frame period), "
        f"but the nearest frame lies {error * dt:.4g} s off: the history it sees is not the one "
        f"it learned (a camera slower than {1 / dt:.4g} Hz, or a dropped frame; docs/estimator.md, "
        "'History runs and the frame rate')",
        RuntimeWarning,
        stacklevel=3,
    )
    return True

"""The streaming half of :class:`~cablefx.estimator.estimator.CableEffectEstimator`.

One call of :meth:`_Streaming.step` per control tick (docs/estimator.md, "Streaming"): the
stream's state (the feature path's filler and history, the last time, the cached estimate)
lives here, apart from the offline path (``predict`` over given frames). It is a base class
of the estimator, not a class of its own: it uses the estimator's feature path, input checks
and model call (``path``, ``_points``, ``_screen``, ``_record``, ``_checked``, ``_twist_for``,
``_axis_for``, ``_wrench``), which ``CableEffectEstimator.__init__`` sets up.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from cablefx.config.errors import DataError
from cablefx.estimator.feature_path import SPEED_LIMIT
from cablefx.estimator.history import HISTORY_GAP_RTOL
from cablefx.estimator.validation import (
    TOO_FAST,
    EstimatorInputError,
    fast_frame_ok,
    fast_twist,
    time_value,
    warn_unmatched_history,
)


class _Streaming:
    """``reset`` and ``step`` of :class:`~cablefx.estimator.estimator.CableEffectEstimator`."""

    # Streaming -------------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the stream (a new episode): filler memory, velocities, history, cache."""
        self._stream = self.path.stream()
        self._t_last: float | None = None
        self._cached: np.ndarray | None = None
        self._gaps_warned = False  # a history run warns once per stream about its frame rate

    def step(
        self,
        t: float,
        positions: Any = None,
        *,
        twist: Any = None,
        frame_time: float | None = None,
        orientation: Any = None,
    ) -> np.ndarray:
        """Streaming estimate, one call per control tick (docs/estimator.md, "Streaming").

        Parameters
        ----------
        t : float
            The caller's clock, s, non-decreasing (e.g. ``time.monotonic()`` or the control
            loop's time); only ordered, never differenced unless it is the frame time too.
        positions : array_like, shape (m, 3), optional
            A camera frame: feature points, world frame, m; NaN marks a missing point.
            None: no new frame, the cached estimate of the last frame is returned.
        twist : array_like, shape (6,), optional
            Gripper twist ``[v; ω]`` at the frame, m/s and rad/s, world frame; read with a new
            frame only. Required by runs trained with ``gripper_velocity="twist"``.
        frame_time : float, optional
            Capture time of ``positions``, s, same clock as ``t`` (default ``t``). Equal to the
            last frame's: the same frame again, the cached estimate is returned.
        orientation : array_like, shape (4,) or (3, 3), optional
            Gripper clamp (TCP) orientation at the frame, world frame: unit quaternion w x y z
            or rotation matrix; read with a new frame only. Required by runs with the tool
            axis; validated and ignored by the others.

        Returns
        -------
        ndarray, shape (6,)
            ``[F, T]``, N and N·m, finite. Velocities are backward differences over the frame
            times (zero on the first frame); before ``history`` frames were seen the history is
            padded with the first frame.

        Raises
        ------
        EstimatorInputError
            The frame is unusable or implausible, or its estimate not finite; with
            ``on_insufficient="nan"`` a NaN wrench is returned instead, ``last_valid = False``.
            Either way the stream (filler, history, cached estimate) is left as it was.
        DataError
            Bad t, frame time, dtype, shape or twist; the stream is left as it was.
        """
        t = time_value("t", t)
        if self._t_last is not None and t < self._t_last:
            raise DataError(f"t = {t} s is before the previous call's {self._t_last} s")
        ft = t if frame_time is None else time_value("frame_time", frame_time)
        if positions is None or ft == self._stream.frame_time:
            if self._cached is None:
                return self._no_frame(t)
            self._t_last = t
            return self._cached.copy()
        if ft > t:
            raise DataError(f"frame_time {ft} s is after t = {t} s: a frame from the future")
        if self._stream.frame_time is not None and not ft > self._stream.frame_time:
            last = self._stream.frame_time
            raise DataError(f"frame_time {ft} s is before the last frame's, {last} s")
        p = positions
        if (
            type(p) is np.ndarray
            and p.dtype == np.float64
            and p.shape == self._frame_shape
            and fast_frame_ok(self.path, p)
        ):
            # The usual frame: complete and plausible, found in one fused pass.
            tw = self._twist1(twist)
            ax = self._axis_for(orientation, None)
            complete = True
        else:
            p = self._points("positions", positions, (2,))  # precise dtype/shape/±inf errors
            complete = bool(np.isfinite(p).all())
            tw = self._twist1(twist)
            ax = self._axis_for(orientation, None)
            usable = self._screen(p[None], ~np.isnan(p).any(axis=-1)[None], f"step at t={t} s")
            if not usable[0]:
                self._record(usable)
                return np.full(6, np.nan)
        stream = self._stream
        hp, hv = stream.push(p, ft, complete, tw, ax)
        try:
            w = self._estimate(hp, hv, t)
        except BaseException:
            stream.rollback()  # a refused frame leaves no trace
            raise
        if w is None:
            stream.rollback()
            return np.full(6, np.nan)
        stream.commit()
        if stream.lag_error > HISTORY_GAP_RTOL and not self._gaps_warned:  # history runs only
            self._gaps_warned = warn_unmatched_history(
                self.history, self.dt, stream.lag_error, f"step at t={t} s"
            )
        self._t_last = t
        self._cached = w[0]
        self.last_valid = True
        self.last_valid_mask = _ONE_TRUE
        return w[0].copy()

    def _twist1(self, twist: Any) -> np.ndarray | None:
        return self._twist_for(None, None) if twist is None else fast_twist(twist)

    def _estimate(self, hp: np.ndarray, hv: np.ndarray, t: float) -> np.ndarray | None:
        """Wrench (1, 6) of the states pushed at ``t`` s; None (recorded) or raised if refused."""
        # Two reductions and no temporary; NaN fails both comparisons. Older frames passed.
        if not (hv.max() <= SPEED_LIMIT and hv.min() >= -SPEED_LIMIT):
            if self.on_insufficient == "raise":
                raise EstimatorInputError(f"step at t={t} s: {TOO_FAST}")
            self._record(np.zeros(1, dtype=bool))
            return None
        w = self._wrench(hp, hv)
        if not all(map(math.isfinite, w.ravel().tolist())):  # 6 scalars: faster than np
            self._checked(w, np.ones(1, dtype=bool), f"step at t={t} s")  # raises or records
            return None
        return w

    def _no_frame(self, t: float) -> np.ndarray:
        if self.on_insufficient == "raise":
            raise EstimatorInputError(f"step at t={t} s: no camera frame yet, nothing to reuse")
        self._record(np.zeros(1, dtype=bool))
        return np.full(6, np.nan)


_ONE_TRUE = np.ones(1, dtype=bool)
_ONE_TRUE.flags.writeable = False

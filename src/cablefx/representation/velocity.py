"""Velocities of the feature points from their positions: the real cell has no velocity sensor.

Offline (whole episodes) the default is a central difference and, if asked, a zero-phase
Butterworth low-pass (``scipy.signal.sosfiltfilt``). Online (:class:`OnlineVelocity`) it is the
backward difference of Eq. (4) and a causal Butterworth (``scipy.signal.sosfilt``), which lags.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy import signal

from cablefx.config.errors import ConfigError, DataError

from ._checks import check_finite, check_int, check_positive

Scheme = Literal["central", "backward"]


def _lowpass(cutoff_hz: float, dt: float, order: int) -> np.ndarray:
    nyquist = 0.5 / dt
    if not 0 < cutoff_hz < nyquist:
        raise ConfigError(
            f"cutoff_hz must lie in (0, {nyquist:g}) Hz, the Nyquist band for dt={dt:g} s; "
            f"got {cutoff_hz!r}"
        )
    return signal.butter(order, cutoff_hz, btype="low", fs=1.0 / dt, output="sos")


def finite_difference(
    positions: np.ndarray,
    dt: float,
    axis: int = 0,
    cutoff_hz: float | None = None,
    filter_order: int = 2,
    scheme: Scheme = "central",
) -> np.ndarray:
    """Velocities by finite differences along a time axis, optionally low-pass filtered.

    Parameters
    ----------
    positions : ndarray, shape (..., T, ...)
        Positions in m sampled every ``dt`` along ``axis``; no NaN (fill missing points first).
    dt : float
        Sampling period, s.
    axis : int
        Time axis (default 0, e.g. positions shaped (T, m, 3)).
    cutoff_hz : float or None
        Cut-off of a Butterworth low-pass applied to the velocity, Hz; None (default) for none.
        ``"central"`` filters forwards and backwards (zero phase, order doubled); ``"backward"``
        filters causally, as the online estimator does.
    filter_order : int
        Butterworth order (default 2).
    scheme : {"central", "backward"}
        ``"central"``: second-order central differences, one-sided at the ends (``np.gradient``).
        ``"backward"``: ``(p[t] - p[t-1]) / dt`` as in Eq. (4), zero at the first sample, so the
        result depends on the past only and equals :class:`OnlineVelocity` sample for sample.

    Returns
    -------
    ndarray, same shape as ``positions``
        Velocities, m/s.
    """
    p = np.asarray(positions, dtype=float)
    dt = check_positive("dt (s)", dt)
    if p.ndim == 0 or not -p.ndim <= axis < p.ndim:
        raise DataError(f"axis {axis} is not an axis of positions shaped {p.shape}")
    n_t = p.shape[axis]
    if n_t < 2:
        raise DataError(f"need at least 2 samples along the time axis {axis}, got {n_t}")
    check_finite("positions", p)
    if scheme == "central":
        v = np.gradient(p, dt, axis=axis)
    elif scheme == "backward":
        d = np.diff(p, axis=axis) / dt
        v = np.concatenate([np.zeros_like(np.take(d, [0], axis=axis)), d], axis=axis)
    else:
        raise ConfigError(f"scheme must be 'central' or 'backward', got {scheme!r}")
    if cutoff_hz is None:
        return v
    sos = _lowpass(
        check_positive("cutoff_hz", cutoff_hz), dt, check_int("filter_order", filter_order, 1)
    )
    if scheme == "backward":
        # Filter along axis 0 and start the filter at rest on the first velocity, not at zero.
        v0 = np.moveaxis(v, axis, 0)
        zi = signal.sosfilt_zi(sos).reshape(sos.shape[0], 2, *([1] * (v0.ndim - 1))) * v0[:1]
        return np.moveaxis(signal.sosfilt(sos, v0, axis=0, zi=zi)[0], 0, axis)
    padlen = min(3 * (2 * sos.shape[0] + 1), n_t - 1)
    return signal.sosfiltfilt(sos, v, axis=axis, padlen=padlen)


class OnlineVelocity:
    """Frame-by-frame velocity: backward difference (Eq. 4) and optional causal low-pass.

    Parameters
    ----------
    dt : float
        Sampling period, s.
    cutoff_hz : float or None
        Butterworth cut-off, Hz; None for the raw difference.
    filter_order : int
        Butterworth order.

    Notes
    -----
    The first frame has no predecessor: its velocity is zero, which is right for episodes that
    start at rest (the simulator's do) and otherwise wrong for one sample.
    """

    def __init__(self, dt: float, cutoff_hz: float | None = None, filter_order: int = 2) -> None:
        self.dt = check_positive("dt (s)", dt)
        self.sos = (
            None
            if cutoff_hz is None
            else _lowpass(
                check_positive("cutoff_hz", cutoff_hz), self.dt,
                check_int("filter_order", filter_order, 1),
            )
        )  # fmt: skip
        self.reset()

    def reset(self) -> None:
        """Forget the history (start of a new episode)."""
        self._last: np.ndarray | None = None
        self._zi: np.ndarray | None = None

    def update(self, positions: np.ndarray, dt: float | None = None) -> np.ndarray:
        """Velocity of the frame ``positions`` (any shape, m), in m/s, same shape.

        ``dt`` (s) is the time since the previous frame when it differs from the nominal rate
        (a stream measured at 10 Hz fed to a model trained at 20 Hz); the low-pass filter, if
        any, keeps its nominal design.
        """
        step = self.dt if dt is None else check_positive("dt (s)", dt)
        p = np.asarray(positions, dtype=float)
        check_finite("positions", p)
        if self._last is not None and self._last.shape != p.shape:
            raise DataError(f"frame shape changed from {self._last.shape} to {p.shape}")
        return self._update(p, step)

    def _update(self, p: np.ndarray, step: float) -> np.ndarray:
        """:meth:`update` without the checks, for callers that validated ``p`` (finite float
        array of the stream's shape) and ``step`` (s, > 0) themselves: the real-time path."""
        v = np.zeros_like(p) if self._last is None else (p - self._last) / step
        self._last = p.copy()
        if self.sos is None:
            return v
        flat = v.reshape(1, -1)
        if self._zi is None:
            self._zi = signal.sosfilt_zi(self.sos)[:, :, None] * flat[None, :, :]
        out, self._zi = signal.sosfilt(self.sos, flat, axis=0, zi=self._zi)
        return out.reshape(p.shape)

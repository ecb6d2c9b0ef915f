"""Missing feature points, Eq. (4): quadratic Bézier between the nearest measured neighbours,
blended with the point's last measurement by ``mu = exp(-(t - t_o) / tau)``.

The construction (``docs/missing_points.md``) is linear in the measured positions, so for each
pattern of measured points it reduces to one (m, m) weight matrix, cached and applied to every
frame with that pattern: offline filling of a whole episode is a handful of matrix products.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from cablefx.config.errors import ConfigError, DataError

from ._checks import as_points, check_positive
from .velocity import OnlineVelocity, Scheme, finite_difference


def _arc(arc: np.ndarray | None, m: int) -> tuple[float, ...]:
    if arc is None:
        return tuple(float(i) for i in range(m))
    a = np.asarray(arc, dtype=float)
    if a.shape != (m,):
        raise ConfigError(
            f"arc must hold one arc position per feature point, shape ({m},), got {a.shape}"
        )
    if not np.all(np.isfinite(a)) or np.any(np.diff(a) <= 0):
        raise ConfigError("arc positions must be finite and strictly increasing from the gripper")
    return tuple(float(x) for x in a)


def _lagrange(
    nodes: list[int], s: tuple[float, ...], x: float, m: int, derivative: bool
) -> np.ndarray:
    """Weights over the m points of the quadratic (or line) through ``nodes``, at arc ``x``."""
    w = np.zeros(m)
    xs = [s[j] for j in nodes]
    for a, j in enumerate(nodes):
        others = [xs[b] for b in range(len(nodes)) if b != a]
        denom = np.prod([xs[a] - o for o in others])
        if derivative:
            num = sum(
                np.prod([x - o for c, o in enumerate(others) if c != q]) for q in range(len(others))
            )
        else:
            num = np.prod([x - o for o in others])
        w[j] = num / denom
    return w


def _stencil(measured: list[int], k: int) -> list[int]:
    """Three measured points around measured[k], centred where possible, fewer if there are not."""
    if len(measured) == 2:
        return measured
    lo = min(max(k - 1, 0), len(measured) - 3)
    return measured[lo : lo + 3]


@lru_cache(maxsize=1024)
def _weights(mask: tuple[bool, ...], s: tuple[float, ...]) -> np.ndarray:
    m = len(mask)
    measured = [j for j in range(m) if mask[j]]
    w = np.eye(m)
    for i in range(m):
        if mask[i]:
            continue
        after = [k for k, j in enumerate(measured) if j > i]
        if not after or after[0] == 0:
            # End gap: extrapolate the quadratic through the three nearest measured points, whose
            # derivative at the last measured point is the one-sided tangent.
            k = len(measured) - 1 if not after else 0
            w[i] = _lagrange(_stencil(measured, k), s, s[i], m, derivative=False)
            continue
        kn = after[0]
        o, n = measured[kn - 1], measured[kn]
        h = s[n] - s[o]
        t_o = _lagrange(_stencil(measured, kn - 1), s, s[o], m, derivative=True)
        t_n = _lagrange(_stencil(measured, kn), s, s[n], m, derivative=True)
        e_o, e_n = np.eye(m)[o], np.eye(m)[n]
        # Exact for any quadratic curve; the average of the two ends halves the tangent errors.
        control = 0.5 * ((e_o + 0.5 * h * t_o) + (e_n - 0.5 * h * t_n))
        u = (s[i] - s[o]) / h
        w[i] = (1 - u) ** 2 * e_o + 2 * u * (1 - u) * control + u**2 * e_n
    w.flags.writeable = False
    return w


def interpolation_weights(measured: np.ndarray, arc: np.ndarray | None = None) -> np.ndarray:
    """Linear map from one frame's measured points to the whole cable (the Bézier of Eq. 4).

    Parameters
    ----------
    measured : ndarray of bool, shape (m,)
        True where the feature point was measured; at least 2 must be.
    arc : ndarray, shape (m,), optional
        Arc positions of the feature points along the cable from the gripper (any unit, strictly
        increasing); default ``0, 1, ..., m-1`` (evenly spaced points). Pass the node indices of a
        :class:`~cablefx.representation.feature_config.FeatureConfig` for configured points.

    Returns
    -------
    ndarray, shape (m, m)
        ``W`` with ``filled = W @ positions``; rows of measured points are unit rows and columns of
        missing points are zero, so their (NaN) values may be replaced by anything finite.
    """
    mask = np.asarray(measured, dtype=bool)
    if mask.ndim != 1:
        raise DataError(
            f"measured must be a 1-D mask over the feature points, got shape {mask.shape}"
        )
    if mask.sum() < 2:
        raise DataError(
            f"only {int(mask.sum())} of {mask.size} feature points measured: at least 2 are needed "
            "to interpolate the cable"
        )
    return _weights(tuple(bool(b) for b in mask), _arc(arc, mask.size))


class Filled(NamedTuple):
    """A filled episode: positions (T, m, 3) in m, velocities (T, m, 3) in m/s, measured (T, m)."""

    positions: np.ndarray
    velocities: np.ndarray
    measured: np.ndarray


def _mu(elapsed: np.ndarray, tau: float) -> np.ndarray:
    if tau == 0:
        return np.zeros_like(elapsed)
    return np.exp(-elapsed / tau)


def fill_missing(
    positions: np.ndarray,
    dt: float | None = None,
    times: np.ndarray | None = None,
    tau: float = 0.05,
    arc: np.ndarray | None = None,
    cutoff_hz: float | None = None,
    scheme: Scheme = "central",
) -> Filled:
    """Fill the missing points of a whole episode (offline Eq. 4) and difference the velocities.

    Parameters
    ----------
    positions : ndarray, shape (T, m, 3)
        Measured positions, m; a point with any NaN coordinate counts as missing.
    dt : float, optional
        Sampling period, s; needed for the velocities (and for ``mu`` when ``times`` is None).
    times : ndarray, shape (T,), optional
        Sample times, s, increasing; default ``arange(T) * dt``.
    tau : float
        Decay time of the blend with the last measurement, s (default 0.05); 0 gives the pure
        Bézier. A point never measured before uses ``mu = 0``.
    arc : ndarray, shape (m,), optional
        Arc positions of the points, see :func:`interpolation_weights`.
    cutoff_hz : float, optional
        Low-pass cut-off for the velocities, see :func:`~.velocity.finite_difference`.
    scheme : {"central", "backward"}
        Finite-difference scheme for the velocities.

    Returns
    -------
    Filled
        Positions with every point filled, their velocities (zeros if ``T == 1``) and the mask.

    Raises
    ------
    DataError
        If the shape is wrong or a frame has fewer than 2 measured points (the first one is named).
    """
    p = as_points("positions", positions, min_points=2)
    if p.ndim != 3:
        raise DataError(f"positions must be shaped (T, m, 3) for an episode, got {p.shape}")
    n_t, m, _ = p.shape
    tau = check_positive("tau (s)", tau, allow_zero=True)
    if times is None:
        if dt is None:
            raise ConfigError("fill_missing needs dt (s) or times (s)")
        times = np.arange(n_t) * check_positive("dt (s)", dt)
    times = np.asarray(times, dtype=float)
    if times.shape != (n_t,) or np.any(np.diff(times) <= 0) or not np.all(np.isfinite(times)):
        raise DataError(f"times must be finite and increasing, shape ({n_t},), got {times.shape}")
    if dt is None:
        dt = float(np.median(np.diff(times))) if n_t > 1 else 1.0
    measured = np.all(np.isfinite(p), axis=-1)
    n_meas = measured.sum(axis=1)
    if np.any(n_meas < 2):
        t0 = int(np.argmax(n_meas < 2))
        raise DataError(
            f"frame {t0} has only {int(n_meas[t0])} of {m} feature points measured (and "
            f"{int((n_meas < 2).sum())} frames like it): at least 2 are needed, the cable is not "
            "invented"
        )
    s = _arc(arc, m)
    zeroed = np.where(measured[..., None], p, 0.0)
    out = zeroed.copy()
    patterns, inverse = np.unique(measured, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    for k, pattern in enumerate(patterns):
        if pattern.all():
            continue
        frames = np.flatnonzero(inverse == k)
        out[frames] = np.einsum("ij,tjc->tic", _weights(tuple(pattern.tolist()), s), zeroed[frames])
    missing = ~measured
    if tau > 0 and missing.any():
        # Index of each point's last measurement so far (-1 before the first one).
        idx = np.where(measured, np.arange(n_t)[:, None], -1)
        last = np.maximum.accumulate(idx, axis=0)
        seen = missing & (last >= 0)
        tt, ii = np.nonzero(seen)
        mu = _mu(times[tt] - times[last[tt, ii]], tau)[:, None]
        out[tt, ii] = (1 - mu) * out[tt, ii] + mu * p[last[tt, ii], ii]
    vel = (
        np.zeros_like(out)
        if n_t < 2
        else finite_difference(out, dt, axis=0, cutoff_hz=cutoff_hz, scheme=scheme)
    )
    return Filled(out, vel, measured)


class MissingPointFiller:
    """Online Eq. (4): fed one frame at a time, keeps each point's last measurement.

    Parameters
    ----------
    m : int
        Number of feature points.
    dt : float
        Sampling period, s (used for the velocities and as the default clock).
    tau : float
        Blend decay time, s (0 for the pure Bézier).
    arc : ndarray, shape (m,), optional
        Arc positions, see :func:`interpolation_weights`.
    cutoff_hz : float, optional
        Causal low-pass of the velocities, Hz.

    Notes
    -----
    Velocities are backward differences of the filled positions, so the filler reproduces
    :func:`fill_missing` with ``scheme="backward"`` sample for sample.
    """

    def __init__(
        self,
        m: int,
        dt: float,
        tau: float = 0.05,
        arc: np.ndarray | None = None,
        cutoff_hz: float | None = None,
    ) -> None:
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 2:
            raise ConfigError(f"m must be an integer >= 2, got {m!r}")
        self.m = int(m)
        self.dt = check_positive("dt (s)", dt)
        self.tau = check_positive("tau (s)", tau, allow_zero=True)
        self.arc = _arc(arc, self.m)
        self._velocity = OnlineVelocity(self.dt, cutoff_hz)
        self.reset()

    def reset(self) -> None:
        """Forget the history (start of a new episode)."""
        self._last_p = np.full((self.m, 3), np.nan)
        self._last_t = np.full(self.m, np.nan)
        self._ones = np.ones(self.m)  # update_measured's fresh all-equal time row, cheaply
        self._t_prev: float | None = None
        self._count = 0
        self._velocity.reset()

    def update(
        self, positions: np.ndarray, t: float | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Fill one frame.

        Parameters
        ----------
        positions : ndarray, shape (m, 3)
            Measured positions, m; NaN rows are missing points.
        t : float, optional
            Time of the frame, s; default ``frame count * dt``.

        Returns
        -------
        positions, velocities : ndarray, shape (m, 3)
            Filled positions (m) and velocities (m/s).
        """
        p = as_points("positions", positions)
        if p.shape != (self.m, 3):
            raise DataError(f"frame must be shaped ({self.m}, 3), got {p.shape}")
        t = self._count * self.dt if t is None else float(t)
        mask = np.all(np.isfinite(p), axis=-1)
        if mask.all():
            return self.update_measured(p, t)
        self._check_time(t)
        n_meas = int(mask.sum())
        # The weights straight from the cache: interpolation_weights would re-validate the arc
        # on every frame. It still raises the "at least 2" error.
        w = _weights(tuple(mask.tolist()), self.arc) if n_meas >= 2 else interpolation_weights(mask)
        out = w @ np.where(mask[:, None], p, 0.0)
        held = ~mask & np.isfinite(self._last_t)
        if self.tau > 0 and held.any():
            mu = _mu(t - self._last_t[held], self.tau)[:, None]
            out[held] = (1 - mu) * out[held] + mu * self._last_p[held]
        step = None if self._t_prev is None else t - self._t_prev
        # New arrays, never writes into the old ones: a snapshot() holds plain references.
        self._last_p = np.where(mask[:, None], p, self._last_p)
        self._last_t = np.where(mask, t, self._last_t)
        return self._advance(out, t, step)

    def _check_time(self, t: float) -> None:
        if self._t_prev is not None and not t > self._t_prev:
            raise DataError(f"frame time {t} s is not after the previous one, {self._t_prev} s")

    def update_measured(self, p: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`update` of a frame whose every point is finite, ``p`` float (m, 3), t in s.

        Eq. 4 is then the identity (the weights are the unit matrix, nothing is held), so the
        interpolation is skipped; the caller vouches that ``p`` is finite and shaped (m, 3).
        """
        self._check_time(t)
        step = None if self._t_prev is None else t - self._t_prev
        out = p.copy()
        self._last_p = out
        self._last_t = self._ones * t  # a new array: snapshots share the old one
        return self._advance(out, t, step)

    def snapshot(self) -> tuple:
        """The filler's state, for :meth:`restore`: O(1), the state is never written in place."""
        v = self._velocity
        return (self._last_p, self._last_t, self._t_prev, self._count, v._last, v._zi)

    def restore(self, state: tuple) -> None:
        """Return to a :meth:`snapshot` (a refused frame leaves no trace)."""
        v = self._velocity
        self._last_p, self._last_t, self._t_prev, self._count, v._last, v._zi = state

    def _advance(
        self, out: np.ndarray, t: float, step: float | None
    ) -> tuple[np.ndarray, np.ndarray]:
        self._t_prev = t
        self._count += 1
        # Velocities from the actual time between frames, not the nominal rate. A finite t
        # after t_prev gives a step > 0; only an infinite one needs the velocity's own check.
        if step is not None and not step < math.inf:
            return out, self._velocity.update(out, dt=step)
        return out, self._velocity._update(out, self.dt if step is None else step)

"""Marker tracking: one Kalman filter per feature point, with gating and the cable's geometry.

A camera delivers each marker's position with millimetre noise, centimetric outliers at speed
(blur, a wrong face normal) and dropouts; it never measures a velocity. :class:`MarkerTracker`
turns such frames into filtered positions and velocities (docs/perception.md, "Marker
tracking"):

* a constant-velocity (``"cv"``) or constant-acceleration (``"ca"``) Kalman filter per marker,
  driven by white acceleration (jerk) noise, with the frame's own capture time in every step;
* a Mahalanobis (χ², 3 degrees of freedom) gate on each detection's innovation;
* the cable's geometry: a detection farther from its neighbours than an inextensible cable
  allows (chord ≤ arc length) is rejected;
* prediction of a lost marker for at most ``max_gap`` s, then NaN (the feature path's Eq. 4
  filler takes over).

Plain NumPy, vectorised over the markers. With isotropic measurement and process noise every
axis of a marker has the same covariance, so the filter keeps one (k, k) covariance per marker
(k = 2 for CV, 3 for CA) and applies it to the three axes at once: ~10× less work than a
generic 6- or 9-state filter per marker, which matters in a 1 kHz loop
(benchmarks/bench_tracking.py measures it against ``filterpy``; the tests check the estimates
equal filterpy's).

The state is a tuple of arrays that are replaced, never written in place, so
:meth:`MarkerTracker.snapshot` is O(1) and a refused frame can be rolled back.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError

#: Kalman filter models and their state order per axis (position, velocity[, acceleration]).
MODELS = {"cv": 2, "ca": 3}
#: χ² quantiles of 3 degrees of freedom for the gate (scipy.stats.chi2.ppf(p, 3)), by p.
_CHI2_3 = {0.99: 11.345, 0.995: 12.838, 0.999: 16.266, 0.9999: 21.108}
#: Status codes of :attr:`TrackStep.status`.
MEASURED, PREDICTED, GATED, GEOMETRY, LOST = 0, 1, 2, 3, 4
STATUS_NAMES = ("measured", "predicted", "gated", "geometry", "lost")


@dataclass(frozen=True)
class TrackerConfig:
    """Settings of :class:`MarkerTracker` (validated; JSON-ready by :meth:`to_dict`).

    Parameters
    ----------
    model : {"cv", "ca"}
        Constant velocity (white acceleration noise) or constant acceleration (white jerk).
    sigma : float
        Measurement noise, standard deviation per axis, m.
    q : float
        Spectral density of the white process noise per axis: acceleration, m²/s³ (CV), or
        jerk, m²/s⁵ (CA).
    gate : float
        Probability of the χ² gate (one of 0.99, 0.995, 0.999, 0.9999): a detection whose
        squared Mahalanobis innovation exceeds the 3-dof quantile is rejected.
    max_gap : float
        Longest time a marker without an accepted detection is predicted, s; then NaN.
    stretch : float
        Relative slack of the geometry test: chord ≤ (1 + stretch) · arc + tolerance.
    v0 : float
        Standard deviation of the velocity (and acceleration, per s) at a track's start, m/s.
    """

    # Defaults measured on the quick reproduce's camera episodes (docs/perception.md, "Marker
    # tracking"): sigma is a smoothing knob more than the camera's (speed-dependent) noise.
    model: str = "cv"
    sigma: float = 5e-3
    q: float = 2.0
    gate: float = 0.999
    max_gap: float = 0.07
    stretch: float = 0.05
    v0: float = 0.5

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ConfigError(f"tracker model must be one of {sorted(MODELS)}, got {self.model!r}")
        if self.gate not in _CHI2_3:
            raise ConfigError(f"tracker gate must be one of {sorted(_CHI2_3)}, got {self.gate!r}")
        for name in ("sigma", "q", "max_gap", "v0"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < math.inf:
                raise ConfigError(f"tracker {name} must be a positive finite number, got {v!r}")
        s = self.stretch
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not 0 <= s < 1:
            raise ConfigError(f"tracker stretch must lie in [0, 1), got {s!r}")

    def to_dict(self) -> dict[str, Any]:
        """The settings as a JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrackerConfig:
        """Settings from :meth:`to_dict`'s dict; unknown keys are refused by name."""
        if not isinstance(d, dict):
            raise ConfigError(f"tracker settings must be a dict, got {type(d).__name__}")
        unknown = sorted(set(d) - set(cls.__dataclass_fields__))
        if unknown:
            raise ConfigError(
                f"unknown tracker settings {unknown}; valid: {sorted(cls.__dataclass_fields__)}"
            )
        return cls(**d)


@dataclass(frozen=True)
class TrackStep:
    """One frame's output: positions (m, 3) m, velocities (m, 3) m/s (NaN = lost) and the
    per-marker status (m,) int, codes :data:`STATUS_NAMES`."""

    positions: np.ndarray
    velocities: np.ndarray
    status: np.ndarray


def _transition(k: int, dt: float) -> np.ndarray:
    """(k, k) state transition of a constant-velocity (k=2) or -acceleration (k=3) axis."""
    f = np.eye(k)
    f[0, 1] = dt
    if k == 3:
        f[1, 2] = dt
        f[0, 2] = 0.5 * dt * dt
    return f


def _process_noise(k: int, dt: float, q: float) -> np.ndarray:
    """(k, k) discretised white-noise covariance of one axis over ``dt`` s (Bar-Shalom)."""
    if k == 2:
        return q * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    return q * np.array(
        [
            [dt**5 / 20, dt**4 / 8, dt**3 / 6],
            [dt**4 / 8, dt**3 / 3, dt**2 / 2],
            [dt**3 / 6, dt**2 / 2, dt],
        ]
    )


class MarkerTracker:
    """Kalman tracking of m markers along a cable (see the module docstring).

    Parameters
    ----------
    arc : array_like, shape (m,)
        Arc length of each marker from the gripper, m, strictly increasing (the geometry test
        compares chords with arc differences).
    config : TrackerConfig, optional
    """

    def __init__(self, arc: Any, config: TrackerConfig | None = None) -> None:
        a = np.asarray(arc, dtype=float)
        if a.ndim != 1 or len(a) < 1 or not np.isfinite(a).all() or (np.diff(a) <= 0).any():
            raise ConfigError("tracker arc lengths must be finite and strictly increasing, m")
        self.arc = a
        self.m = len(a)
        self.config = config or TrackerConfig()
        self.k = MODELS[self.config.model]
        self._chi2 = _CHI2_3[self.config.gate]
        self.reset()

    def reset(self) -> None:
        """Forget every track (a new episode)."""
        m, k = self.m, self.k
        # x: (m, k, 3) per-axis states; P: (m, k, k) shared by the axes; t_up: last accepted
        # detection per marker, s (NaN = no track); t_prev: the last frame's time.
        self._state: tuple = (np.full((m, k, 3), np.nan), np.zeros((m, k, k)), np.full(m, np.nan))
        self._t_prev: float | None = None

    def snapshot(self) -> tuple:
        """The whole state, O(1) (its arrays are never modified in place)."""
        return self._state, self._t_prev

    def restore(self, snap: tuple) -> None:
        """Return to a :meth:`snapshot`."""
        self._state, self._t_prev = snap

    def update(self, z: np.ndarray, t: float) -> TrackStep:
        """Advance to the frame captured at ``t`` s and fuse its detections.

        Parameters
        ----------
        z : ndarray, shape (m, 3)
            Detected marker positions, m, world frame; NaN rows = not detected.
        t : float
            The frame's capture time, s; strictly after the previous frame's.

        Returns
        -------
        TrackStep
            Filtered positions and velocities; the first frame's velocities are 0.
        """
        z = np.asarray(z, dtype=np.float64)
        if z.shape != (self.m, 3):
            raise DataError(f"tracker frame must have shape ({self.m}, 3), got {z.shape}")
        t = float(t)
        if not math.isfinite(t) or (self._t_prev is not None and not t > self._t_prev):
            raise DataError(f"frame time {t} s must be finite and after {self._t_prev} s")
        x, p_cov, t_up = self._state
        seen = np.isfinite(z).all(axis=1)
        if self._t_prev is None:
            xp, pp = x, p_cov
        else:
            xp, pp = self._predict(x, p_cov, t - self._t_prev)
        tracked = np.isfinite(t_up)
        s = pp[:, 0, 0] + self.config.sigma**2  # innovation variance per axis
        innov = np.where(seen[:, None], z, 0.0) - np.where(tracked[:, None], xp[:, 0], 0.0)
        d2 = (innov**2).sum(axis=1) / s
        gated = seen & tracked & (d2 > self._chi2)
        cand = seen & ~gated
        geo = cand & self._impossible(z, cand, xp, pp, tracked)
        accept = cand & ~geo
        x_new, p_new, t_new = self._correct(xp, pp, t_up, z, innov, s, accept & tracked)
        start = accept & ~tracked
        x_new, p_new = self._start(x_new, p_new, z, start)
        t_new = np.where(accept, t, t_new)
        lost = ~np.isfinite(t_new) | (t - t_new > self.config.max_gap)
        x_new = np.where(lost[:, None, None], np.nan, x_new)
        t_new = np.where(lost, np.nan, t_new)
        self._state, self._t_prev = (x_new, p_new, t_new), t
        # A rejected detection says so even when its marker is lost (NaN) because of it.
        status = np.where(lost, LOST, PREDICTED)
        status[gated] = GATED
        status[geo] = GEOMETRY
        status[accept] = MEASURED
        return TrackStep(x_new[:, 0].copy(), x_new[:, 1].copy(), status)

    # Steps -----------------------------------------------------------------------------------
    def _predict(self, x: np.ndarray, p_cov: np.ndarray, dt: float) -> tuple:
        f = _transition(self.k, dt)
        q = _process_noise(self.k, dt, self.config.q)
        return np.einsum("ij,mjc->mic", f, x), f @ p_cov @ f.T + q

    def _correct(self, xp, pp, t_up, z, innov, s, upd) -> tuple:
        """Kalman update of the tracked markers ``upd`` (H picks the position)."""
        gain = pp[:, :, 0] / s[:, None]  # (m, k)
        x = np.where(upd[:, None, None], xp + gain[:, :, None] * innov[:, None, :], xp)
        joseph = pp - s[:, None, None] * gain[:, :, None] * gain[:, None, :]
        p_cov = np.where(upd[:, None, None], joseph, pp)
        return x, p_cov, t_up

    def _start(self, x, p_cov, z, start) -> tuple:
        """New tracks at the accepted detections of untracked markers: at rest, uncertain."""
        if not start.any():
            return x, p_cov
        c = self.config
        x0 = np.zeros((self.m, self.k, 3))
        x0[:, 0] = np.where(start[:, None], z, 0.0)
        p0 = np.diag([c.sigma**2, c.v0**2, (c.v0 / 0.1) ** 2][: self.k])
        x = np.where(start[:, None, None], x0, x)
        p_cov = np.where(start[:, None, None], p0, p_cov)
        return x, p_cov

    def _impossible(self, z, cand, xp, pp, tracked) -> np.ndarray:
        """(m,) candidates that an inextensible cable rules out, given their neighbours.

        Each marker's reference is its candidate detection, else its prediction. Two markers
        adjacent among those with a reference are inconsistent when their chord exceeds
        ``(1 + stretch)`` times their arc distance plus three standard deviations of both
        positions. The candidate in most inconsistent pairs (ties: the larger excess) is
        rejected and the test repeated, so that one wrong detection is blamed, not the good
        neighbours it contradicts.
        """
        c = self.config
        ref = np.where(cand[:, None], z, np.where(tracked[:, None], xp[:, 0], np.nan))
        var = np.where(cand, c.sigma**2, np.where(tracked, pp[:, 0, 0], np.nan))
        active = cand.copy()
        bad = np.zeros(self.m, dtype=bool)
        for _ in range(self.m):
            have = np.isfinite(ref).all(axis=1)
            i, j = np.flatnonzero(have)[:-1], np.flatnonzero(have)[1:]
            chord = np.linalg.norm(ref[j] - ref[i], axis=1)
            allow = (1 + c.stretch) * (self.arc[j] - self.arc[i])
            excess = (chord - allow) / (3.0 * np.sqrt(c.sigma**2 + var[i] + var[j]))
            viol = (excess > 1.0) & (active[i] | active[j])
            if not viol.any():
                break
            count = np.zeros(self.m)
            worst = np.zeros(self.m)
            for a, b, e in zip(i[viol], j[viol], excess[viol], strict=True):
                for n in (a, b):
                    count[n] += 1
                    worst[n] = max(worst[n], e)
            score = np.where(active, count + worst / (1.0 + worst.max()), -1.0)
            k = int(np.argmax(score))
            if score[k] <= 0:
                break  # only predictions contradict each other: no detection to blame
            bad[k], active[k] = True, False
            ref[k] = xp[k, 0] if tracked[k] else np.nan
            var[k] = pp[k, 0, 0] if tracked[k] else np.nan
        return bad

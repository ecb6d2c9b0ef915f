"""Put several message streams onto one time base (the marker stream's stamps).

A recording's frames are the marker frames: the tracker decides when the cable was seen. Every
other stream (F/T, joints, TCP) is sampled at those times by :func:`align`, never extrapolated,
and a frame for which a stream has no sample close enough (``max_age``) is dropped: a wrench
or a joint state from long ago is not the one that goes with the markers (docs/recordings.md,
"Aligning the streams").
"""

from __future__ import annotations

import numpy as np

from cablefx.config.errors import ConfigError, DataError

#: Ways of sampling a stream at the base times.
METHODS = ("linear", "nearest")


def align(
    base_t: np.ndarray,
    t: np.ndarray,
    values: np.ndarray,
    *,
    method: str = "linear",
    max_age: float = 0.02,
    name: str = "stream",
) -> tuple[np.ndarray, np.ndarray]:
    """Sample a stream at the base times.

    Parameters
    ----------
    base_t : ndarray, shape (T,)
        Base times, s, increasing.
    t : ndarray, shape (S,)
        The stream's stamps, s (sorted here; a repeated stamp keeps its last sample).
    values : ndarray, shape (S, ...)
        The stream's samples.
    method : {"linear", "nearest"}
        "linear": interpolate between the samples just before and just after each base time,
        both within ``max_age`` of it; "nearest": the nearest sample within ``max_age``.
    max_age : float
        Largest distance in time of a used sample from the base time, s.
    name : str
        The stream, for messages.

    Returns
    -------
    out : ndarray, shape (T, ...)
        NaN where ``ok`` is False.
    ok : ndarray of bool, shape (T,)
        Whether the stream covers each base time.
    """
    if method not in METHODS:
        raise ConfigError(f"alignment method must be one of {METHODS}, got {method!r}")
    if isinstance(max_age, bool) or not (isinstance(max_age, (int, float)) and max_age >= 0):
        raise ConfigError(f"max_age must be a non-negative number of s, got {max_age!r}")
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if len(t) == 0:
        raise DataError(f"{name}: no messages to align")
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    last = np.append(t[1:] != t[:-1], True)  # a repeated stamp: the later message wins
    t, v = t[last], v[last]
    b = np.asarray(base_t, dtype=np.float64)
    j = np.clip(np.searchsorted(t, b, side="right"), 1, len(t))  # t[j-1] <= b < t[j]
    before = j - 1
    after = np.minimum(j, len(t) - 1)
    d0, d1 = b - t[before], t[after] - b
    out = np.full((len(b), *v.shape[1:]), np.nan)
    if method == "nearest":
        pick = np.where((d1 >= 0) & (d1 < np.abs(d0)), after, before)
        ok = np.abs(b - t[pick]) <= max_age
        out[ok] = v[pick[ok]]
        return out, ok
    exact = d0 == 0
    ok = exact | ((d0 >= 0) & (d1 >= 0) & (d0 <= max_age) & (d1 <= max_age))
    span = np.where(after > before, t[after] - t[before], 1.0)
    w = np.where(exact, 0.0, d0 / span).reshape(-1, *([1] * (v.ndim - 1)))
    mixed = (1 - w) * v[before] + w * v[after]
    out[ok] = mixed[ok]
    return out, ok

"""Which earlier frames a history run stacks: chosen by their time, not by their count.

A history run (``efm_seq``, ``efm_stack``) learned its frames ``dt`` apart, the data's frame
period. A camera at another rate (30 or 60 Hz for a 20 Hz run), or one that drops frames,
would give it another history if it took the last ``history`` frames as they come. So lag j
of frame k is the frame nearest in time to ``t_k − j·dt`` among the frames before k (ties:
the newer one); before the stream's first frame, the first frame itself (the padding of a
stream's start). At the training rate this is exactly the last ``history`` frames, so every
run keeps its training and its figures. The offline path selects with :func:`lag_indices`,
the stream with :func:`last_row` (the same rule in plain floats, property-tested equal on the
stream's trimmed buffer), so they agree (docs/estimator.md, "History runs and the frame
rate").

Plain NumPy.
"""

from __future__ import annotations

import numpy as np

#: Largest distance of a chosen frame from its lag's time, in ``dt``, before the history counts
#: as unmatched (frames too sparse: a camera slower than the run's rate, a long drop).
HISTORY_GAP_RTOL = 0.5


def lag_indices(times: np.ndarray, dt: float, history: int) -> np.ndarray:
    """The frames each frame's history stacks, oldest first.

    Parameters
    ----------
    times : ndarray, shape (K,)
        Frame times, s, strictly increasing.
    dt : float
        The run's frame period, s.
    history : int
        Frames per sample, >= 1.

    Returns
    -------
    ndarray of int, shape (K, history)
        Row k: the indices for lags ``history − 1, …, 1, 0``; the last column is k.
    """
    t = np.asarray(times, dtype=np.float64)
    k = np.arange(len(t))
    out = np.empty((len(t), history), dtype=np.int64)
    out[:, -1] = k
    for j in range(1, history):
        target = t - j * dt
        hi = np.clip(np.searchsorted(t, target, side="left"), 0, np.maximum(k - 1, 0))
        lo = np.maximum(hi - 1, 0)
        # The newer candidate wins ties (and wins outright when lo == hi).
        out[:, -1 - j] = np.where(np.abs(t[hi] - target) <= np.abs(t[lo] - target), hi, lo)
    return out


def lag_error(
    times: np.ndarray, idx: np.ndarray, dt: float, start: float | None = None
) -> np.ndarray:
    """How far each chosen frame lies from its lag's time, in ``dt`` (0 while padding).

    Parameters
    ----------
    times : ndarray, shape (K,)
    idx : ndarray of int, shape (R, history)
        Rows of :func:`lag_indices` (any R of the K frames, each row ending in its frame).
    dt : float
    start : float, optional
        Time of the stream's first frame, s (default ``times[0]``; a stream that dropped its
        oldest frames passes its own start).

    Returns
    -------
    ndarray, shape (R,)
        The largest ``|t_chosen − (t_k − j·dt)| / dt`` over the row's lags whose time is not
        before the first frame (the start of a stream is padded, not unmatched).
    """
    t = np.asarray(times, dtype=np.float64)
    h = idx.shape[1]
    lags = np.arange(h - 1, -1, -1) * dt
    target = t[idx[:, -1]][:, None] - lags
    err = np.abs(t[idx] - target) / dt
    first = t[0] if start is None else float(start)
    err[target < first - HISTORY_GAP_RTOL * dt] = 0.0
    return err.max(axis=1, initial=0.0)


def complete_rows(times: np.ndarray, dt: float, history: int) -> np.ndarray:
    """Frames whose whole history lies within the frames (training drops the others).

    At the training rate: every frame but the first ``history − 1``.

    Returns
    -------
    ndarray of bool, shape (K,)
    """
    t = np.asarray(times, dtype=np.float64)
    if len(t) == 0:
        return np.zeros(0, dtype=bool)
    return t - (history - 1) * dt >= t[0] - HISTORY_GAP_RTOL * dt


def last_row(times: list[float], dt: float, history: int, start: float) -> tuple[list[int], float]:
    """:func:`lag_indices`' last row and its :func:`lag_error`, in plain floats.

    The stream calls this once per new frame on its few buffered frame times; NumPy's
    per-call overhead would be most of the cost there. Same rule, same ties.

    Parameters
    ----------
    times : list of float
        The buffered frame times, s, increasing; the last is the new frame.
    dt : float
    history : int
    start : float
        The stream's first frame time, s.

    Returns
    -------
    row : list of int
        Indices into ``times`` for lags ``history − 1, …, 0``.
    error : float
        The row's largest distance from its lags' times, in ``dt`` (0 while padding).
    """
    k = len(times) - 1
    tk = times[k]
    row = [k] * history
    err = 0.0
    i = max(k - 1, 0)
    for j in range(1, history):
        target = tk - j * dt
        # Walk back to the newest frame at or before the target (or frame 0), then compare
        # it with the next newer one, which lies after the target.
        while i > 0 and times[i] >= target and times[i - 1] >= target:
            i -= 1
        lo = i - 1 if times[i] >= target and i > 0 else i
        hi = min(lo + 1, max(k - 1, 0))
        pick = hi if abs(times[hi] - target) <= abs(times[lo] - target) else lo
        row[history - 1 - j] = pick
        if target >= start - HISTORY_GAP_RTOL * dt:
            err = max(err, abs(times[pick] - target) / dt)
    return row, err

"""Per-feature statistics of a data set, accumulated one episode at a time."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np


class RunningStats:
    """Count, mean, variance (Chan et al.'s pairwise merge), min and max of one feature.

    Parameters
    ----------
    shape : tuple of int
        Per-frame shape; statistics are per component, over frames.
    """

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.n = 0
        self.mean = np.zeros(shape)
        self.m2 = np.zeros(shape)
        self.min = np.full(shape, np.inf)
        self.max = np.full(shape, -np.inf)

    def update(self, x: np.ndarray) -> None:
        """Add a block of frames, shaped (T, *shape)."""
        nb = len(x)
        if nb == 0:
            return
        mb = x.mean(axis=0)
        m2b = ((x - mb) ** 2).sum(axis=0)
        n = self.n + nb
        delta = mb - self.mean
        # Merging block moments instead of summing squares keeps the variance accurate for
        # features with a large mean (positions far from the origin, time).
        self.mean = self.mean + delta * (nb / n)
        self.m2 = self.m2 + m2b + delta**2 * (self.n * nb / n)
        self.n = n
        self.min = np.minimum(self.min, x.min(axis=0))
        self.max = np.maximum(self.max, x.max(axis=0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready {"count", "mean", "std", "min", "max"} (nested lists of the frame shape)."""
        if self.n == 0:
            nan = np.full(self.mean.shape, np.nan)
            return {"count": 0, "mean": nan.tolist(), "std": nan.tolist(), "min": None, "max": None}
        return {
            "count": self.n,
            "mean": self.mean.tolist(),
            "std": np.sqrt(self.m2 / self.n).tolist(),
            "min": self.min.tolist(),
            "max": self.max.tolist(),
        }


class DatasetStats:
    """Statistics of every feature, plus the wrench magnitudes the paper reports.

    ``derived`` holds |F| (N) and |T| (N·m) of the ``wrench`` feature, the numbers to compare
    with the paper's 20 N and 1.6 N·m.
    """

    def __init__(self, shapes: Mapping[str, tuple[int, ...]]) -> None:
        self.features = {name: RunningStats(shape) for name, shape in shapes.items()}
        self.derived = {
            "wrench_force_norm": RunningStats(()),
            "wrench_torque_norm": RunningStats(()),
        }
        self.n_episodes = 0

    def update(self, arrays: Mapping[str, np.ndarray]) -> None:
        """Add one episode (name -> (T, *shape))."""
        for name, acc in self.features.items():
            acc.update(np.asarray(arrays[name], dtype=np.float64))
        if "wrench" in arrays:
            w = np.asarray(arrays["wrench"], dtype=np.float64)
            self.derived["wrench_force_norm"].update(np.linalg.norm(w[:, :3], axis=1))
            self.derived["wrench_torque_norm"].update(np.linalg.norm(w[:, 3:], axis=1))
        self.n_episodes += 1

    @property
    def n_frames(self) -> int:
        """Frames seen so far."""
        return next(iter(self.features.values())).n if self.features else 0

    def to_dict(self) -> dict[str, Any]:
        """The content of ``meta/stats.json``."""
        return {
            "n_episodes": self.n_episodes,
            "n_frames": self.n_frames,
            "features": {k: v.to_dict() for k, v in self.features.items()},
            "derived": {k: v.to_dict() for k, v in self.derived.items()},
        }


def compute_stats(
    episodes: Iterable[Mapping[str, np.ndarray]], shapes: Mapping[str, tuple[int, ...]]
) -> dict[str, Any]:
    """Statistics over an iterable of episodes, consumed one at a time (never all in memory).

    Parameters
    ----------
    episodes : iterable of mapping
        Each name -> array (T, *shape); may be a generator that reads files lazily.
    shapes : mapping
        name -> per-frame shape of the features to summarise.

    Returns
    -------
    dict
        See :meth:`DatasetStats.to_dict`.
    """
    acc = DatasetStats(shapes)
    for ep in episodes:
        acc.update(ep)
    return acc.to_dict()

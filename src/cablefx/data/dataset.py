"""The loaded data set: its episodes, split, load options and the frames of a split.

:func:`cablefx.data.load.load_dataset` builds it; this module holds only the container, so
that what reads a data set can name its type without the loader's checks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import DataError
from cablefx.sim.config import SimConfig


@dataclass
class Dataset:
    """A loaded data set.

    Attributes
    ----------
    root : Path
    info : dict
        ``meta/info.json``.
    stats : dict or None
        ``meta/stats.json`` (statistics of the clean data), None when generation never finished.
    config : SimConfig or None
        The configuration the data set was generated from; None for a recording.
    episodes : list of dict
        Per episode, feature name -> float64 array (T, *frame_shape); ``node_pos`` in m,
        ``node_vel`` in m/s, after noise/missing points were applied.
    episode_index : list of int
        The generation index of each entry of ``episodes``.
    episode_meta : list of dict
        Each episode's metadata from ``meta/episodes.jsonl``.
    train_index, val_index : list of int
        Generation indices in the training / validation split.
    noise_mm, missing, seed, velocity_filter, measurement
        The load options used.
    camera_model : CameraModel or None
        The camera measurement model applied at load time, if any.
    recording : RecordingInfo or None
        The description of a recorded data set (``cablefx.data.recording``), None for a
        simulated one: then ``node_pos`` holds the clamp (point 0) and the markers, and only the
        recorded columns are loaded (docs/recordings.md).
    """

    root: Path
    info: dict[str, Any]
    stats: dict[str, Any] | None
    config: SimConfig | None
    episodes: list[dict[str, np.ndarray]]
    episode_index: list[int]
    episode_meta: list[dict[str, Any]]
    train_index: list[int]
    val_index: list[int]
    noise_mm: float = 0.0
    missing: float = 0.0
    seed: int = 0
    velocity_filter: str | None = None
    measurement: str = "truth"
    camera_model: Any = None
    recording: Any = None
    _pos: dict[int, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self._pos = {idx: k for k, idx in enumerate(self.episode_index)}

    def __len__(self) -> int:
        return len(self.episodes)

    @property
    def fps(self) -> float:
        """Recording rate, Hz."""
        return float(self.info["fps"])

    @property
    def n_nodes(self) -> int:
        """Points per ``node_pos`` frame: the cable's nodes, or a recording's clamp + markers."""
        return int(self.info["n_nodes"])

    @property
    def cable_length(self) -> float:
        """Length of the cable, m."""
        if self.recording is not None:
            return float(self.recording.cable_length)
        return float(self.config.cable.length)

    @property
    def point_arc(self) -> np.ndarray | None:
        """A recording's arc length of every ``node_pos`` point, m, shape (n_nodes,); None for
        a simulated set, whose nodes are evenly spaced (their index is their arc position)."""
        return None if self.recording is None else self.recording.point_arc

    @property
    def camera_nodes(self) -> tuple[int, ...] | None:
        """Cable nodes measured by the camera (marker cubes), None without camera columns."""
        cam = self.info.get("camera")
        return tuple(int(i) for i in cam["nodes"]) if isinstance(cam, dict) else None

    @property
    def n_frames(self) -> int:
        """Frames over all loaded episodes."""
        return sum(len(ep["time"]) for ep in self.episodes)

    def episode(self, index: int) -> dict[str, np.ndarray]:
        """The episode with generation index ``index``."""
        return self.episodes[self._pos[index]]

    @property
    def train(self) -> list[dict[str, np.ndarray]]:
        """Training episodes (about 1 - val_fraction of them)."""
        return [self.episode(i) for i in self.train_index]

    @property
    def val(self) -> list[dict[str, np.ndarray]]:
        """Validation episodes."""
        return [self.episode(i) for i in self.val_index]

    def frames(
        self, split: str = "all", features: Sequence[str] | None = None
    ) -> dict[str, np.ndarray]:
        """Frames of a split concatenated along time.

        Parameters
        ----------
        split : {'all', 'train', 'val'}
        features : sequence of str, optional
            Default: every loaded feature.

        Returns
        -------
        dict of str to ndarray
            name -> (S, *frame_shape), S the frames of the split, plus ``episode_index`` (S,)
            int64 naming each frame's episode.
        """
        if split == "all":
            indices = list(self.episode_index)
        elif split in ("train", "val"):
            indices = self.train_index if split == "train" else self.val_index
        else:
            raise DataError(f"split must be 'all', 'train' or 'val', got {split!r}")
        eps = [self.episode(i) for i in indices]
        names = list(features) if features is not None else list(self.episodes[0])
        unknown = [n for n in names if n not in self.episodes[0]]
        if unknown:
            raise DataError(f"features {unknown} are not loaded; loaded: {list(self.episodes[0])}")
        out = {
            name: np.concatenate([ep[name] for ep in eps]) if eps else np.empty((0,))
            for name in names
        }
        out["episode_index"] = np.concatenate(
            [
                np.full(len(ep["time"]), i, dtype=np.int64)
                for i, ep in zip(indices, eps, strict=True)
            ]
            or [np.empty(0, dtype=np.int64)]
        )
        return out

"""Recordings from NumPy arrays (and ``.npz`` files): the importers' one way into
:class:`~cablefx.data.recording.RecordingWriter`."""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.config.npz import read_npz
from cablefx.data.recording import INPUTS, RecordingWriter

#: Keys of an ``.npz`` recording besides the ``INPUTS`` (docs/recordings.md).
NPZ_KEYS = ("t", "markers", "episode", "arc_lengths", "cable_length", "marker_names")


def _per_frame(name: str, value: Any, n: int, shape: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (n, *shape):
        raise DataError(f"{name} must have shape {(n, *shape)} (one per frame), got {a.shape}")
    return a


def estimate_fps(t: np.ndarray, episode: np.ndarray) -> float:
    """Frame rate from the median frame period within episodes, Hz."""
    d = np.diff(t)[np.diff(episode) == 0]
    d = d[d > 0]
    if len(d) == 0:
        raise DataError("cannot tell the frame rate: no episode has two frames")
    return float(1.0 / np.median(d))


def from_arrays(
    root: str | os.PathLike[str],
    *,
    t: Any,
    markers: Any,
    arc_lengths: Sequence[float],
    cable_length: float,
    episode: Any = None,
    fps: float | None = None,
    marker_names: Sequence[str] | None = None,
    cable_mass: float | None = None,
    base_pose: Any = None,
    source: str = "arrays",
    payload: Any = None,
    sensor_in_clamp: Any = None,
    **inputs: Any,
) -> Path:
    """Write a recorded data set from whole-recording arrays.

    Parameters
    ----------
    root : path
        The data set to create (absent or an empty directory).
    t : array_like, shape (T,)
        Frame times, s, increasing within each episode.
    markers : array_like, shape (T, M, 3)
        Marker positions, world frame, m; NaN = unseen.
    arc_lengths : sequence of float, shape (M,)
        Each marker's nominal arc length from the clamp, m.
    cable_length : float
        m.
    episode : array_like of int, shape (T,), optional
        Episode label of each frame (consecutive frames with one label form an episode);
        default one episode.
    fps : float, optional
        Nominal rate, Hz; default from the median frame period.
    marker_names : sequence of str, optional
        Default ``m1`` ... ``mM``.
    cable_mass, base_pose, source, payload, sensor_in_clamp
        As for :meth:`RecordingWriter.create` (``payload``: wrist readings become the cable
        wrench at the clamp).
    **inputs
        ``cable_wrench`` / ``wrist_wrench`` (T, 6), ``q`` / ``qd`` (T, 6), ``tcp_pose``
        (T, 4, 4), ``tcp_twist`` (T, 6): per-frame values of :meth:`RecordingWriter.add_frame`.

    Returns
    -------
    Path
        The data set root.
    """
    tt = np.asarray(t, dtype=np.float64)
    if tt.ndim != 1 or len(tt) == 0:
        raise DataError(f"t must be a non-empty (T,) array of times, got shape {tt.shape}")
    n = len(tt)
    pts = np.asarray(markers, dtype=np.float64)
    if pts.ndim != 3 or pts.shape[0] != n or pts.shape[2] != 3:
        raise DataError(f"markers must have shape ({n}, M, 3), got {pts.shape}")
    ep = np.zeros(n, dtype=np.int64) if episode is None else np.asarray(episode)
    if ep.shape != (n,) or not np.issubdtype(ep.dtype, np.integer):
        raise DataError(f"episode must be (T,) = ({n},) integer labels, got {ep.shape} {ep.dtype}")
    unknown = sorted(set(inputs) - set(INPUTS))
    if unknown:
        raise ConfigError(f"unknown inputs {unknown}; valid: {list(INPUTS)}")
    shapes = {k: (4, 4) if k == "tcp_pose" else (6,) for k in INPUTS}
    cols = {k: _per_frame(k, v, n, shapes[k]) for k, v in inputs.items() if v is not None}
    out = Path(root)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise ConfigError(f"{out} exists and is not an empty directory; choose another root")
    # Written beside the target and renamed into place: a refused frame leaves nothing behind.
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.importing-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        create = {
            "markers": list(marker_names) if marker_names is not None else pts.shape[1],
            "arc_lengths": arc_lengths,
            "cable_length": cable_length,
            "fps": fps if fps is not None else estimate_fps(tt, ep),
            "cable_mass": cable_mass,
            "base_pose": base_pose,
            "source": source,
            "payload": payload,
            "sensor_in_clamp": sensor_in_clamp,
        }
        _write(tmp, tt, pts, ep, cols, create)
        if out.exists():
            out.rmdir()
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _write(
    root: Path,
    tt: np.ndarray,
    pts: np.ndarray,
    ep: np.ndarray,
    cols: dict[str, np.ndarray],
    create: dict[str, Any],
) -> None:
    """The frames of :func:`from_arrays`, episode by episode, through the writer made with
    ``RecordingWriter.create(root, **create)``."""
    n = len(tt)
    writer = RecordingWriter.create(root, **create)
    starts = np.flatnonzero(np.r_[True, ep[1:] != ep[:-1]])
    for a, b in zip(starts, np.r_[starts[1:], n], strict=True):
        for k in range(a, b):
            try:
                frame = {c: v[k] for c, v in cols.items()}
                writer.add_frame(t=float(tt[k]), markers=pts[k], **frame)
            except DataError as exc:
                raise DataError(f"frame {k} (episode {ep[k]}): {exc}") from None
        try:
            writer.save_episode({"label": int(ep[a])})
        except DataError as exc:
            raise DataError(f"episode {ep[a]}: {exc}") from None
    writer.finalize()


def from_npz(path: str | os.PathLike[str], root: str | os.PathLike[str], **options: Any) -> Path:
    """:func:`from_arrays` on the arrays of an ``.npz`` file (read without pickles).

    The file holds ``t``, ``markers`` and any of ``episode``, the ``INPUTS`` and, unless given
    in ``options``, ``arc_lengths``, ``cable_length`` and ``marker_names``; another key is
    refused (a typo would otherwise drop a column silently).
    """
    arrays = read_npz(Path(path))
    unknown = sorted(set(arrays) - set(NPZ_KEYS) - set(INPUTS))
    if unknown:
        raise DataError(f"{path}: unknown arrays {unknown}; valid: {[*NPZ_KEYS, *INPUTS]}")
    for key in ("cable_length",):
        if key in arrays:
            arrays[key] = float(arrays[key])
    if "marker_names" in arrays:
        arrays["marker_names"] = [str(s) for s in arrays["marker_names"]]
    kwargs = {**arrays, **options}
    for key in ("t", "markers", "arc_lengths", "cable_length"):
        if key not in kwargs:
            raise DataError(f"{path}: no {key!r} (in the file or as an option)")
    return from_arrays(root, source=f"npz:{Path(path).name}", **kwargs)

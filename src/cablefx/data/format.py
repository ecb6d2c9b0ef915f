"""The on-disk layout of a cablefx data set: paths, ``meta/info.json``, Parquet episodes.

A data set is a directory::

    meta/info.json         what the set is: schema version, fps, features, full SimConfig, versions
    meta/episodes.jsonl    one JSON line per finished episode
    meta/discarded.jsonl   one JSON line per episode discarded as unstable
    meta/stats.json        per-feature mean/std/min/max over the finished episodes
    data/episode_000000.parquet   one row per recorded frame

Everything here is plain JSON and Parquet; nothing read from a data set is ever executed.
See ``docs/data_format.md`` for the full description.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import DataError

# The one JSON sanitiser and atomic writer live in cablefx.config.jsonio; re-exported here
# because the data layer's callers have always imported them from this module.
from cablefx.config.jsonio import (  # noqa: F401
    TMP_SUFFIX,
    atomic_write_bytes,
    atomic_write_text,
    dumps,
    to_jsonable,
)
from cablefx.sim.schema import CAMERA_FEATURES, FEATURES, frame_shape

FORMAT_NAME = "cablefx-dataset"
SCHEMA_VERSION = 1

#: Where ``clamp_twist``'s linear part is taken (info.json ``clamp_twist_point``): the clamp
#: frame's origin, as ``cablefx.robot.jacobian(q) @ qd`` gives it. Sets without the key were
#: recorded at the clamp body's inertial frame, 0.15 m away (see ``Scene.clamp_twist``).
CLAMP_TWIST_POINT = "clamp_origin"

INFO_PATH = "meta/info.json"
EPISODES_PATH = "meta/episodes.jsonl"
DISCARDED_PATH = "meta/discarded.jsonl"
STATS_PATH = "meta/stats.json"
DATA_DIR = "data"
EPISODE_FILE_RE = re.compile(r"^data/episode_(\d{6,})\.parquet$")

# Fixed writer settings: together with the absence of timestamps in Parquet metadata they make
# the same arrays give the same bytes (one row group per episode; byte-stream-split encoding
# roughly halves the size of float64 simulation data under zstd).
PARQUET_OPTIONS: dict[str, Any] = {
    "compression": "zstd",
    "compression_level": 3,
    "use_dictionary": False,
    "use_byte_stream_split": True,
    "write_statistics": True,
    "version": "2.6",
    "data_page_version": "1.0",
}


def episode_file(index: int) -> str:
    """Path of episode ``index``'s Parquet file, relative to the data set root."""
    return f"{DATA_DIR}/episode_{index:06d}.parquet"


def feature_specs(n_nodes: int, n_points: int | None = None) -> dict[str, dict[str, Any]]:
    """The ``features`` block of ``info.json`` for a cable with ``n_nodes`` nodes.

    Parameters
    ----------
    n_nodes : int
    n_points : int, optional
        Camera-measured points: adds the ``CAMERA_FEATURES`` columns.

    Returns
    -------
    dict
        name -> {"dtype", "shape" (per frame, list of int), "unit", "description"}.
    """
    table = dict(FEATURES) | (CAMERA_FEATURES if n_points else {})
    return {
        name: {
            "dtype": "float64",
            "shape": list(frame_shape(name, n_nodes, n_points)),
            "unit": unit,
            "description": desc,
        }
        for name, (_, unit, desc) in table.items()
    }


def camera_points(info: dict[str, Any]) -> int | None:
    """Number of camera-measured points of a data set (None: recorded without the camera)."""
    cam = info.get("camera")
    return len(cam["nodes"]) if isinstance(cam, dict) and "nodes" in cam else None


def library_versions() -> dict[str, str | None]:
    """Versions of the libraries that shape the data (None where not importable)."""
    import importlib.metadata as md

    out: dict[str, str | None] = {}
    for dist in ("mujoco", "numpy", "pyarrow"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            out[dist] = None
    return out


def build_info(config: Any, camera: Any = None, trajectory: Any = None) -> dict[str, Any]:
    """The content of ``meta/info.json`` for a data set generated from ``config`` (SimConfig),
    with the camera's settings (``CameraConfig``, under ``"camera"``) when it was recorded.

    ``"motion"`` says how the episodes' motions are made: the configured families and weights
    (``config.trajectory.motions``), or the custom generator passed to ``generate`` (its name
    and object path); each episode's own family, parameters and seed are in its
    ``episodes.jsonl`` record (``meta.motion``)."""
    from cablefx import __version__

    n_points = len(camera.nodes) if camera is not None else None
    info = {
        "format": FORMAT_NAME,
        "schema_version": SCHEMA_VERSION,
        "fps": config.sim.record_hz,
        "n_nodes": config.cable.n_nodes,
        "seed": config.seed,
        "n_episodes_requested": config.n_episodes,
        "frames_per_episode": config.frames_per_episode,
        "data_path": "data/episode_{index:06d}.parquet",
        "features": feature_specs(config.cable.n_nodes, n_points),
        "clamp_twist_point": CLAMP_TWIST_POINT,
        "config": config.to_dict(),
        "cablefx_version": __version__,
        "libraries": library_versions(),
    }
    if camera is not None:
        info["camera"] = camera.to_dict()
    if trajectory is not None:
        from cablefx.sim.motions import describe

        info["motion"] = {"generator": "custom", **describe(trajectory)}
    else:
        motions = getattr(config.trajectory, "motions", (("chaotic", 1.0),))
        info["motion"] = {"generator": "families", "weights": dict(motions)}
    return info


# Keys of info.json that may legitimately change between a run and its resumption.
INFO_VOLATILE_KEYS = ("libraries", "total_episodes", "total_frames", "total_discarded")


def validate_info(info: Any, where: str = INFO_PATH) -> None:
    """Raise DataError unless ``info`` is a ``meta/info.json`` this version can read."""
    if not isinstance(info, dict) or info.get("format") != FORMAT_NAME:
        raise DataError(f"{where} is not a cablefx data set description (format != {FORMAT_NAME})")
    version = info.get("schema_version")
    if version != SCHEMA_VERSION:
        raise DataError(
            f"{where} has schema_version {version!r}; this cablefx reads {SCHEMA_VERSION}"
        )
    n_nodes = info.get("n_nodes")
    if not isinstance(n_nodes, int) or n_nodes < 2:
        raise DataError(f"{where}: n_nodes must be an integer >= 2, got {n_nodes!r}")
    feats = info.get("features")
    if not isinstance(feats, dict):
        raise DataError(f"{where}: 'features' is missing or not an object")
    if info.get("source") is not None:
        _validate_recording(info, where)
        return
    cam = info.get("camera")
    if cam is not None and not (
        isinstance(cam, dict)
        and isinstance(cam.get("nodes"), list)
        and cam["nodes"]
        and all(isinstance(i, int) and 0 < i < n_nodes - 1 for i in cam["nodes"])
    ):
        raise DataError(f"{where}: 'camera' must hold a non-empty list of interior 'nodes'")
    n_points = camera_points(info)
    expected = set(FEATURES) | (set(CAMERA_FEATURES) if n_points else set())
    if set(feats) != expected:
        missing, extra = sorted(expected - set(feats)), sorted(set(feats) - expected)
        raise DataError(
            f"{where}: feature set differs from the schema (missing {missing}, extra {extra})"
        )
    for name, spec in feats.items():
        want = list(frame_shape(name, n_nodes, n_points))
        if not isinstance(spec, dict) or spec.get("shape") != want:
            got = spec.get("shape") if isinstance(spec, dict) else spec
            raise DataError(f"{where}: feature {name!r} has shape {got!r}, expected {want}")
        if spec.get("dtype") != "float64":
            raise DataError(f"{where}: feature {name!r} has dtype {spec.get('dtype')!r}")
    fps = info.get("fps")
    if not isinstance(fps, (int, float)) or not math.isfinite(fps) or fps <= 0:
        raise DataError(f"{where}: fps must be a positive number, got {fps!r}")
    if not isinstance(info.get("config"), dict):
        raise DataError(f"{where}: 'config' is missing or not an object")


def recording_info(info: dict[str, Any]) -> Any:
    """The :class:`~cablefx.data.recording_info.RecordingInfo` of a recorded data set's
    ``info.json`` (already validated), None for a simulated one."""
    from cablefx.data.recording_info import RecordingInfo

    return RecordingInfo.from_dict(info["recording"]) if info.get("source") else None


def _validate_recording(info: dict[str, Any], where: str) -> None:
    """``validate_info`` for ``"source": "recording"``: the recording description, a column
    set a recording may have, and each column's shape for M + 1 = ``n_nodes`` points."""
    from cablefx.config.errors import ConfigError
    from cablefx.data.recording_info import RECORDING_SOURCE, RecordingInfo, check_columns

    if info["source"] != RECORDING_SOURCE:
        raise DataError(f"{where}: unknown source {info['source']!r} (valid: {RECORDING_SOURCE!r})")
    try:
        rec = RecordingInfo.from_dict(info.get("recording"))
        check_columns(info["features"], where)
    except ConfigError as exc:
        raise DataError(f"{where}: invalid recording description: {exc}") from None
    if info["n_nodes"] != rec.n_markers + 1:
        raise DataError(
            f"{where}: n_nodes {info['n_nodes']} is not the clamp plus {rec.n_markers} markers"
        )
    for name, spec in info["features"].items():
        want = list(frame_shape(name, info["n_nodes"]))
        ok = isinstance(spec, dict) and spec.get("shape") == want
        if not ok or spec.get("dtype") != "float64":
            raise DataError(f"{where}: feature {name!r} is not float64 of shape {want}: {spec!r}")
    fps = info.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or fps != rec.fps:
        raise DataError(f"{where}: fps {fps!r} differs from the recording's {rec.fps!r}")


def read_json(path: Path, what: str) -> Any:
    """Parse a JSON file, turning every failure into a DataError naming ``what``."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as exc:
        raise DataError(f"{what} not found: {path}") from exc
    except OSError as exc:
        raise DataError(f"cannot read {what} {path}: {exc.strerror or exc}") from exc
    try:
        return json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise DataError(f"{what} {path} is not valid JSON: {exc}") from exc


def read_jsonl(path: Path, what: str) -> tuple[list[dict[str, Any]], bool]:
    """Read a JSON-lines file written by :func:`append_line`.

    Returns
    -------
    records : list of dict
    torn_tail : bool
        True when the last line was cut off (a writer killed mid-append); it is dropped. A bad
        line anywhere else is a DataError.
    """
    if not path.exists():
        return [], False
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DataError(f"cannot read {what} {path}: {exc.strerror or exc}") from exc
    lines = raw.split(b"\n")
    # A file ending in "\n" splits into a final empty chunk; anything else there is a torn line.
    tail = lines.pop()
    records, torn = [], bool(tail.strip())
    for no, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise DataError(f"{what} {path} line {no} is not valid JSON: {exc}") from exc
        if not isinstance(rec, dict):
            raise DataError(f"{what} {path} line {no} is not a JSON object")
        records.append(rec)
    return records, torn


def append_line(path: Path, record: dict[str, Any]) -> None:
    """Append one JSON line and fsync it; a crash mid-write leaves at most a torn last line."""
    line = (dumps(record) + "\n").encode("utf-8")
    with open(path, "ab") as fh:
        fh.write(line)
        fh.flush()
        os.fsync(fh.fileno())


def remove_stale_temporaries(root: Path) -> int:
    """Delete temporary files left by writers that were killed; returns how many."""
    n = 0
    for sub in ("meta", DATA_DIR):
        d = root / sub
        if d.is_dir():
            for p in d.glob(f".*{TMP_SUFFIX}"):
                try:
                    p.unlink()
                    n += 1
                except OSError:
                    pass
    return n


def sha256_file(path: Path) -> str:
    """Hex SHA-256 of a file, read in chunks."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def encode_episode(
    arrays: dict[str, np.ndarray],
    n_nodes: int,
    index: int,
    features: Sequence[str] | None = None,
) -> bytes:
    """Serialise one episode to Parquet bytes, deterministically.

    Parameters
    ----------
    arrays : dict of str to ndarray
        Every feature of the schema, shaped (T, *frame_shape); the ``CAMERA_FEATURES``
        columns too when present (all of them; NaN = not detected).
    n_nodes : int
        Cable node count N.
    index : int
        Episode index, stored in the file's key-value metadata.
    features : sequence of str, optional
        Write exactly these ``FEATURES`` columns, in this order (a recording's subset; NaN
        allowed); default every simulator column (and the camera columns when present).

    Returns
    -------
    bytes
        A Parquet file: one row per frame; ``time`` a float64 column, every other feature a
        ``fixed_size_list<float64>[prod(shape)]`` column holding the frame flattened row-major.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    n_frames = len(arrays["time"])
    names = list(FEATURES) if features is None else list(features)
    n_points = None
    if features is None and "camera_pos" in arrays:
        names += list(CAMERA_FEATURES)
        n_points = int(np.shape(arrays["camera_pos"])[1])
    fields, columns = [], []
    for name in names:
        shape = frame_shape(name, n_nodes, n_points)
        unit = (FEATURES.get(name) or CAMERA_FEATURES[name])[1]
        a = np.ascontiguousarray(arrays[name], dtype=np.float64)
        meta = {b"shape": json.dumps(list(shape)).encode(), b"unit": unit.encode()}
        if shape == ():
            col = pa.array(a.reshape(n_frames), type=pa.float64())
            typ = pa.float64()
        else:
            size = int(np.prod(shape))
            typ = pa.list_(pa.float64(), size)
            col = pa.FixedSizeListArray.from_arrays(pa.array(a.reshape(-1)), size)
        fields.append(pa.field(name, typ, nullable=False, metadata=meta))
        columns.append(col)
    schema = pa.schema(
        fields,
        metadata={
            b"cablefx.format": FORMAT_NAME.encode(),
            b"cablefx.schema_version": str(SCHEMA_VERSION).encode(),
            b"cablefx.episode_index": str(index).encode(),
            b"cablefx.n_nodes": str(n_nodes).encode(),
        },
    )
    table = pa.Table.from_arrays(columns, schema=schema)
    sink = io.BytesIO()
    pq.write_table(table, sink, row_group_size=max(n_frames, 1), **PARQUET_OPTIONS)
    return sink.getvalue()


def decode_episode(
    path: Path,
    n_nodes: int,
    n_frames: int | None = None,
    features: Iterable[str] | None = None,
    n_points: int | None = None,
) -> dict[str, np.ndarray]:
    """Read one episode written by :func:`encode_episode`, checking its schema.

    Parameters
    ----------
    path : Path
        The Parquet file.
    n_nodes : int
        Cable node count N from ``info.json``.
    n_frames : int, optional
        Expected row count (from ``episodes.jsonl``).
    features : iterable of str, optional
        Subset of features to read (default all of ``FEATURES``; camera columns only when
        named).
    n_points : int, optional
        Camera-measured points M (from ``info.json``), needed to read camera columns.

    Returns
    -------
    dict of str to ndarray
        name -> float64 array (T, *frame_shape).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    names = list(FEATURES) if features is None else list(features)
    try:
        table = pq.read_table(path, columns=names, use_threads=False)
    except FileNotFoundError as exc:
        raise DataError(f"episode file missing: {path}") from exc
    except (pa.ArrowException, OSError, KeyError, ValueError) as exc:
        raise DataError(f"cannot read episode file {path}: {exc}") from exc
    if n_frames is not None and table.num_rows != n_frames:
        raise DataError(f"{path} has {table.num_rows} frames, episodes.jsonl says {n_frames}")
    out: dict[str, np.ndarray] = {}
    for name in names:
        shape = frame_shape(name, n_nodes, n_points)
        col = table.column(name).combine_chunks()
        if shape == ():
            ok = pa.types.is_float64(col.type)
        else:
            ok = (
                pa.types.is_fixed_size_list(col.type)
                and col.type.list_size == int(np.prod(shape))
                and pa.types.is_float64(col.type.value_type)
            )
        if not ok or col.null_count:
            raise DataError(f"{path}: column {name!r} has type {col.type}, expected shape {shape}")
        flat = col if shape == () else col.flatten()
        # Copy out of Arrow's read-only buffers: callers (noise at load time) write in place.
        arr = np.array(flat.to_numpy(zero_copy_only=False), dtype=np.float64, copy=True)
        out[name] = arr.reshape((table.num_rows, *shape))
    return out

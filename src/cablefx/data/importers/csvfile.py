"""Recordings from a CSV file: one row per frame, named columns (docs/recordings.md).

Columns (a header row names them; order free; an empty cell or ``nan`` is NaN):

* ``t`` (s) and optionally ``episode`` (an integer label);
* ``<name>_x, <name>_y, <name>_z`` for each marker name given, m, world frame;
* ``fx fy fz tx ty tz``: the cable wrench at the clamp, world axes (N, N·m), and/or
  ``wrist_fx ... wrist_tz``: the raw wrist F/T reading in its sensor frame;
* ``q1 ... q6`` (rad) and ``qd1 ... qd6`` (rad/s), and/or the clamp pose
  ``tcp_x tcp_y tcp_z`` (m) ``tcp_qw tcp_qx tcp_qy tcp_qz``, and its twist
  ``tcp_vx tcp_vy tcp_vz`` (m/s) ``tcp_wx tcp_wy tcp_wz`` (rad/s), world frame.

A group is used when all its columns are present; a partial group or an unknown column is an
error (a typo would otherwise drop data silently).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError
from cablefx.data.importers.arrays import from_arrays

_AXES6 = ("x", "y", "z")
GROUPS: dict[str, tuple[str, ...]] = {
    "cable_wrench": ("fx", "fy", "fz", "tx", "ty", "tz"),
    "wrist_wrench": tuple(f"wrist_{c}" for c in ("fx", "fy", "fz", "tx", "ty", "tz")),
    "q": tuple(f"q{i}" for i in range(1, 7)),
    "qd": tuple(f"qd{i}" for i in range(1, 7)),
    "tcp_pose": ("tcp_x", "tcp_y", "tcp_z", "tcp_qw", "tcp_qx", "tcp_qy", "tcp_qz"),
    "tcp_twist": tuple(f"tcp_{c}" for c in ("vx", "vy", "vz", "wx", "wy", "wz")),
}


def _read(path: Path) -> tuple[list[str], np.ndarray]:
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"cannot read {path}: {exc}") from None
    if len(rows) < 2:
        raise DataError(f"{path}: a header row and at least one frame are needed")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        raise DataError(f"{path}: repeated column names in the header")
    out = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], 2):
        if len(row) != len(header):
            raise DataError(f"{path} line {i}: {len(row)} cells, the header has {len(header)}")
        try:
            out[i - 2] = [float(c) if c.strip() else np.nan for c in row]
        except ValueError:
            raise DataError(f"{path} line {i}: a cell is not a number") from None
    return header, out


def pose_matrices(xyz: np.ndarray, wxyz: np.ndarray) -> np.ndarray:
    """(T, 4, 4) poses from positions (T, 3), m, and quaternions w x y z (T, 4)."""
    from scipy.spatial.transform import Rotation

    q = np.asarray(wxyz, dtype=np.float64)
    norm = np.linalg.norm(q, axis=1)
    if not (np.isfinite(norm).all() and (np.abs(norm - 1) < 1e-3).all()):
        raise DataError("a TCP quaternion is not finite with unit norm")
    out = np.tile(np.eye(4), (len(q), 1, 1))
    out[:, :3, :3] = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
    out[:, :3, 3] = xyz
    return out


def from_csv(
    path: str | os.PathLike[str],
    root: str | os.PathLike[str],
    *,
    markers: Sequence[str],
    arc_lengths: Sequence[float],
    cable_length: float,
    **options: Any,
) -> Path:
    """Write a recorded data set from a CSV file (columns in the module docstring).

    Parameters
    ----------
    path : path
        The CSV file.
    root : path
        The data set to create.
    markers : sequence of str
        Marker names in order from the gripper (their ``_x/_y/_z`` columns).
    arc_lengths, cable_length
        As for :func:`~cablefx.data.importers.from_arrays`.
    **options
        ``fps``, ``cable_mass``, ``base_pose`` of :func:`~cablefx.data.importers.from_arrays`.
    """
    src = Path(path)
    header, table = _read(src)
    col = {name: k for k, name in enumerate(header)}
    names = list(markers)
    if not names:
        raise ConfigError("markers must name at least one marker")
    known = {"t", "episode", *(f"{m}_{a}" for m in names for a in _AXES6)}
    known |= {c for g in GROUPS.values() for c in g}
    unknown = [h for h in header if h not in known]
    missing = [c for c in ("t", *(f"{m}_{a}" for m in names for a in _AXES6)) if c not in col]
    if unknown or missing:
        raise DataError(f"{src}: missing columns {missing}, unknown columns {unknown}")
    inputs: dict[str, np.ndarray] = {}
    for key, group in GROUPS.items():
        present = [c for c in group if c in col]
        if present and len(present) != len(group):
            raise DataError(f"{src}: {key} needs all of {list(group)}, has only {present}")
        if present:
            inputs[key] = table[:, [col[c] for c in group]]
    if "tcp_pose" in inputs:
        p = inputs["tcp_pose"]
        inputs["tcp_pose"] = pose_matrices(p[:, :3], p[:, 3:])
    pts = np.stack([table[:, [col[f"{m}_{a}"] for a in _AXES6]] for m in names], axis=1)
    episode = None
    if "episode" in col:
        e = table[:, col["episode"]]
        if not (np.isfinite(e).all() and (e == np.round(e)).all()):
            raise DataError(f"{src}: column 'episode' must hold integers")
        episode = e.astype(np.int64)
    return from_arrays(
        root, t=table[:, col["t"]], markers=pts, arc_lengths=arc_lengths,
        cable_length=cable_length, episode=episode, marker_names=names,
        source=f"csv:{src.name}", **options, **inputs,
    )  # fmt: skip

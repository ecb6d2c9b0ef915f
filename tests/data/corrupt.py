"""Helpers that corrupt a data set the way a disk, a careless edit or a bad writer would."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cablefx.data.format import decode_episode, encode_episode, sha256_file


def records(root: Path) -> list[dict]:
    return [json.loads(x) for x in (root / "meta/episodes.jsonl").read_text().splitlines()]


def write_records(root: Path, recs: list[dict]) -> None:
    (root / "meta/episodes.jsonl").write_text("".join(json.dumps(r) + "\n" for r in recs))


def rerecord(root: Path, index: int) -> None:
    """Make episode ``index``'s record match its file again (a deliberate edit)."""
    recs = records(root)
    for rec in recs:
        if rec["index"] == index:
            f = root / rec["file"]
            rec["bytes"], rec["sha256"] = f.stat().st_size, sha256_file(f)
    write_records(root, recs)


def edit_episode(root: Path, index: int, edit, n_nodes: int, rerecord_it: bool = True) -> None:
    """Decode episode ``index``, apply ``edit(arrays)`` in place, write it back (and record it)."""
    rec = next(r for r in records(root) if r["index"] == index)
    path = root / rec["file"]
    arrays = decode_episode(path, n_nodes, rec["n_frames"])
    edit(arrays)
    path.write_bytes(encode_episode(arrays, n_nodes, index))
    if rerecord_it:
        rerecord(root, index)


def flip_byte(path: Path, offset: int, mask: int = 0x01) -> None:
    data = bytearray(path.read_bytes())
    data[offset % len(data)] ^= mask or 1
    path.write_bytes(bytes(data))


def all_finite_or_camera(ds) -> bool:
    """True when every loaded simulator column is finite (the oracle of the fuzz tests)."""
    from cablefx.sim.schema import CAMERA_FEATURES

    cols = [a for ep in ds.episodes for k, a in ep.items() if k not in CAMERA_FEATURES]
    return all(np.isfinite(a).all() for a in cols)

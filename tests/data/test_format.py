"""The file-level pieces: Parquet encoding, atomic writes, JSON lines."""

from __future__ import annotations

import os
import stat

import numpy as np
import pyarrow.parquet as pq
import pytest

from cablefx.config.errors import DataError
from cablefx.data.fake import FakeEpisode
from cablefx.data.format import (
    append_line,
    atomic_write_bytes,
    decode_episode,
    encode_episode,
    read_jsonl,
)


def test_encode_decode_roundtrip_and_determinism(tmp_path, config):
    arrays = FakeEpisode()(config, 0).arrays
    data = encode_episode(arrays, 5, 0)
    assert data == encode_episode({k: v.copy() for k, v in arrays.items()}, 5, 0)
    p = tmp_path / "e.parquet"
    p.write_bytes(data)
    back = decode_episode(p, 5, 20)
    for k, v in arrays.items():
        np.testing.assert_array_equal(back[k], v)
        assert back[k].flags.writeable
    f = pq.ParquetFile(p)
    assert f.metadata.num_rows == 20 and f.metadata.num_row_groups == 1
    kv = f.schema_arrow.metadata
    assert kv[b"cablefx.episode_index"] == b"0"
    assert f.schema_arrow.field("node_pos").type.list_size == 15
    assert f.schema_arrow.field("node_pos").metadata[b"shape"] == b"[5, 3]"
    with pytest.raises(DataError, match="frames"):
        decode_episode(p, 5, 21)


def test_atomic_write_mode_and_no_leftovers(tmp_path):
    p = tmp_path / "sub" / "f.bin"
    atomic_write_bytes(p, b"one")
    atomic_write_bytes(p, b"two")
    assert p.read_bytes() == b"two"
    assert os.listdir(p.parent) == ["f.bin"]
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask


def test_read_jsonl_drops_only_a_torn_tail(tmp_path):
    p = tmp_path / "x.jsonl"
    assert read_jsonl(p, "x") == ([], False)
    append_line(p, {"a": 1})
    append_line(p, {"a": np.float64(2.5)})
    assert read_jsonl(p, "x") == ([{"a": 1}, {"a": 2.5}], False)
    with open(p, "a") as fh:
        fh.write('{"a": 3')
    assert read_jsonl(p, "x") == ([{"a": 1}, {"a": 2.5}], True)
    p.write_text('{"a": 1}\n[1, 2]\n')
    with pytest.raises(DataError, match="line 2 is not a JSON object"):
        read_jsonl(p, "x")

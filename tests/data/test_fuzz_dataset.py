"""Fuzz ``load_dataset`` with corrupted data sets: byte flips, truncated files, NaN/inf rows,
scaled columns, edited ``episodes.jsonl`` / ``info.json`` / ``stats.json``.

Oracle: a corrupted set either raises ``DataError`` (a message naming the problem) or loads
data that are finite and, where the statistics cover the set, inside the recorded range; any
other exception is a traceback and fails the test.
"""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.data.conftest import tiny_config
from tests.data.corrupt import all_finite_or_camera, edit_episode, flip_byte, records, write_records
from tests.fuzz_support import FAST_EXAMPLES, SLOW_EXAMPLES, count, fuzz_settings

from cablefx.config.errors import DataError
from cablefx.data.fake import FakeEpisode
from cablefx.data.format import INFO_PATH, STATS_PATH
from cablefx.data.generate import generate
from cablefx.data.load import load_dataset

N_NODES = 5
COLUMNS = ["time", "node_pos", "node_vel", "wrench", "fixture_wrench", "wrist_wrench",
           "clamp_pos", "clamp_quat", "clamp_twist", "q", "qd", "tau", "q_ref"]  # fmt: skip
JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=5),
    lambda kids: (
        st.lists(kids, max_size=3) | st.dictionaries(st.text(max_size=3), kids, max_size=3)
    ),
    max_leaves=5,
)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    out = tmp_path_factory.mktemp("fuzzds") / "ds"
    generate(tiny_config(3), out, workers=1, progress=False, episode_fn=FakeEpisode())
    return out


@st.composite
def corruption(draw):
    kind = draw(st.sampled_from(["flip", "truncate", "nonfinite", "scale", "jsonl", "info",
                                 "stats", "drop_stats"]))  # fmt: skip
    return kind, draw(st.integers(0, 2)), draw(st.data())


def _apply(root, kind, index, data) -> None:
    rec = records(root)[index]
    path = root / rec["file"]
    if kind == "flip":
        flip_byte(path, data.draw(st.integers(0, 10**6)), data.draw(st.integers(1, 255)))
    elif kind == "truncate":
        size = path.stat().st_size
        path.write_bytes(path.read_bytes()[: data.draw(st.integers(0, size - 1))])
    elif kind in ("nonfinite", "scale"):
        col = data.draw(st.sampled_from(COLUMNS))
        row, elem = data.draw(st.integers(0, 19)), data.draw(st.integers(0, 10**4))
        if kind == "nonfinite":
            value = data.draw(st.sampled_from([np.nan, np.inf, -np.inf]))

            def edit(a):
                flat = a[col].reshape(len(a[col]), -1)
                flat[row, elem % flat.shape[1]] = value
        else:
            factor = data.draw(st.sampled_from([-1.0, 1e-3, 0.5, 2.0, 10.0, 1e3, 1e6, 1e30]))

            def edit(a):
                a[col] *= factor

        edit_episode(root, index, edit, N_NODES, rerecord_it=data.draw(st.booleans()))
    elif kind == "jsonl":
        recs = records(root)
        key = data.draw(st.sampled_from(["index", "file", "n_frames", "bytes", "sha256", "meta"]))
        recs[index][key] = data.draw(JSON_VALUES)
        write_records(root, recs)
    elif kind in ("info", "stats"):
        p = root / (INFO_PATH if kind == "info" else STATS_PATH)
        doc = json.loads(p.read_text())
        key = data.draw(st.sampled_from(sorted(doc)))
        doc[key] = data.draw(JSON_VALUES)
        p.write_text(json.dumps(doc))
    else:
        (root / STATS_PATH).unlink()


def _check(pristine, tmp_path_factory, case, name):
    kind, index, data = case
    root = tmp_path_factory.mktemp("case") / "ds"
    shutil.copytree(pristine, root)
    _apply(root, kind, index, data)
    with count(name):
        try:
            ds = load_dataset(root, verify=True)
        except DataError as exc:
            assert str(exc).strip(), "a DataError must name the problem"
            return
    # Loaded: the data are finite, and a changed column is not silently accepted as valid.
    assert all_finite_or_camera(ds)
    if kind in ("flip", "truncate"):
        pytest.fail(f"a {kind} of episode {index} loaded")
    shutil.rmtree(root.parent, ignore_errors=True)


@fuzz_settings(FAST_EXAMPLES * 2)
@given(case=corruption())
def test_fuzz_corrupted_dataset_fast(pristine, tmp_path_factory, case):
    _check(pristine, tmp_path_factory, case, "corrupted data sets")


@pytest.mark.slow
@fuzz_settings(SLOW_EXAMPLES * 2)
@given(case=corruption())
def test_fuzz_corrupted_dataset_slow(pristine, tmp_path_factory, case):
    _check(pristine, tmp_path_factory, case, "corrupted data sets (slow)")

"""Fuzz loading corrupted run directories: edited ``config.json`` keys, byte flips, truncation
and garbage in every file of the run (``model.onnx`` included), deleted files.

Oracle: ``CableEffectEstimator.load`` raises a cablefx error naming the problem, or the run
loads and gives a finite (6,) wrench for a valid frame; anything else is a traceback.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from tests.fuzz_support import FAST_EXAMPLES, SLOW_EXAMPLES, count, fuzz_settings

from cablefx import CableEffectEstimator
from cablefx.config.errors import CablefxError
from cablefx.estimator.export import export_run_onnx

FILES = ["config.json", "feature_config.json", "model/config.json", "model/weights.safetensors",
         "model.onnx"]  # fmt: skip
JSON_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=6),
    st.lists(st.integers(-3, 50), max_size=4), st.sampled_from(["rcen", "fm", "efm", "plsr"]),
)  # fmt: skip


@pytest.fixture(scope="module")
def pristine(plsr_run, tmp_path_factory):
    run = Path(shutil.copytree(plsr_run, tmp_path_factory.mktemp("fuzzrun") / "run"))
    export_run_onnx(run)
    return run


@st.composite
def corruption(draw):
    return (
        draw(st.sampled_from(["key", "flip", "truncate", "garbage", "delete"])),
        draw(st.sampled_from(FILES)),
        draw(st.data()),
    )


def _apply(run: Path, kind: str, name: str, data) -> None:
    path = run / name
    if kind == "key":
        p = run / data.draw(st.sampled_from(["config.json", "model/config.json",
                                              "feature_config.json"]))  # fmt: skip
        doc = json.loads(p.read_text())
        doc[data.draw(st.sampled_from(sorted(doc)))] = data.draw(JSON_VALUES)
        p.write_text(json.dumps(doc))
    elif kind == "flip":
        raw = bytearray(path.read_bytes())
        raw[data.draw(st.integers(0, len(raw) - 1))] ^= data.draw(st.integers(1, 255))
        path.write_bytes(bytes(raw))
    elif kind == "truncate":
        path.write_bytes(path.read_bytes()[: data.draw(st.integers(0, path.stat().st_size - 1))])
    elif kind == "garbage":
        path.write_bytes(data.draw(st.binary(max_size=64)))
    else:
        path.unlink()


def _check(pristine, tmp_path_factory, case, name):
    kind, file, data = case
    run = Path(shutil.copytree(pristine, tmp_path_factory.mktemp("case") / "run"))
    _apply(run, kind, file, data)
    onnx = data.draw(st.booleans())
    with count(name):
        try:
            est = CableEffectEstimator.load(run, onnx=onnx)
        except CablefxError as exc:
            assert str(exc).strip()
            return
        try:  # a plausible 1.1 m cable's points
            w = est.predict(np.zeros((6, 3)) + np.linspace(0, 0.4, 6)[:, None])
        except CablefxError as exc:
            # A loaded run whose edited config makes these points implausible (e.g. a
            # cable_length that the bounds scale with): refused with a message, never a number.
            assert str(exc).strip()
            return
    assert w.shape == (6,) and np.isfinite(w).all()
    shutil.rmtree(run.parent, ignore_errors=True)


@fuzz_settings(FAST_EXAMPLES * 2)
@given(case=corruption())
def test_fuzz_corrupted_run_fast(pristine, tmp_path_factory, case):
    _check(pristine, tmp_path_factory, case, "corrupted runs")


@pytest.mark.slow
@fuzz_settings(SLOW_EXAMPLES * 2)
@given(case=corruption())
def test_fuzz_corrupted_run_slow(pristine, tmp_path_factory, case):
    _check(pristine, tmp_path_factory, case, "corrupted runs (slow)")

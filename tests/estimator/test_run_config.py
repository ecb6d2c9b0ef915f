"""Regression tests of issue 17 class 9: the parts of a run directory are cross-checked when
it is loaded, and loading never executes code from a file."""

from __future__ import annotations

import ast
import json
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest

from cablefx import CableEffectEstimator
from cablefx.config.errors import ConfigError
from cablefx.estimator.export import export_run_onnx
from cablefx.estimator.run_config import RECORDED_FILES, read_run_config

#: Six feature points of a plausible hanging cable, m (zeros would be a collapsed cable,
#: which the estimator refuses).
CABLE = np.c_[np.zeros(6), np.zeros(6), np.linspace(0.3, -0.3, 6)]


@pytest.fixture(scope="module")
def exported(plsr_run, tmp_path_factory):
    """Two exported runs (plsr rf m=6, and a copy of the seq run) in a private folder."""
    root = tmp_path_factory.mktemp("exported")
    a = Path(shutil.copytree(plsr_run, root / "a"))
    export_run_onnx(a)
    return a


@pytest.fixture(scope="module")
def other(data_dir, tmp_path_factory):
    from cablefx.estimator.training import train

    out = tmp_path_factory.mktemp("other") / "b"
    run = train(data_dir, out, model="plsr", representation="rf", m=4, progress=False,
                n_components=2)  # fmt: skip
    export_run_onnx(run)
    return run


def _copy(run, tmp_path):
    return Path(shutil.copytree(run, tmp_path / "run"))


def _edit_config(run, **changes):
    p = run / "config.json"
    cfg = json.loads(p.read_text())
    cfg.update(changes)
    p.write_text(json.dumps(cfg))


def _edit_json(path, **changes):
    doc = json.loads(path.read_text())
    doc.update(changes)
    path.write_text(json.dumps(doc))


def test_run_records_sizes_hashes_and_shapes(exported):
    files = json.loads((exported / "config.json").read_text())["files"]
    assert set(files) == {*RECORDED_FILES, "model.onnx"}
    assert all(len(files[f]["sha256"]) == 64 and files[f]["bytes"] > 0 for f in files)
    assert files["model/weights.safetensors"]["shapes"]
    est = CableEffectEstimator.load(exported, onnx=True)
    assert est.predict(CABLE).shape == (6,)


def test_representation_that_does_not_fit_the_weights(rcen_run, tmp_path):
    run = _copy(rcen_run, tmp_path)
    _edit_config(run, representation="fm")
    with pytest.raises(ConfigError, match="does not fit representation 'fm'"):
        CableEffectEstimator.load(run)


def test_onnx_copied_from_another_run(exported, other, tmp_path):
    run = _copy(exported, tmp_path)
    shutil.copy(other / "model.onnx", run / "model.onnx")
    for onnx in (True, False):
        with pytest.raises(ConfigError, match="model.onnx differs"):
            CableEffectEstimator.load(run, onnx=onnx)
    # Re-exporting replaces it and records the new file.
    export_run_onnx(run)
    CableEffectEstimator.load(run, onnx=True)


def test_onnx_copied_into_a_run_that_never_exported(plsr_run, other, tmp_path):
    run = _copy(plsr_run, tmp_path)
    shutil.copy(other / "model.onnx", run / "model.onnx")
    with pytest.raises(ConfigError, match="not recorded"):
        CableEffectEstimator.load(run, onnx=True)


@pytest.mark.parametrize(
    "changes, needle",
    [
        ({"model": "transformer9000"}, "unknown model 'transformer9000'"),
        ({"representation": "nope"}, "unknown representation"),
        ({"dt": 0.5}, "frame period"),
        ({"input_shape": [7]}, "does not fit"),
        ({"input_shape": None}, "'input_shape' must be"),
        ({"files": "x"}, "'files' must be"),
    ],
)
def test_edited_config(plsr_run, tmp_path, changes, needle):
    run = _copy(plsr_run, tmp_path)
    _edit_config(run, **changes)
    with pytest.raises(ConfigError, match=needle) as info:
        CableEffectEstimator.load(run)
    assert str(run) in str(info.value)  # names the file


@pytest.mark.parametrize(
    "action, needle",
    [
        (lambda r: (r / "feature_config.json").unlink(), "feature_config.json not found"),
        (lambda r: (r / "feature_config.json").write_text("{garbage"), "not valid JSON"),
        (lambda r: (r / "feature_config.json").write_text("[1, 2]"), "not a feature config"),
        (lambda r: _edit_json(r / "feature_config.json", n_per_half=""), "malformed"),
        (lambda r: (r / "model/weights.safetensors").write_bytes(b"\0" * 10), "weights"),
        (lambda r: (r / "model/config.json").write_text("{}"), "model/config.json differs"),
    ],
)
def test_broken_parts(plsr_run, tmp_path, action, needle):
    run = _copy(plsr_run, tmp_path)
    action(run)
    with pytest.raises(ConfigError, match=needle):
        CableEffectEstimator.load(run)


def test_feature_config_naming_other_nodes(plsr_run, other, tmp_path):
    run = _copy(plsr_run, tmp_path)
    shutil.copy(other / "feature_config.json", run / "feature_config.json")
    with pytest.raises(ConfigError, match="names nodes"):
        CableEffectEstimator.load(run)


def test_runs_written_before_the_record_load_unverified(exported, other, tmp_path, caplog):
    run = _copy(exported, tmp_path)
    cfg = json.loads((run / "config.json").read_text())
    del cfg["files"]
    (run / "config.json").write_text(json.dumps(cfg))
    with caplog.at_level(logging.WARNING, logger="cablefx.estimator"):
        est = CableEffectEstimator.load(run, onnx=True)
    assert "unverified" in caplog.text
    assert np.isfinite(est.predict(CABLE)).all()
    # Its structure is still checked: an ONNX graph of another shape is refused.
    shutil.copy(other / "model.onnx", run / "model.onnx")
    with pytest.raises(ConfigError, match="takes inputs"):
        read_run_config(run)


def test_loading_never_unpickles():
    """No loading path may call pickle, torch.load or np.load with pickles."""
    src = Path(__file__).resolve().parents[2] / "src" / "cablefx"
    bad = []
    for path in src.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import | ast.ImportFrom):
                names = [a.name for a in node.names] + [getattr(node, "module", None) or ""]
                if any(n.split(".")[0] in ("pickle", "dill", "cloudpickle") for n in names):
                    bad.append(f"{path.name}:{node.lineno} imports pickle")
            if isinstance(node, ast.Attribute) and node.attr == "load":
                owner = ast.unparse(node.value)
                if owner in ("torch", "pickle", "np", "numpy", "joblib"):
                    bad.append(f"{path.name}:{node.lineno} calls {owner}.load")
    assert not bad, bad

"""Crafted or damaged model directories cannot run code and fail with a clear error."""

from __future__ import annotations

import json
import os
import pickle
import shutil

import numpy as np
import pytest

import cablefx.models as M
from cablefx.config.errors import ConfigError
from cablefx.models.base import ModelFormatError


class _Boom:
    """Unpickling this creates a marker file: proof that code ran."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.mkdir, (self.marker,))


@pytest.fixture()
def saved(fitted, tmp_path):
    def _saved(name: str):
        d = tmp_path / name
        fitted[name].save(d)
        return d

    return _saved


def _edit(d, fn):
    cfg = json.loads((d / "config.json").read_text())
    fn(cfg)
    (d / "config.json").write_text(json.dumps(cfg))


@pytest.mark.parametrize("target", ["weights.safetensors", "config.json"])
def test_pickle_renamed_does_not_run(saved, tmp_path, target):
    d = saved("rcen")
    marker = tmp_path / "pwned"
    (d / target).write_bytes(pickle.dumps(_Boom(str(marker))))
    with pytest.raises(ModelFormatError, match="not a valid safetensors|not valid UTF-8 JSON"):
        M.load(d)
    assert not marker.exists()


def test_stray_pickle_files_are_never_read(saved, tmp_path, fitted, splits):
    d = saved("mlp")
    marker = tmp_path / "pwned"
    for name in ("model.pkl", "weights.pt", "pytorch_model.bin"):
        (d / name).write_bytes(pickle.dumps(_Boom(str(marker))))
    loaded = M.load(d)
    assert not marker.exists()
    Xt = splits["mlp"][2]
    np.testing.assert_array_equal(loaded.predict(Xt), fitted["mlp"].predict(Xt))


def test_model_format_error_is_a_config_error():
    assert issubclass(ModelFormatError, ConfigError)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda c: c.update(model="os.system"), "unknown model 'os.system'; valid names: rigid"),
        (lambda c: c.update(extra_key=1), "unexpected key"),
        (lambda c: c["params"].update(__class__="x"), "unknown hyperparameter"),
        (lambda c: c.pop("params"), "lacks key"),
        (lambda c: c.update(format="pickle"), "format"),
        (lambda c: c.update(input_shape=[6, 3]), "cannot rebuild|shape"),
        (lambda c: c.update(input_shape=[-1, 3, 3]), "input_shape"),
        (lambda c: c.update(a=-1.0), "'a'"),
        (lambda c: c.update(k=5.0), "'k'"),
        (lambda c: c["normalization"].update(x_std=[0.0] * 54), "normalization 'x_std'"),
        (lambda c: c["normalization"].pop("y_mean"), "y_mean"),
        (lambda c: c["params"].update(channels=16), "do not fit|shape"),
        (lambda c: c["params"].update(channels={"a": 1}), "JSON object"),
    ],
)
def test_crafted_config(saved, edit, match):
    d = saved("rcen")
    _edit(d, edit)
    with pytest.raises(ModelFormatError, match=match):
        M.load(d)


def test_non_standard_json_constants_rejected(saved):
    d = saved("rigid")
    text = (d / "config.json").read_text().replace('"check_rotation": true', '"x": NaN')
    (d / "config.json").write_text(text)
    with pytest.raises(ModelFormatError, match="NaN"):
        M.load(d)


@pytest.mark.parametrize("name", ["rigid", "plsr", "cnn"])
def test_wrong_tensor_shapes_and_keys(saved, name):
    from safetensors.numpy import load_file, save_file

    d = saved(name)
    tensors = load_file(str(d / "weights.safetensors"))
    key = sorted(tensors)[-1]
    bad = {**tensors, key: np.zeros((2, 2, 2), dtype=tensors[key].dtype)}
    save_file(bad, str(d / "weights.safetensors"))
    with pytest.raises(ModelFormatError, match="shape"):
        M.load(d)
    save_file({**tensors, "evil": np.zeros(1)}, str(d / "weights.safetensors"))
    if name == "cnn":
        with pytest.raises(ModelFormatError, match="unexpected"):
            M.load(d)
    save_file({k: v for k, v in tensors.items() if k != key}, str(d / "weights.safetensors"))
    with pytest.raises(ModelFormatError, match="lacks|missing"):
        M.load(d)


def test_non_finite_weights_rejected(saved):
    from safetensors.numpy import load_file, save_file

    d = saved("plsr")
    tensors = load_file(str(d / "weights.safetensors"))
    tensors["coef"][0, 0] = np.nan
    save_file(tensors, str(d / "weights.safetensors"))
    with pytest.raises(ModelFormatError, match="non-finite"):
        M.load(d)


def test_missing_files(saved, tmp_path):
    with pytest.raises(ModelFormatError, match="does not exist"):
        M.load(tmp_path / "nowhere")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelFormatError, match="no config.json"):
        M.load(tmp_path / "empty")
    d = saved("plsr")
    os.remove(d / "weights.safetensors")
    with pytest.raises(ModelFormatError, match="no weights.safetensors"):
        M.load(d)


def test_config_records_what_the_estimator_needs(saved, fitted):
    d = saved("rcen")
    cfg = json.loads((d / "config.json").read_text())
    assert cfg["model"] == "rcen" and cfg["input_shape"] == [6, 3, 3]
    assert cfg["a"] == fitted["rcen"].a_ and cfg["k"] == 1.0
    assert set(cfg["normalization"]) == {"x_mean", "x_std", "y_mean", "y_std"}
    assert cfg["training"]["n_parameters"] == fitted["rcen"].n_parameters_
    assert len(cfg["training"]["history"]["val_loss"]) == len(fitted["rcen"].history_["val_loss"])


def test_save_overwrites(saved, fitted, splits):
    d = saved("plsr")
    shutil.copy(d / "config.json", d / "old.json")
    fitted["plsr"].save(d)
    assert not list(d.glob("*.tmp"))


def test_rcen_weight_keys_are_stable_without_dropout():
    # Runs saved before the dropout option existed name the output layer head.4; a model
    # without dropout must keep that layout so those runs still load.
    from cablefx.models.architectures import RCENNet

    keys = [k for k in RCENNet(4, 9, 9, channels=8).state_dict() if k.startswith("head")]
    assert keys[-2:] == ["head.4.weight", "head.4.bias"]
    with_dropout = RCENNet(4, 9, 9, channels=8, dropout=0.2)
    assert "head.4.p" not in with_dropout.state_dict()
    assert any(type(m).__name__ == "Dropout" for m in with_dropout.head)

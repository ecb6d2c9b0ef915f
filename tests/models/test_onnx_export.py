"""ONNX graphs reproduce predict (standardization and un-scaling included) within 1e-5."""

from __future__ import annotations

import numpy as np
import pytest

import cablefx.models as M
from cablefx.models.base import ExportError
from cablefx.models.onnx_export import INPUT_NAME, onnx_session


@pytest.mark.parametrize("name", M.available())
def test_export_matches_predict(name, fitted, splits, tmp_path):
    model, Xt = fitted[name], splits[name][2]
    path = M.export_onnx(model, tmp_path / f"{name}.onnx", Xt)
    sess = onnx_session(path)
    assert sess.get_inputs()[0].shape == ["N", *model.input_shape_]
    for X in (Xt, Xt[:1]):  # dynamic batch, batch 1 included
        got = sess.run(None, {INPUT_NAME: X.astype(np.float32)})[0]
        assert got.shape == (len(X), 6)
        assert np.max(np.abs(got - model.predict(X))) <= 1e-5


def test_mismatch_raises_and_writes_nothing(fitted, splits, tmp_path):
    with pytest.raises(ExportError, match="differs"):
        M.export_onnx(fitted["mlp"], tmp_path / "m.onnx", splits["mlp"][2], atol=0.0)
    assert not (tmp_path / "m.onnx").exists()


def test_export_checks_the_sample(fitted, splits, tmp_path):
    from cablefx.config.errors import DataError

    with pytest.raises(DataError, match="shape"):
        M.export_onnx(fitted["rcen"], tmp_path / "m.onnx", splits["rcen"][2][:, :3])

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


def test_bound_session_reuses_its_buffers_and_matches_run(fitted, splits, tmp_path):
    from cablefx.models.onnx_export import BoundSession

    model, Xt = fitted["rcen"], splits["rcen"][2]
    sess = onnx_session(M.export_onnx(model, tmp_path / "rcen.onnx", Xt))
    x = np.zeros((1, *model.input_shape_), dtype=np.float32)
    bound = BoundSession(sess, x)
    for row in Xt[:3]:
        x[0] = row  # written in place: the binding holds the buffer's address
        want = sess.run(None, {INPUT_NAME: x})[0]
        got = bound.run()
        assert got is bound.out
        np.testing.assert_array_equal(got, want)
    with pytest.raises(ExportError, match="float32"):
        BoundSession(sess, x.astype(np.float64))

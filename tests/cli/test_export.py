"""``cablefx export --onnx`` on a tiny run: the file, its check, the estimator's ONNX path."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx import CableEffectEstimator
from cablefx.cli import main
from cablefx.estimator.training import train


@pytest.fixture(scope="module")
def run(data, tmp_path_factory):
    return train(data, tmp_path_factory.mktemp("export") / "run", model="mlp",
                 representation="rf", m=5, max_epochs=2, threads=1, progress=False,
                 hidden=(8, 8, 8, 8, 8))  # fmt: skip


def test_export_onnx(run, capsys):
    assert main(["export", "--run", str(run), "--onnx"]) == 0
    assert "written:" in capsys.readouterr().out and (run / "model.onnx").is_file()
    a = CableEffectEstimator.load(run)
    b = CableEffectEstimator.load(run, onnx=True)
    p = 0.1 * np.random.default_rng(0).normal(size=(4, 5, 3))  # within the cable's bounds
    tw = np.zeros((4, 6))  # a twist run (the default) needs the gripper twist
    np.testing.assert_allclose(b.predict(p, twist=tw), a.predict(p, twist=tw), atol=1e-5)


def test_one_line_errors(run, tmp_path, capsys):
    for argv, needle in (
        (["--run", str(run)], "--onnx"),
        (["--onnx"], "--run"),
        (["--run", str(tmp_path), "--onnx"], "not a cablefx run"),
    ):
        assert main(["export", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("cablefx export: error: ") and needle in err[0]

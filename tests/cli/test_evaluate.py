"""``cablefx evaluate`` end to end on a tiny fake data set."""

from __future__ import annotations

import json

import pytest

from cablefx.cli import main
from cablefx.estimator.training import train


@pytest.fixture(scope="module")
def run(data, tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("evaluate") / "run"
    return data, train(data, run_dir, model="plsr", representation="rf", m=5)


def test_evaluate_prints_and_writes(run, tmp_path, capsys):
    data, run_dir = run
    argv = ["evaluate", "--run", str(run_dir), "--data", str(data), "--noise-mm", "0.5",
            "--missing", "0.05", "--latency-calls", "5", "--out", str(tmp_path)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert out.startswith("# Evaluation of plsr") and "By episode mean speed" in out
    result = json.loads((tmp_path / "evaluation.json").read_text())
    assert result["noise_mm"] == 0.5 and result["missing"] == 0.05
    assert 0 < result["overall"]["force_mae_N"] and "latency" in result
    assert not (run_dir / "evaluation.json").exists()


def test_one_line_errors(run, capsys):
    data, run_dir = run
    for argv, needle in (
        (["--run", str(run_dir)], "--data"),
        (["--run", str(data), "--data", str(data)], "not a cablefx run"),
        (["--run", str(run_dir), "--data", str(data), "--missing", "2"], "--missing"),
        (["--run", str(run_dir), "--data", str(data), "--split", "test"], "split"),
    ):
        assert main(["evaluate", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("cablefx evaluate: error: ") and needle in err[0]

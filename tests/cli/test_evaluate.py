"""``cablefx evaluate`` end to end on a tiny fake data set."""

from __future__ import annotations

import json

import pytest

from cablefx.cli import main
from cablefx.config.cable import CableSpec
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.estimator.training import train
from cablefx.sim.config import SimConfig


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    base = tmp_path_factory.mktemp("evaluate")
    config = SimConfig(cable=CableSpec(n_segments=10), n_episodes=5, episode_duration=2.0, seed=1)
    generate(config, base / "ds", workers=1, progress=False, episode_fn=FakeEpisode())
    return base / "ds", train(base / "ds", base / "run", model="plsr", representation="rf", m=5)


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

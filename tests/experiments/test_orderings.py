"""The paper's qualitative orderings on a small simulated fixture (MuJoCo, a few minutes).

- RCEN's force error is below PLSR's (Table 3);
- a model's error grows with the measurement noise σ (Table 2, Fig. 8);
- and with the clamp speed (Fig. 9: the dynamic part of the cable effect grows with speed).

The fixture is small (a 20-segment cable, 12 training episodes of 10 s at 20 Hz), so only the
orderings are pinned, never the paper's numbers. What is compared is measured here, from the
real simulator, trainer and evaluator; nothing is hard-coded.

Measured once (2 shared cores): fixture 30 s; force MAE PLSR 1.13 N, RCEN 1.00 N (the
narrowest margin, 12 %); at σ = 0/2/5 mm PLSR 1.13/1.41/2.35 N, RCEN 1.00/1.38/2.41 N; slow
(0.10-0.15 m/s) against fast (0.8-1.0 m/s) PLSR 0.89/2.62 N, RCEN 0.74/2.09 N.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from cablefx.config.cable import CableSpec
from cablefx.data.generate import generate
from cablefx.estimator.evaluate import evaluate
from cablefx.estimator.training import train
from cablefx.sim.config import SimConfig, SimSettings

pytestmark = pytest.mark.slow

M = 6
PLSR = dict(n_components=10)
RCEN = dict(channels=16, fc=64, max_epochs=30, patience=6, batch_size=128, lr=2e-3)


def _simulate(out: Path, n: int, seed: int, speed: tuple[float, float] | None = None) -> Path:
    cfg = SimConfig(
        cable=CableSpec(n_segments=20),
        sim=SimSettings(n_subchains=4),
        n_episodes=n,
        episode_duration=10.0,
        seed=seed,
    )
    if speed is not None:
        cfg = cfg.replace(trajectory=dataclasses.replace(cfg.trajectory, speed_range=speed))
    generate(cfg, out, workers=1, progress=False)
    return out


@pytest.fixture(scope="module")
def fixture(tmp_path_factory):
    root = tmp_path_factory.mktemp("orderings")
    data = _simulate(root / "train", 12, seed=0)
    kw = dict(m=M, progress=False, threads=1, augment=0.0)
    runs = {
        "plsr": train(data, root / "plsr", model="plsr", representation="rf", **PLSR, **kw),
        "rcen": train(data, root / "rcen", model="rcen", representation="efm", **RCEN, **kw),
    }
    tests = {
        "mixed": _simulate(root / "test", 4, seed=1),
        "slow": _simulate(root / "slow", 3, seed=2, speed=(0.1, 0.15)),
        "fast": _simulate(root / "fast", 3, seed=3, speed=(0.8, 1.0)),
    }
    return runs, tests, root


def _force_error(run, data, out, **kw) -> float:
    res = evaluate(run, data, split="all", latency_calls=0, out_dir=out, **kw)
    return float(res["overall"]["force_mae_N"])


def test_rcen_below_plsr(fixture, tmp_path):
    runs, tests, _ = fixture
    plsr = _force_error(runs["plsr"], tests["mixed"], tmp_path / "p")
    rcen = _force_error(runs["rcen"], tests["mixed"], tmp_path / "r")
    assert rcen < plsr, f"RCEN {rcen:.3f} N is not below PLSR {plsr:.3f} N"


@pytest.mark.parametrize("model", ["plsr", "rcen"])
def test_error_grows_with_noise(fixture, tmp_path, model):
    runs, tests, _ = fixture
    errs = [
        _force_error(runs[model], tests["mixed"], tmp_path / f"n{s}", noise_mm=s, seed=5)
        for s in (0.0, 2.0, 5.0)
    ]
    assert errs[0] < errs[1] < errs[2], f"{model} force MAE at 0, 2, 5 mm: {errs}"


@pytest.mark.parametrize("model", ["plsr", "rcen"])
def test_error_grows_with_speed(fixture, tmp_path, model):
    runs, tests, _ = fixture
    slow = _force_error(runs[model], tests["slow"], tmp_path / "s")
    fast = _force_error(runs[model], tests["fast"], tmp_path / "f")
    assert slow < fast, f"{model} force MAE slow {slow:.3f} N, fast {fast:.3f} N"

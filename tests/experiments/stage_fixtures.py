"""Helpers of the experiment-stage tests: a tiny fake data set, budget and stage context.

Shared by test_experiments.py and test_generalization.py (the ``results`` fixture in conftest.py
runs the real configure and train stages on them once per test module).
"""

from __future__ import annotations

from pathlib import Path

from cablefx.config.cable import CableSpec
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.experiments._stages import run_configure, run_train
from cablefx.experiments.budget import ReproduceBudget
from cablefx.experiments.pipeline import StageContext
from cablefx.sim.config import SimConfig

TINY = {"channels": 4, "fc": 16, "patience": 1, "batch_size": 64, "device": "cpu"}


def make_dataset(out: Path, n_episodes: int = 6) -> Path:
    """A fake data set: 11 nodes, 40 frames per episode at 20 Hz (as tests/estimator)."""
    config = SimConfig(
        cable=CableSpec(n_segments=10), n_episodes=n_episodes, episode_duration=2.0, seed=3
    )
    generate(config, out, workers=1, progress=False, episode_fn=FakeEpisode())
    return out


def tiny_budget() -> ReproduceBudget:
    return ReproduceBudget(
        preset="test",
        m=6,
        headline_max_epochs=2,
        model_max_epochs=2,
        sweep_max_epochs=1,
        sweep_max_samples=120,
        noisy_mm=2.0,
        table2_noise_mm=(0.0, 5.0),
        runs={"rigid": ("rigid", "rf", 6), "plsr1": ("plsr", "rf", 6), "rcen": ("rcen", "efm", 6)},
        run_params={"rcen": TINY, "plsr1": {"n_components": 4}},
        sweep_params={"rcen": TINY},
    )


def make_ctx(results: Path, name: str, b: ReproduceBudget, config: dict) -> StageContext:
    out = results / name
    out.mkdir(parents=True, exist_ok=True)
    inputs = {s: results / s for s in ("simulate", "configure", "train")}
    return StageContext(name=name, out_dir=out, inputs=inputs, config=config, budget=b,
                        results_dir=results, seed=0, workers=1)  # fmt: skip


def trained_results(root: Path) -> Path:
    """``root`` with the simulate (fake, 6 episodes), configure and train stages done."""
    make_dataset(root / "simulate", n_episodes=6)
    b = tiny_budget()
    run_configure(make_ctx(root, "configure", b, {}))
    run_train(make_ctx(root, "train", b, {}))
    return root

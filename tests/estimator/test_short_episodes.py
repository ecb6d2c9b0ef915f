"""Regression test of issue 17 class 8: episodes shorter than the 21-frame speed window."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.config.cable import CableSpec
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.estimator.evaluate import evaluate
from cablefx.estimator.features import SPEED_WINDOW_S, _window_speed
from cablefx.estimator.training import train
from cablefx.sim.config import SimConfig


@pytest.mark.parametrize("n", [2, 3, 10, 20, 21, 22, 60])
def test_window_speed_any_length(n):
    dt = 0.05
    twist = np.random.default_rng(n).normal(size=(n, 6))
    got = _window_speed({"clamp_twist": twist}, dt)
    speed = np.linalg.norm(twist[:, :3], axis=1)
    half = round(SPEED_WINDOW_S / dt)
    want = [speed[max(i - half, 0) : i + half + 1].mean() for i in range(n)]
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_evaluate_on_half_second_episodes(tmp_path):
    # The reproducer: simulate --episodes 1 --duration 0.5, then evaluate --split all.
    config = SimConfig(cable=CableSpec(n_segments=10), n_episodes=3, episode_duration=0.5)
    generate(config, tmp_path / "ds", workers=1, progress=False, episode_fn=FakeEpisode())
    run = train(tmp_path / "ds", tmp_path / "run", model="plsr", representation="rf",
                nodes=[0, 3, 6, 10], progress=False, n_components=2)  # fmt: skip
    result = evaluate(run, tmp_path / "ds", split="all", latency_calls=0, out_dir=tmp_path / "ev")
    windows = result["by_window_speed"]
    assert sum(b["n_samples"] for b in windows) == 3 * 10  # every frame of every episode
    assert np.isfinite(result["overall"]["force_mae_N"])

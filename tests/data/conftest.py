"""Shared fixtures: a tiny cable (5 nodes), 20 frames per episode, the fake physics."""

from __future__ import annotations

import pytest

from cablefx.config.cable import CableSpec
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.sim.config import SimConfig


def tiny_config(n_episodes: int = 6, seed: int = 3) -> SimConfig:
    """5 nodes, 1 s at 20 Hz = 20 frames per episode."""
    return SimConfig(
        cable=CableSpec(n_segments=4), n_episodes=n_episodes, episode_duration=1.0, seed=seed
    )


@pytest.fixture
def config() -> SimConfig:
    return tiny_config()


@pytest.fixture
def dataset_dir(tmp_path, config):
    """A generated data set of 6 clean episodes (in-process, fast)."""
    out = tmp_path / "ds"
    generate(config, out, workers=1, progress=False, episode_fn=FakeEpisode())
    return out

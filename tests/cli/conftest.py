"""Fixtures shared by the CLI tests: tiny fake data sets and runs, and fake physics."""

from __future__ import annotations

import functools

import pytest
from tests.cli.cli_fixtures import fake_data

import cablefx.data.generate as gen
from cablefx.data.fake import FakeEpisode


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """A fake data set: 5 episodes of 2 s, 11 nodes, seed 1."""
    return fake_data(tmp_path_factory.mktemp("cli-data") / "ds", n_episodes=5)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(data set, plsr run, a regular file, an empty directory) under one temporary root."""
    from cablefx.estimator.training import train

    root = tmp_path_factory.mktemp("cli")
    fake_data(root / "ds", n_episodes=4)
    run = train(root / "ds", root / "run", model="plsr", representation="rf", m=4,
                progress=False, n_components=2)  # fmt: skip
    (root / "afile").write_text("not a directory\n")
    (root / "empty").mkdir()
    return {"ds": root / "ds", "run": run, "file": root / "afile", "empty": root / "empty",
            "root": root}  # fmt: skip


@pytest.fixture
def fake_physics(monkeypatch):
    """Make the commands run the fake episode function instead of MuJoCo."""
    monkeypatch.setattr(gen, "generate", functools.partial(gen.generate, episode_fn=FakeEpisode()))

"""Tiny data set (fake physics, 11 nodes, 6 episodes × 2 s) and tiny runs, shared by the tests.

The runs that test streaming, validation and the fast paths are trained with
``gripper_velocity="difference"`` so those tests need no twist; ``twist_run`` is the default
(twist) mode, tested by the equivalence, README and twist-mode tests.
"""

from __future__ import annotations

import pytest

from cablefx.config.cable import CableSpec
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.sim.config import SimConfig

TINY_RCEN = dict(channels=4, fc=16, max_epochs=3, patience=2, batch_size=64, device="cpu")


def make_dataset(out, n_episodes: int = 6, seed: int = 3):
    """Write a fake data set (11 nodes, 40 frames per episode at 20 Hz) to ``out``."""
    config = SimConfig(
        cable=CableSpec(n_segments=10), n_episodes=n_episodes, episode_duration=2.0, seed=seed
    )
    generate(config, out, workers=1, progress=False, episode_fn=FakeEpisode())
    return out


@pytest.fixture(scope="session")
def data_dir(tmp_path_factory):
    return make_dataset(tmp_path_factory.mktemp("estimator") / "ds")


@pytest.fixture(scope="session")
def plsr_run(data_dir, tmp_path_factory):
    from cablefx.estimator.training import train

    out = tmp_path_factory.mktemp("runs") / "plsr"
    return train(data_dir, out, model="plsr", representation="rf", m=6, progress=False,
                 n_components=4, gripper_velocity="difference")  # fmt: skip


@pytest.fixture(scope="session")
def rcen_run(data_dir, tmp_path_factory):
    from cablefx.estimator.training import train

    out = tmp_path_factory.mktemp("runs") / "rcen"
    return train(data_dir, out, model="rcen", representation="efm", m=6, progress=False,
                 threads=1, gripper_velocity="difference", **TINY_RCEN)  # fmt: skip


@pytest.fixture(scope="session")
def twist_run(data_dir, tmp_path_factory):
    from cablefx.estimator.training import train

    out = tmp_path_factory.mktemp("runs") / "twist"
    return train(data_dir, out, model="rcen", representation="efm", m=6, progress=False,
                 threads=1, **TINY_RCEN)  # fmt: skip


@pytest.fixture(scope="session")
def seq_run(data_dir, tmp_path_factory):
    from cablefx.estimator.training import train

    out = tmp_path_factory.mktemp("runs") / "seq"
    return train(data_dir, out, model="plsr", representation="efm_seq", history=3,
                 nodes=[0, 2, 5, 8, 10], progress=False, n_components=4,
                 gripper_velocity="difference")  # fmt: skip


@pytest.fixture(scope="session")
def kalman_run(data_dir, tmp_path_factory):
    """A run whose points go through the marker tracker (``point_filter="kalman"``)."""
    from cablefx.estimator.training import train

    out = tmp_path_factory.mktemp("runs") / "kalman"
    return train(data_dir, out, model="rcen", representation="efm", m=6, progress=False,
                 threads=1, point_filter="kalman", **TINY_RCEN)  # fmt: skip


@pytest.fixture(scope="session")
def kalman_seq_run(data_dir, tmp_path_factory):
    """A history run (efm_seq) through the marker tracker."""
    from cablefx.estimator.training import train

    out = tmp_path_factory.mktemp("runs") / "kalman_seq"
    return train(data_dir, out, model="plsr", representation="efm_seq", history=3,
                 nodes=[0, 2, 5, 8, 10], progress=False, n_components=4,
                 gripper_velocity="difference", point_filter="kalman")  # fmt: skip

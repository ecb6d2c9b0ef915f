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


def _train(data_dir, tmp_path_factory, name: str, **kw):
    """Train the tiny run ``name`` into its own temporary folder (no progress output)."""
    from cablefx.estimator.training import train

    return train(data_dir, tmp_path_factory.mktemp("runs") / name, progress=False, **kw)


#: Settings of the tiny runs: a PLSR on RF, RCENs on EFM, PLSR on a 3-frame EFM history.
PLSR = dict(model="plsr", representation="rf", m=6, n_components=4)
RCEN = dict(model="rcen", representation="efm", m=6, threads=1, **TINY_RCEN)
SEQ = dict(model="plsr", representation="efm_seq", history=3, nodes=[0, 2, 5, 8, 10],
           n_components=4)  # fmt: skip


@pytest.fixture(scope="session")
def plsr_run(data_dir, tmp_path_factory):
    return _train(data_dir, tmp_path_factory, "plsr", gripper_velocity="difference", **PLSR)


@pytest.fixture(scope="session")
def rcen_run(data_dir, tmp_path_factory):
    return _train(data_dir, tmp_path_factory, "rcen", gripper_velocity="difference", **RCEN)


@pytest.fixture(scope="session")
def twist_run(data_dir, tmp_path_factory):
    return _train(data_dir, tmp_path_factory, "twist", **RCEN)


@pytest.fixture(scope="session")
def seq_run(data_dir, tmp_path_factory):
    return _train(data_dir, tmp_path_factory, "seq", gripper_velocity="difference", **SEQ)


@pytest.fixture(scope="session")
def stack_run(data_dir, tmp_path_factory):
    """A history run on the stacked EFM (``efm_stack``, 2 frames), twist."""
    return _train(data_dir, tmp_path_factory, "stack", **{**SEQ, "representation": "efm_stack",
                                                         "history": 2})  # fmt: skip


@pytest.fixture(scope="session")
def kalman_run(data_dir, tmp_path_factory):
    """A run whose points go through the marker tracker (``point_filter="kalman"``)."""
    return _train(data_dir, tmp_path_factory, "kalman", point_filter="kalman", **RCEN)


@pytest.fixture(scope="session")
def kalman_seq_run(data_dir, tmp_path_factory):
    """A history run (efm_seq) through the marker tracker."""
    return _train(data_dir, tmp_path_factory, "kalman_seq", gripper_velocity="difference",
                  point_filter="kalman", **SEQ)  # fmt: skip


@pytest.fixture(scope="session")
def axis_run(data_dir, tmp_path_factory):
    """A twist RCEN with the tool axis as a model input (``tool_axis=True``)."""
    return _train(data_dir, tmp_path_factory, "axis", tool_axis=True, **RCEN)


@pytest.fixture(scope="session")
def axis_diff_run(data_dir, tmp_path_factory):
    """A "difference" PLSR with the tool axis: the axis point is differenced, no twist."""
    return _train(data_dir, tmp_path_factory, "axis_diff", tool_axis=True,
                  gripper_velocity="difference", **PLSR)  # fmt: skip


@pytest.fixture(scope="session")
def axis_seq_run(data_dir, tmp_path_factory):
    """A history run (efm_seq, twist) through the marker tracker, with the tool axis."""
    return _train(data_dir, tmp_path_factory, "axis_seq", tool_axis=True, point_filter="kalman",
                  **SEQ)  # fmt: skip

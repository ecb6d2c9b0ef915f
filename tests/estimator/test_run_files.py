"""``run_files.training_differences``: when two run directories are one training."""

from __future__ import annotations

import json

import pytest

from cablefx.estimator.run_files import training_differences
from cablefx.estimator.training import train


@pytest.fixture(scope="module")
def twins(data_dir, tmp_path_factory):
    """The same PLSR trained twice, and once at another noise and once with other params."""
    root = tmp_path_factory.mktemp("twins")
    # fixed nodes: Algorithm 1 on noisy data may choose others, which is a real difference
    kw = dict(model="plsr", representation="rf", nodes=[0, 2, 4, 6, 8, 10], n_components=4,
              gripper_velocity="difference", progress=False)  # fmt: skip
    a = train(data_dir, root / "a", **kw)
    b = train(data_dir, root / "b", **kw)
    noisy = train(data_dir, root / "noisy", noise_mm=2.0, **kw)
    other = train(data_dir, root / "other", **{**kw, "n_components": 3})
    return a, b, noisy, other


def test_the_same_training_twice_has_no_difference(twins):
    a, b, _, _ = twins
    # two fits: their records of when and how fast differ, what they were trained on does not
    ca, cb = (json.loads((r / "config.json").read_text()) for r in (a, b))
    assert ca["created_unix"] != cb["created_unix"]
    assert training_differences(a, b) == []
    assert training_differences(b, a) == []


def test_another_noise_is_a_difference_unless_expected(twins):
    a, _, noisy, _ = twins
    assert "noise_mm" in training_differences(noisy, a)
    # a noisy training augments at its own sigma (estimator.training), a clean one at 1 mm
    assert training_differences(noisy, a, noise_mm=2.0) == ["augment_noise_mm"]
    assert training_differences(noisy, a, noise_mm=2.0, augment_noise_mm=2.0) == []
    assert training_differences(noisy, a, noise_mm=5.0, augment_noise_mm=2.0) == ["noise_mm"]


def test_other_hyperparameters_are_named(twins):
    a, _, _, other = twins
    assert "model_params" in training_differences(other, a)


def test_a_missing_or_foreign_config_is_never_the_same(twins, tmp_path):
    a = twins[0]
    assert training_differences(tmp_path / "nowhere", a) == ["config.json"]
    (tmp_path / "config.json").write_text(json.dumps({"format": "something else"}))
    assert training_differences(tmp_path, a) == ["config.json"]
    assert training_differences(a, tmp_path) == ["config.json"]

"""The stages call the parts with their keywords as they are: a wrong one fails loudly."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

import cablefx.estimator.training as training
from cablefx.config.errors import ConfigError
from cablefx.experiments import _stages
from cablefx.experiments.budget import get_budget


def _ctx(tmp_path, budget):
    return SimpleNamespace(
        budget=budget, seed=0, workers=None, data_dir=tmp_path / "data", out_dir=tmp_path
    )


def _call(ctx):
    return _stages._train(
        ctx,
        "rcen",
        ctx.out_dir / "rcen",
        model="rcen",
        representation="efm",
        m=10,
        noise_mm=0.0,
        headline=True,
        feature_config=None,
    )


def test_a_renamed_train_parameter_fails_loudly(tmp_path, monkeypatch):
    # train() as if its noise_mm had been renamed: the stage must not drop the keyword.
    def renamed(data_dir, out_dir, model, representation, m, noise, n_runs, seed, max_epochs):
        pytest.fail("must not be reached")

    monkeypatch.setattr(training, "train", renamed)
    with pytest.raises(TypeError, match="noise_mm"):
        _call(_ctx(tmp_path, get_budget("quick")))


def test_a_renamed_parameter_that_falls_into_model_params_fails_loudly(tmp_path, monkeypatch):
    # With train's **model_params the stray keyword reaches make(), which names it.
    from cablefx.models import make

    def renamed(data_dir, out_dir, model, representation, m, noise=0.0, **model_params):
        for k in ("n_runs", "seed", "max_epochs", "feature_config", "threads", "progress"):
            model_params.pop(k)
        make(model, **model_params)
        pytest.fail("must not be reached")

    monkeypatch.setattr(training, "train", renamed)
    with pytest.raises(ConfigError, match="no parameter.*noise_mm"):
        _call(_ctx(tmp_path, get_budget("quick")))


def test_every_keyword_reaches_train(tmp_path, monkeypatch):
    seen = {}

    def spy(data_dir, out_dir, **kw):
        seen.update(kw)
        return out_dir

    monkeypatch.setattr(training, "train", spy)
    budget = get_budget("quick")
    path, kwargs = _call(_ctx(tmp_path, budget))
    assert path == tmp_path / "rcen"
    assert seen["noise_mm"] == 0.0 and seen["max_epochs"] == budget.headline_max_epochs
    assert seen["channels"] == budget.run_params["rcen"]["channels"]  # the model's own
    assert seen["mirror"] is budget.headline_mirror is True  # the quick headline's mirror images
    assert seen["yaw_augment_deg"] == budget.headline_yaw_deg == 180.0  # and its rotations
    assert seen["tool_axis"] is budget.tool_axis is True  # the robot's orientation as an input
    assert set(kwargs) < set(seen)
    _call(_ctx(tmp_path, get_budget("paper")))
    assert seen["tool_axis"] is False  # the paper preset keeps the paper's inputs


def test_the_tool_axis_enters_the_training_stages_hashes_only_when_set():
    from cablefx.experiments._stages import experiment_config, training_config

    quick, paper = get_budget("quick"), get_budget("paper")
    assert training_config(quick)["tool_axis"] is True
    assert "tool_axis" not in training_config(paper)  # older budgets keep their stage hashes
    assert experiment_config("train_noisy", quick)["tool_axis"] is True
    assert experiment_config("table1", quick)["tool_axis"] is True
    assert "tool_axis" not in experiment_config("table2", quick)  # the sweep keeps its inputs
    with pytest.raises(ConfigError, match="tool_axis must be true or false"):
        quick.replace(tool_axis="yes")


def test_a_hyperparameter_that_clashes_with_the_budget_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(training, "train", lambda *a, **k: pytest.fail("train was called"))
    budget = get_budget("quick")
    bad = budget.replace(run_params={"rcen": {"max_epochs": 3}})
    with pytest.raises(ConfigError, match=r"run_params\['rcen'\] sets max_epochs"):
        _call(_ctx(tmp_path, bad))

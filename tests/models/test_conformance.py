"""Every registered model meets the contract of ``cablefx.models.checks`` (as scikit-learn's
estimator checks), and so does the user model of docs/models.md, registered from outside."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import cablefx.models as M
from cablefx.config.errors import ConfigError
from cablefx.models.checks import check_model

from .conftest import TINY, dataset

DOC = Path(__file__).resolve().parents[2] / "docs" / "models.md"
# A few epochs: the checks are about the contract, not the fit.
CHEAP = {"max_epochs": 3, "patience": 2, "seed": 1}
COMMON_BAD = {"lr": -1.0, "patience": 0, "val_fraction": 1.5, "seed": -3, "optimizer": "sgd"}
BAD: dict[str, dict] = {
    "rigid": {"gravity": (0.0, 0.0, 0.0)},
    "plsr": {"n_components": 0},
    "mlp": {"hidden": (), "batch_norm": "yes", **COMMON_BAD},
    "cnn": {"channels": (8, 0), "kernel_size": 0, "standardize": "global", **COMMON_BAD},
    "bilstm": {"hidden_size": 0, "seq_shape": (9,), **COMMON_BAD},
    "rcen": {"channels": 0, "dropout": 1.0, "n_blocks": -1, **COMMON_BAD},
}
BUILTIN = ("rigid", "plsr", "mlp", "cnn", "bilstm", "rcen")


def _doc_blocks() -> list[str]:
    text = DOC.read_text(encoding="utf-8")
    section = text.split("## How to add a model", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


@pytest.fixture
def user_model():
    """The docs' example, executed as a user would: it registers "ridge" from outside."""
    namespace: dict = {}
    exec(compile(_doc_blocks()[0], str(DOC), "exec"), namespace)
    try:
        yield namespace["RidgeModel"], namespace
    finally:
        M.unregister_model("ridge")


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_model_conforms(name):
    X, y = dataset(name, 96, seed=1)
    params = {**TINY[name], **(CHEAP if "max_epochs" in TINY[name] else {})}
    check_model(M.make(name, **params), X[:72], y[:72], X[72:], y[72:], bad_params=BAD[name])


def test_every_registered_model_is_covered():
    assert set(M.available()) == set(BUILTIN)  # a new built-in model needs its BAD entry


def test_the_docs_example_registers_and_conforms(user_model, tmp_path):
    cls, namespace = user_model
    assert "ridge" in M.available() and M.model_class("ridge") is cls
    exec(compile(_doc_blocks()[1], str(DOC), "exec"), namespace)  # the docs' check_model call
    X, y = dataset("mlp", 64, seed=3)
    model = M.make("ridge", alpha=0.1).fit(X, y)
    back = M.load(model.save(tmp_path / "m"))
    np.testing.assert_array_equal(back.predict(X), model.predict(X))


def test_a_non_conforming_model_is_caught(user_model):
    cls, _ = user_model

    class Leaky(cls):
        def _fit(self, X, y, X_val, y_val, sample_weight):
            super()._fit(X, y, X_val, y_val, sample_weight)
            self.coefficients = self.coef_  # learned state without the trailing "_"

    M.register_model("ridge", Leaky, replace=True)
    X, y = dataset("mlp", 40, seed=0)
    with pytest.raises(AssertionError, match="check_fit_predict.*coefficients"):
        check_model(Leaky(), X, y)


def test_registry_refuses_bad_registrations(user_model):
    cls, _ = user_model
    with pytest.raises(ConfigError, match="registered already"):
        M.register_model("ridge", cls)
    with pytest.raises(ConfigError, match="built-in"):
        M.register_model("rcen", cls)
    with pytest.raises(ConfigError, match="CableEffectModel subclass"):
        M.register_model("thing", dict)
    with pytest.raises(ConfigError, match="name is 'ridge', not 'other'"):
        M.register_model("other", cls)
    with pytest.raises(ConfigError, match="lower case"):
        M.register_model("Ridge2", type("R2", (cls,), {"name": ""}))
    with pytest.raises(ConfigError, match="cannot be removed"):
        M.unregister_model("plsr")
    assert "other" not in M.available()

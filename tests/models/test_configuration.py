"""The hyperparameter dataclasses: validation, and the same keywords as before the split."""

from __future__ import annotations

import pytest

import cablefx.models as M
from cablefx.config.errors import ConfigError
from cablefx.models.configuration import (
    BiLSTMConfig,
    CNNConfig,
    MLPConfig,
    OptimizerSettings,
    RCENConfig,
    TrainingConfig,
)

# The keywords the four networks took before their hyperparameters became dataclasses: every
# saved run's ``params`` holds exactly these, so each must still be accepted, with nothing new.
_TRAINING_BEFORE = {
    "max_epochs", "batch_size", "lr", "weight_decay", "optimizer", "lr_schedule", "warmup",
    "min_lr_ratio", "plateau_patience", "patience", "n_runs", "seed", "k", "val_fraction",
    "device", "progress",
}  # fmt: skip
BEFORE = {
    "mlp": {"hidden", "batch_norm"} | _TRAINING_BEFORE,
    "cnn": {"channels", "kernel_size", "standardize"} | _TRAINING_BEFORE,
    "bilstm": {"hidden_size", "num_layers", "head", "seq_shape"} | _TRAINING_BEFORE,
    "rcen": {"channels", "n_blocks", "fc", "dropout", "standardize"} | _TRAINING_BEFORE,
}
CONFIGS = {"mlp": MLPConfig, "cnn": CNNConfig, "bilstm": BiLSTMConfig, "rcen": RCENConfig}


@pytest.mark.parametrize("name", sorted(BEFORE))
def test_keywords_are_those_of_saved_runs(name):
    assert set(M.make(name).get_params()) == BEFORE[name]


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_defaults_come_from_the_dataclasses(name):
    model = M.make(name)
    assert model.architecture_config() == CONFIGS[name]()
    assert model.training_config() == TrainingConfig()


def test_architecture_fields_are_positional_training_fields_keyword_only():
    assert M.MLPModel((8, 8)).hidden == (8, 8)
    with pytest.raises(TypeError):
        M.MLPModel((8,), False, 200)


@pytest.mark.parametrize(
    "cls, bad",
    [
        (MLPConfig, {"hidden": (8, 0)}),
        (MLPConfig, {"hidden": "64"}),
        (CNNConfig, {"kernel_size": 2.5}),
        (BiLSTMConfig, {"seq_shape": (3, 0)}),
        (RCENConfig, {"dropout": float("nan")}),
        (RCENConfig, {"standardize": "global"}),
        (TrainingConfig, {"val_fraction": 0.0}),
        (TrainingConfig, {"seed": True}),
        (TrainingConfig, {"lr": float("inf")}),
        (TrainingConfig, {"device": 0}),
    ],
)
def test_bad_values_name_the_field(cls, bad):
    (field,) = bad
    with pytest.raises(ConfigError, match=field):
        cls(**bad)


def test_set_params_is_validated_again_at_fit():
    import numpy as np

    model = M.make("mlp", hidden=(4,), max_epochs=1, progress=False, device="cpu")
    model.set_params(lr=-1.0)
    X, y = np.zeros((8, 3)), np.zeros((8, 6))
    with pytest.raises(ConfigError, match="lr"):
        model.fit(X, y)
    assert not hasattr(model, "input_shape_")  # a refused fit leaves no fitted state


def test_trainer_config_is_the_optimizer_settings():
    cfg = TrainingConfig(lr=2e-3, patience=4).trainer_config()
    assert isinstance(cfg, OptimizerSettings) and cfg.lr == 2e-3 and cfg.patience == 4
    assert not hasattr(cfg, "val_fraction") and cfg.min_delta == 0.0

"""The shared trainer's contract, on a network small enough to be instant."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cablefx.config.errors import ConfigError
from cablefx.models.trainer import (
    TrainConfig,
    evaluate_loss,
    lr_factor,
    resolve_device,
    train,
    wrench_loss,
)


def _data(n=128, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.normal(size=(n, 4))
    y = np.concatenate([X[:, :3] * 2 + 1, 0.5 * X[:, 1:4]], axis=1)
    return X, y


def _build():
    return torch.nn.Linear(4, 6)


def test_best_checkpoint_is_returned():
    X, y = _data()
    Xv, yv = _data(32, 1)
    cfg = TrainConfig(max_epochs=30, batch_size=16, lr=0.05, patience=30, progress=False)
    res = train(_build, X, y, Xv, yv, cfg)
    assert len(res.history["val_loss"]) == 30
    assert res.best_val_loss == min(res.history["val_loss"])
    got = evaluate_loss(
        res.net, torch.tensor(Xv, dtype=torch.float32), torch.tensor(yv, dtype=torch.float32), cfg.k
    )
    assert got == pytest.approx(res.best_val_loss, rel=1e-6)
    assert not res.net.training


def test_progress_bar_shows_losses(capsys):
    X, y = _data()
    train(_build, X, y, X, y, TrainConfig(max_epochs=2, progress=True))
    err = capsys.readouterr().err
    assert "train=" in err and "val=" in err


def test_cosine_term():
    a = torch.tensor([[1.0, 0, 0, 0, 0, 0]])
    b = torch.tensor([[0.0, 1, 0, 0, 0, 0]])
    assert float(wrench_loss(a, b, k=0.0)) == pytest.approx(2 / 6)
    assert float(wrench_loss(a, b, k=2.0)) == pytest.approx(2 / 6 + 2.0)
    weights = torch.tensor([1.0, 0.0])  # the mismatched sample is weighed out
    assert float(wrench_loss(torch.cat([a, a]), torch.cat([a, b]), 1.0, weights)) == 0.0


@pytest.mark.parametrize(
    "kw", [{"max_epochs": 0}, {"lr": 0.0}, {"k": -1.0}, {"n_runs": 1.5}, {"batch_size": "8"}]
)
def test_config_validation(kw):
    with pytest.raises(ConfigError):
        TrainConfig(**kw)


def test_devices():
    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ConfigError, match="not a torch device"):
        resolve_device("gpu please")


def test_single_process_ignores_torchrun_absence(monkeypatch):
    monkeypatch.setenv("WORLD_SIZE", "1")
    X, y = _data()
    res = train(_build, X, y, X, y, TrainConfig(max_epochs=1, progress=False))
    assert isinstance(res.net, torch.nn.Linear)  # no DDP wrapper on the result


@pytest.mark.parametrize(
    "kw",
    [{"optimizer": "sgd"}, {"lr_schedule": "step"}, {"warmup": 1.0}, {"plateau_patience": 0}],
)
def test_schedule_validation(kw):
    with pytest.raises(ConfigError):
        TrainConfig(**kw)


def test_lr_factor_shapes():
    cos = TrainConfig(lr_schedule="cosine", min_lr_ratio=0.0)
    assert lr_factor(cos, 0, 100) == pytest.approx(1.0)
    assert lr_factor(cos, 50, 100) == pytest.approx(0.5)
    assert lr_factor(cos, 100, 100) == pytest.approx(0.0, abs=1e-12)
    one = TrainConfig(lr_schedule="onecycle", warmup=0.2, min_lr_ratio=0.0)
    assert lr_factor(one, 0, 100) == pytest.approx(0.04)
    assert lr_factor(one, 20, 100) == pytest.approx(1.0)
    assert lr_factor(one, 10, 100) < 1.0 and lr_factor(one, 60, 100) == pytest.approx(0.5)
    for flat in ("constant", "plateau"):
        assert lr_factor(TrainConfig(lr_schedule=flat), 77, 100) == 1.0


def test_cosine_schedule_is_recorded_and_decays():
    X, y = _data()
    cfg = TrainConfig(
        max_epochs=10, batch_size=32, lr=0.05, patience=10, lr_schedule="cosine", progress=False
    )
    lrs = train(_build, X, y, X, y, cfg).history["lr"]
    assert len(lrs) == 10 and lrs[0] < 0.05
    assert all(a > b for a, b in zip(lrs[:-1], lrs[1:], strict=True))
    assert 0.05 * 0.01 <= lrs[-1] < 0.05 * 0.02  # the last step sits just above the floor


def test_plateau_halves_the_rate_and_adamw_trains():
    X, y = _data()
    Xv = X + 100.0  # a validation set the model never improves on after a while
    cfg = TrainConfig(
        max_epochs=12,
        batch_size=32,
        lr=0.05,
        patience=12,
        lr_schedule="plateau",
        plateau_patience=2,
        optimizer="adamw",
        weight_decay=1e-2,
        progress=False,
    )
    lrs = train(_build, X, y, Xv, y, cfg).history["lr"]
    assert lrs[0] == 0.05 and min(lrs) < 0.05
    assert all(b in (a, a / 2) for a, b in zip(lrs[:-1], lrs[1:], strict=True))

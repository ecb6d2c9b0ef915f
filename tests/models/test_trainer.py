"""The shared trainer's contract, on a network small enough to be instant."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from cablefx.config.errors import ConfigError
from cablefx.models.trainer import TrainConfig, evaluate_loss, resolve_device, train, wrench_loss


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

"""YawAugment: a rotation of the encoded sample is the encoding of the rotated cable."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

import cablefx.models as M
from cablefx.config.errors import ConfigError, DataError
from cablefx.models.augment import YawAugment, vector_pairs
from cablefx.models.trainer import TrainConfig, train
from cablefx.representation import get, names


def _yaw(theta: np.ndarray) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    R = np.zeros((len(theta), 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    return R


def _turn(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Each sample's vectors (B, ..., 3) turned by its own R (B, 3, 3)."""
    return np.einsum("bij,b...j->b...i", R, v)


@pytest.mark.parametrize(
    "name, kw",
    [(n, {}) for n in names() if n != "efm_seq"]
    + [("efm_seq", {"stacking": "helix"}), ("efm_seq", {"stacking": "channels"})],
)
def test_rotating_the_encoding_is_encoding_the_rotated_cable(name, kw):
    rep = get(name)
    assert rep.vector_axis is not None  # every built-in can be turned
    rng = np.random.default_rng(0)
    shape = (7, 3, 8, 3) if rep.needs_history else (7, 8, 3)
    p, v = rng.normal(size=shape), rng.normal(size=shape)
    theta = rng.uniform(-math.pi, math.pi, 7)
    R = _yaw(theta)
    want = rep.transform(_turn(R, p), _turn(R, v), **kw)
    X = torch.as_tensor(rep.transform(p, v, **kw))
    y = rng.normal(size=(7, 6))
    got, _ = YawAugment(180.0, rep.vector_axis).rotate(X, torch.as_tensor(y), torch.tensor(theta))
    np.testing.assert_allclose(got.numpy(), want, atol=1e-12)
    assert not np.allclose(got.numpy(), X.numpy())  # it did turn something


def test_the_wrench_turns_with_the_cable():
    """Force and torque about the gripper turn as the cable does: the torque of the turned
    force at the turned lever is the turned torque (a rotation keeps the cross product)."""
    rng = np.random.default_rng(1)
    r, F = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    theta = rng.uniform(-3, 3, 5)
    R = _yaw(theta)
    y = np.concatenate([F, np.cross(r, F)], axis=1)
    X = torch.zeros(5, 3, dtype=torch.float64)
    _, got = YawAugment(180.0, 0).rotate(X, torch.as_tensor(y), torch.tensor(theta))
    want = np.concatenate([_turn(R, F), np.cross(_turn(R, r), _turn(R, F))], axis=1)
    np.testing.assert_allclose(got.numpy(), want, atol=1e-12)


def test_rotation_keeps_norms_and_heights_and_undoes_itself():
    rng = np.random.default_rng(2)
    X = torch.as_tensor(rng.normal(size=(4, 6, 3, 3)))
    y = torch.as_tensor(rng.normal(size=(4, 6)))
    aug = YawAugment(90.0, 0)
    theta = torch.as_tensor(rng.uniform(-1, 1, 4))
    Xr, yr = aug.rotate(X, y, theta)
    back, yb = aug.rotate(Xr, yr, -theta)
    torch.testing.assert_close(back, X)
    torch.testing.assert_close(yb, y)
    torch.testing.assert_close(Xr[:, [2, 5]], X[:, [2, 5]])  # z components stay
    torch.testing.assert_close(Xr[:, :2].norm(dim=1), X[:, :2].norm(dim=1))
    assert not torch.equal(X, Xr)


def test_angles_are_seeded_and_within_the_range():
    X = torch.zeros(2000, 3, dtype=torch.float64)
    X[:, 0] = 1.0  # a unit vector along x: its turned heading is the drawn angle
    y = torch.zeros(2000, 6, dtype=torch.float64)
    aug = YawAugment(30.0, 0)
    a, _ = aug(X, y, torch.Generator().manual_seed(5))
    b, _ = aug(X, y, torch.Generator().manual_seed(5))
    torch.testing.assert_close(a, b)
    heading = torch.atan2(a[:, 1], a[:, 0])
    assert heading.abs().max() <= math.radians(30) + 1e-12
    assert heading.min() < -math.radians(25) and heading.max() > math.radians(25)
    c, _ = aug(X, y, torch.Generator().manual_seed(6))
    assert not torch.equal(a, c)


@pytest.mark.parametrize("deg", [0, -1, 180.5, math.nan, math.inf, True, "90"])
def test_bad_angles_are_refused(deg):
    with pytest.raises(ConfigError, match="max_deg"):
        YawAugment(deg, 0)


def test_bad_layouts_are_refused():
    with pytest.raises(ConfigError, match="vector_axis"):
        YawAugment(10.0, -1)
    with pytest.raises(DataError, match="multiple of 3"):
        YawAugment(10.0, 0).check((4, 3))
    with pytest.raises(DataError, match="out of range"):
        vector_pairs((6,), 1)
    ix, iy = vector_pairs((2, 6), 1)
    assert ix.tolist() == [0, 3, 6, 9] and iy.tolist() == [1, 4, 7, 10]


def test_trainer_augments_training_batches_only():
    rng = np.random.default_rng(0)
    X, Xv = rng.normal(size=(96, 6)), rng.normal(size=(32, 6))
    y, yv = X.copy(), Xv.copy()  # y = X: equivariant, so augmentation keeps it learnable
    calls = []

    def aug(xb, yb, gen):
        calls.append(len(xb))
        return YawAugment(180.0, 0)(xb, yb, gen)

    cfg = TrainConfig(max_epochs=3, batch_size=32, lr=0.01, patience=5, progress=False)
    res = train(lambda: torch.nn.Linear(6, 6), X, y, Xv, yv, cfg, augment=aug)
    assert calls == [32, 32, 32] * 3  # every training batch, never the validation set
    again = train(lambda: torch.nn.Linear(6, 6), X, y, Xv, yv, cfg, augment=YawAugment(180.0, 0))
    plain = train(lambda: torch.nn.Linear(6, 6), X, y, Xv, yv, cfg)
    assert res.history == again.history  # seeded: the same angles again
    assert res.history != plain.history


def test_networks_take_it_and_linear_models_refuse_it():
    rng = np.random.default_rng(0)
    X = rng.normal(size=(64, 12))
    y = np.concatenate([X[:, :3], X[:, 3:6]], axis=1)
    mlp = M.make("mlp", hidden=[8], max_epochs=2, progress=False)
    assert mlp.fit(X, y, augment=YawAugment(45.0, 0)) is mlp and mlp.input_shape_ == (12,)
    plsr = M.make("plsr", n_components=2)
    with pytest.raises(ConfigError, match="mini-batches"):
        plsr.fit(X, y, augment=YawAugment(45.0, 0))
    assert not hasattr(plsr, "input_shape_")  # a refused fit leaves no state
    with pytest.raises(ConfigError, match="callable"):
        M.make("mlp").fit(X, y, augment=45.0)
    fresh = M.make("mlp", max_epochs=1, progress=False)
    with pytest.raises(DataError, match="multiple of 3"):
        fresh.fit(X[:, :10], y, augment=YawAugment(45.0, 0))
    assert not hasattr(fresh, "input_shape_")

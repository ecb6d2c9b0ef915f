"""Tiny synthetic data sets and tiny models, shared by the model tests."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablefx.models as M

N_TRAIN, N_TEST = 240, 80

# Small enough that every network trains in a few seconds on 2 cores.
FAST = dict(max_epochs=40, patience=8, batch_size=32, lr=3e-3, progress=False, device="cpu")
TINY: dict[str, dict] = {
    "rigid": {},
    "plsr": {"n_components": 6},
    "mlp": {"hidden": (32, 32, 32, 32, 16), **FAST},
    "cnn": {"channels": (8, 8, 8, 8, 8, 8), **FAST},
    "bilstm": {"hidden_size": 16, "num_layers": 1, "head": 16, **FAST},
    "rcen": {"channels": 8, "n_blocks": 4, "fc": 32, **FAST},
}
SHAPES: dict[str, tuple[int, ...]] = {
    "rigid": (3, 3),
    "plsr": (54,),
    "mlp": (54,),
    "cnn": (6, 3, 3),
    "bilstm": (9, 6),
    "rcen": (6, 3, 3),
}


def cable_like(shape: tuple[int, ...], n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Features on a 3-d manifold (like a cable's few degrees of freedom) and a smooth
    nonlinear wrench of the latent state, N and N·m scale."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(-1.5, 1.5, size=(n, 3))
    d = int(np.prod(shape))
    P = np.random.default_rng(99).normal(size=(3, d))
    X = np.tanh(z @ P) + 0.01 * rng.normal(size=(n, d))
    F = np.stack([8 * np.sin(z[:, 0]), 4 * z[:, 1] ** 2, -15 + 3 * np.cos(z[:, 2])], axis=1)
    T = np.stack([0.8 * np.tanh(z[:, 1]), 0.5 * z[:, 0] * z[:, 2], 0.3 * np.sin(z[:, 2])], 1)
    return X.reshape((n, *shape)), np.concatenate([F, T], axis=1)


def rigid_data(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Clamp orientations and the gravity wrench of 1.5 kg at c = (0.1, 0.02, 0.3) m."""
    R = Rotation.random(n, random_state=seed).as_matrix()
    g = np.array([0.0, 0.0, -9.80665])
    F = np.tile(1.5 * g, (n, 1))
    T = np.cross(R @ np.array([0.1, 0.02, 0.3]), 1.5 * g)
    noise = 0.05 * np.random.default_rng(seed).normal(size=(n, 6))
    return R, np.concatenate([F, T], axis=1) + noise


def dataset(name: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    return rigid_data(n, seed) if name == "rigid" else cable_like(SHAPES[name], n, seed)


@contextlib.contextmanager
def one_torch_thread():
    """Tiny nets train several times faster on one thread, far more so on a loaded CI box
    (two OpenMP threads on two busy cores spin against each other)."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


@pytest.fixture(autouse=True)
def _one_torch_thread():
    with one_torch_thread():
        yield


@pytest.fixture(scope="session")
def splits() -> dict[str, tuple[np.ndarray, ...]]:
    """Per model: X_train, y_train, X_test, y_test."""
    out = {}
    for name in M.available():
        X, y = dataset(name, N_TRAIN, seed=1)
        Xt, yt = dataset(name, N_TEST, seed=2)
        out[name] = (X, y, Xt, yt)
    return out


@pytest.fixture(scope="session")
def fitted(splits) -> dict:
    """Every registered model fitted once on its tiny data set (with a validation set)."""
    out = {}
    with one_torch_thread():
        for name in M.available():
            X, y, Xt, yt = splits[name]
            out[name] = M.make(name, **TINY[name]).fit(X[:180], y[:180], X[180:], y[180:])
    return out

"""Every registered model learns, predicts, and fails clearly on bad input."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.exceptions import NotFittedError

import cablefx.models as M
from cablefx.config.errors import ConfigError, DataError

from .conftest import FAST, SHAPES, TINY, cable_like


def _mse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.mean((a - b) ** 2))


@pytest.mark.parametrize("name", M.available())
def test_beats_the_mean(name, fitted, splits):
    X, y, Xt, yt = splits[name]
    pred = fitted[name].predict(Xt)
    assert pred.shape == (len(Xt), 6) and pred.dtype == np.float64
    assert _mse(pred, yt) < 0.5 * _mse(np.broadcast_to(y.mean(0), yt.shape), yt)


@pytest.mark.parametrize("name", M.available())
def test_save_load_identical(name, fitted, splits, tmp_path):
    model = fitted[name]
    Xt = splits[name][2]
    model.save(tmp_path / "m")
    assert sorted(p.name for p in (tmp_path / "m").iterdir()) == [
        "config.json",
        "weights.safetensors",
    ]
    loaded = M.load(tmp_path / "m")
    assert type(loaded) is type(model)
    assert loaded.get_params() == model.get_params()
    np.testing.assert_array_equal(loaded.predict(Xt), model.predict(Xt))


@pytest.mark.parametrize("name", M.available())
def test_predict_before_fit(name, splits):
    with pytest.raises(NotFittedError, match="not fitted"):
        M.make(name).predict(splits[name][2])


@pytest.mark.parametrize("name", M.available())
def test_bad_inputs(name, fitted, splits):
    model, Xt = fitted[name], splits[name][2]
    with pytest.raises(DataError, match="shape"):
        model.predict(Xt[..., :-1])
    with pytest.raises(DataError, match="sample axis"):
        model.predict(np.zeros(5))
    bad = Xt.copy()
    bad.flat[5] = np.nan
    with pytest.raises(DataError, match="NaN"):
        model.predict(bad)
    with pytest.raises(DataError, match="numeric"):
        model.predict([["a"]])


def test_fit_rejects_bad_targets(splits):
    X, y = splits["mlp"][:2]
    model = M.make("mlp", **TINY["mlp"])
    with pytest.raises(DataError, match=r"\(240, 6\)"):
        model.fit(X, y[:, :3])
    with pytest.raises(DataError, match="both"):
        model.fit(X, y, X_val=X)
    y_nan = y.copy()
    y_nan[3, 2] = np.inf
    with pytest.raises(DataError, match="NaN or inf"):
        model.fit(X, y_nan)


def test_map_models_need_channels_first_maps():
    X, y = cable_like((54,), 40)
    for name in ("cnn", "rcen"):
        with pytest.raises(DataError, match=r"\(N, C, H, W\)"):
            M.make(name, **TINY[name]).fit(X, y)


def test_bilstm_accepts_flat_input_with_seq_shape(splits):
    X, y, Xt, _ = splits["bilstm"]
    params = {**TINY["bilstm"], "max_epochs": 2, "seq_shape": (9, 6)}
    model = M.make("bilstm", **params).fit(X.reshape(len(X), -1), y)
    np.testing.assert_array_equal(model.predict(Xt.reshape(len(Xt), -1)), model.predict(Xt))
    with pytest.raises(DataError, match="bilstm takes sequences"):
        M.make("bilstm").fit(X.reshape(len(X), -1), y)


def test_same_seed_same_model(splits):
    X, y, Xt, _ = splits["rcen"]
    params = {**TINY["rcen"], "max_epochs": 3}
    a = M.make("rcen", **params).fit(X, y).predict(Xt)
    b = M.make("rcen", **params).fit(X, y).predict(Xt)
    c = M.make("rcen", **{**params, "seed": 1}).fit(X, y).predict(Xt)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_history_early_stopping_and_best_of_n(splits):
    X, y = splits["mlp"][:2]
    params = {**TINY["mlp"], "hidden": (8, 8, 8, 8, 8), "max_epochs": 200, "patience": 3}
    model = M.make("mlp", **params, n_runs=2).fit(X, y)
    assert len(model.runs_) == 2 and [r["seed"] for r in model.runs_] == [0, 1]
    best = min(model.runs_, key=lambda r: r["best_val_loss"])
    assert model.best_val_loss_ == best["best_val_loss"]
    assert model.history_ is best["history"]
    h = model.history_
    assert len(h["train_loss"]) == len(h["val_loss"]) < 200  # stopped early
    assert model.best_val_loss_ == min(h["val_loss"])
    # The kept checkpoint is the best epoch's, not the last one's.
    assert len(h["val_loss"]) - 1 - int(np.argmin(h["val_loss"])) == 3


def test_output_scaling_and_normalization(fitted, splits):
    model = fitted["rcen"]
    y = splits["rcen"][1][:180]
    a = np.linalg.norm(y[:, :3], axis=1).sum() / np.linalg.norm(y[:, 3:], axis=1).sum()
    assert model.a_ == pytest.approx(a)
    assert model.x_mean_.shape == model.x_std_.shape == SHAPES["rcen"]
    assert np.all(model.x_std_ > 0)


def test_constant_features_do_not_break_standardization():
    X, y = cable_like((6, 3, 3), 64)
    X[:, :, 0, 0] = 0.0  # zero padding of a feature map
    model = M.make("cnn", **{**TINY["cnn"], "max_epochs": 2}).fit(X, y)
    assert np.all(np.isfinite(model.predict(X)))


def test_sample_weight_is_used(splits):
    X, y = splits["mlp"][:2]
    w = np.ones(len(X))
    params = {**TINY["mlp"], "max_epochs": 2}
    a = M.make("mlp", **params).fit(X, y, sample_weight=w).predict(X)
    w[::2] = 0.0
    b = M.make("mlp", **params).fit(X, y, sample_weight=w).predict(X)
    assert not np.array_equal(a, b)
    with pytest.raises(DataError, match="sample_weight"):
        M.make("mlp", **params).fit(X, y, sample_weight=-w)


def test_rigid_recovers_mass_and_centre_of_gravity(fitted, splits):
    model = fitted["rigid"]
    assert model.mass_ == pytest.approx(1.5, abs=0.01)
    np.testing.assert_allclose(model.com_, [0.1, 0.02, 0.3], atol=0.005)
    R = splits["rigid"][2]
    np.testing.assert_array_equal(model.predict(R.reshape(-1, 9)), model.predict(R))
    with pytest.raises(DataError, match="rotation"):
        model.predict(2 * R)


def test_plsr_matches_sklearn(fitted, splits):
    from sklearn.cross_decomposition import PLSRegression

    X, y, Xt, _ = splits["plsr"]
    ref = PLSRegression(n_components=6).fit(X[:180], y[:180])
    np.testing.assert_allclose(fitted["plsr"].predict(Xt), ref.predict(Xt), rtol=1e-12)
    assert M.make("plsr", n_components=500).fit(X, y).n_components_ == 54


def test_rcen_has_eleven_parameter_layers(fitted):
    assert fitted["rcen"].n_parameter_layers_ == 11
    assert fitted["mlp"].n_parameter_layers_ == 6
    assert fitted["cnn"].n_parameter_layers_ == 7  # 6 conv + the output layer


def test_bad_training_settings_are_config_errors(splits):
    X, y = splits["mlp"][:2]
    with pytest.raises(ConfigError, match="patience"):
        M.make("mlp", **{**FAST, "patience": 0}).fit(X, y)
    with pytest.raises(ConfigError, match="CUDA"):
        M.make("mlp", **{**FAST, "device": "cuda:7"}).fit(X, y) if not _cuda() else _skip()


def _cuda() -> bool:
    import torch

    return torch.cuda.is_available()


def _skip():
    pytest.skip("CUDA present")


def test_channel_standardization_keeps_padding_and_round_trips(tmp_path):
    X, y = cable_like((6, 3, 3), 96)
    X[:, :, 0, 0] = 0.0  # zero padding of a feature map
    params = {**TINY["rcen"], "max_epochs": 3, "standardize": "channel", "dropout": 0.2}
    model = M.make("rcen", **params).fit(X, y, X, y)  # statistics over all of X
    mask = np.ones((3, 3), bool)
    mask[0, 0] = False
    live = X[:, 1][:, mask]
    assert model.x_mean_[1, 2, 2] == pytest.approx(live.mean())
    assert model.x_std_[1, 2, 2] == pytest.approx(live.std())
    assert model.x_mean_[1, 0, 0] == 0.0 and model.x_std_[1, 0, 0] == 1.0
    back = M.load(model.save(tmp_path / "m"))
    np.testing.assert_array_equal(back.predict(X), model.predict(X))  # dropout off in eval
    with pytest.raises(ConfigError, match="standardize"):
        M.make("rcen", **{**params, "standardize": "global"}).fit(X, y)

"""The contract every registered model meets, as scikit-learn's ``check_estimator`` does.

>>> from cablefx.models.checks import check_model
>>> check_model(MyModel(), X, y, bad_params={"alpha": -1.0})          # doctest: +SKIP

``check_model`` raises ``AssertionError`` naming the first check a model fails. The test suite
runs it on every registered model (tests/models/test_conformance.py), a user's included.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from cablefx.config.errors import ConfigError, DataError

from .base import N_OUTPUTS, CableEffectModel
from .registry import available, make, model_class


def _fail(check: str, model: Any, why: str) -> None:
    raise AssertionError(f"{type(model).__name__} ({model.name!r}) fails {check}: {why}")


def _same_params(a: Mapping[str, Any], b: Mapping[str, Any]) -> bool:
    if set(a) != set(b):
        return False
    return all(np.array_equal(np.asarray(a[k], object), np.asarray(b[k], object)) for k in a)


def check_registered(model: CableEffectModel) -> None:
    """A ``CableEffectModel`` whose ``name`` gives back its class, buildable with defaults."""
    if not isinstance(model, CableEffectModel):
        _fail("check_registered", model, "not a CableEffectModel subclass")
    if model.name not in available() or model_class(model.name) is not type(model):
        _fail("check_registered", model, f"{model.name!r} is not registered to this class")
    type(model)()  # loading rebuilds the defaults to learn the parameters' types


def check_params(model: CableEffectModel) -> None:
    """``__init__`` only stores its keywords; get/set_params, clone and ``make`` round-trip."""
    params = model.get_params()
    learned = [k for k in vars(model) if k.endswith("_") and not k.startswith("_")]
    if learned:
        _fail("check_params", model, f"__init__ sets learned state {learned}")
    if not _same_params(clone(model).get_params(), params):
        _fail("check_params", model, "clone changes the hyperparameters")
    if not _same_params(make(model.name, **params).get_params(), params):
        _fail("check_params", model, "make(name, **get_params()) changes them")
    other = clone(model)
    if other.set_params(**params) is not other:
        _fail("check_params", model, "set_params does not return self")


def check_unfitted(model: CableEffectModel, X: np.ndarray) -> None:
    """``predict`` and ``save`` before ``fit`` raise ``NotFittedError``, naming the model."""
    with tempfile.TemporaryDirectory(prefix="cablefx-check-") as tmp:
        for what, call in (("predict", lambda m: m.predict(X)), ("save", lambda m: m.save(tmp))):
            try:
                call(clone(model))
            except NotFittedError:
                continue
            _fail("check_unfitted", model, f"{what} before fit did not raise NotFittedError")


def check_fit_predict(model: CableEffectModel, X: np.ndarray, y: np.ndarray, *val) -> Any:
    """``fit`` returns self, adds only ``_``-ending (or private) state, keeps the params;
    ``predict`` gives finite float64 (N, 6); a wrong sample shape or NaN is a DataError."""
    m = clone(model)
    before, params = set(vars(m)), m.get_params()
    if m.fit(X, y, *val) is not m:
        _fail("check_fit_predict", model, "fit does not return self")
    added = [k for k in set(vars(m)) - before if not (k.endswith("_") or k.startswith("_"))]
    if added:
        _fail("check_fit_predict", model, f"fit sets public attributes without '_': {added}")
    if not _same_params(m.get_params(), params):
        _fail("check_fit_predict", model, "fit changed the hyperparameters")
    pred = m.predict(X)
    if pred.shape != (X.shape[0], N_OUTPUTS) or pred.dtype != np.float64:
        _fail("check_fit_predict", model, f"predict gives {pred.shape} {pred.dtype}")
    if not np.all(np.isfinite(pred)):
        _fail("check_fit_predict", model, "predict gives NaN or inf")
    wider = np.concatenate([X, X[:, :1]], axis=1)
    nan = X.astype(np.float64).copy()
    nan.reshape(-1)[0] = np.nan
    for what, bad in (("a wrong sample shape", wider), ("NaN", nan)):
        try:
            m.predict(bad)
        except DataError:
            continue
        _fail("check_fit_predict", model, f"predict on {what} did not raise DataError")
    return m


def check_deterministic(model: CableEffectModel, fitted: Any, X, y, *val) -> None:
    """A second fit with the same hyperparameters (seed included) predicts the same."""
    again = clone(model).fit(X, y, *val)
    if not np.array_equal(again.predict(X), fitted.predict(X)):
        _fail("check_deterministic", model, "two fits with the same seed differ")


def check_save_load(model: CableEffectModel, fitted: Any, X: np.ndarray) -> None:
    """``load(save(m))`` is the same class with the same params and identical predictions."""
    from .persistence import load_model

    with tempfile.TemporaryDirectory(prefix="cablefx-check-") as tmp:
        back = load_model(fitted.save(tmp))
    if type(back) is not type(fitted) or not _same_params(back.get_params(), fitted.get_params()):
        _fail("check_save_load", model, "the loaded model has another class or other params")
    if not np.array_equal(back.predict(X), fitted.predict(X)):
        _fail("check_save_load", model, "the loaded model predicts differently")


def check_bad_params(model: CableEffectModel, X, y, bad_params: Mapping[str, Any]) -> None:
    """Each bad hyperparameter is a ConfigError, from ``make`` or at the latest from ``fit``."""
    for key, value in bad_params.items():
        try:
            make(model.name, **{**model.get_params(), key: value}).fit(X, y)
        except ConfigError:
            continue
        _fail("check_bad_params", model, f"{key}={value!r} was accepted")


def check_model(
    model: CableEffectModel,
    X: Any,
    y: Any,
    X_val: Any = None,
    y_val: Any = None,
    bad_params: Mapping[str, Any] | None = None,
) -> None:
    """Run every check on an unfitted ``model`` with a small data set.

    Parameters
    ----------
    model : CableEffectModel
        Unfitted, of a registered class, with cheap hyperparameters (a few epochs).
    X : array_like, shape (N, ...)
        Features of the shape the model takes.
    y : array_like, shape (N, 6)
        Wrench, N and N·m.
    X_val, y_val : array_like, optional
        Validation set, passed to ``fit``.
    bad_params : mapping, optional
        Hyperparameter → a value the model must refuse with ``ConfigError``.

    Raises
    ------
    AssertionError
        Naming the model and the failed check.
    """
    X, y = np.asarray(X, dtype=np.float64), np.asarray(y, dtype=np.float64)
    val = () if X_val is None else (X_val, y_val)
    check_registered(model)
    check_params(model)
    check_unfitted(model, X)
    fitted = check_fit_predict(model, X, y, *val)
    check_deterministic(model, fitted, X, y, *val)
    check_save_load(model, fitted, X)
    check_bad_params(model, X, y, bad_params or {})


CHECKS: tuple[Callable[..., Any], ...] = (
    check_registered,
    check_params,
    check_unfitted,
    check_fit_predict,
    check_deterministic,
    check_save_load,
    check_bad_params,
)

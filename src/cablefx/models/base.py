"""The interface every cable effect model shares, and its input checks.

A model maps encoded cable features ``X`` (whatever the representation package made of
them; only the shape matters here) to the wrench ``y`` (N, 6) = [Fx, Fy, Fz, Tx, Ty, Tz]
in N and N·m that the cable exerts on the gripper clamp.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted

from cablefx.config.errors import CablefxError, ConfigError, DataError

N_OUTPUTS = 6


class ModelFormatError(ConfigError):
    """A saved model directory is malformed, incomplete or was tampered with."""


class ExportError(CablefxError, RuntimeError):
    """An exported model does not reproduce the model it was exported from."""


def as_features(X: Any, what: str = "X") -> np.ndarray:
    """``X`` as a finite float64 array with a sample axis first.

    Parameters
    ----------
    X : array_like, shape (N, ...)
        Encoded features, any number of trailing axes.
    what : str
        Name used in error messages.

    Returns
    -------
    numpy.ndarray, shape (N, ...), float64

    Raises
    ------
    DataError
        ``X`` is not numeric, has no sample axis, is empty or contains NaN/inf.
    """
    try:
        arr = np.asarray(X, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{what} must be a numeric array: {exc}") from exc
    if arr.ndim < 2:
        raise DataError(
            f"{what} must have a sample axis first, shape (N, ...); got shape {arr.shape}"
            " (wrap a single sample as X[None])"
        )
    if arr.shape[0] == 0:
        raise DataError(f"{what} has no samples (shape {arr.shape})")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr).reshape(arr.shape[0], -1).all(axis=1)))
        raise DataError(
            f"{what} contains NaN or inf in {bad} of {arr.shape[0]} samples; fill missing"
            " feature points (Eq. 4) before predicting"
        )
    return arr


def as_wrench(y: Any, n_samples: int, what: str = "y") -> np.ndarray:
    """``y`` as a finite float64 (N, 6) array matching ``n_samples``.

    Parameters
    ----------
    y : array_like, shape (N, 6)
        Wrench [Fx, Fy, Fz, Tx, Ty, Tz], N and N·m.
    n_samples : int
        The number of samples in the matching ``X``.
    what : str
        Name used in error messages.

    Returns
    -------
    numpy.ndarray, shape (N, 6), float64
    """
    arr = as_features(y, what)
    if arr.shape != (n_samples, N_OUTPUTS):
        raise DataError(
            f"{what} must have shape ({n_samples}, {N_OUTPUTS}) = (samples of X,"
            f" [Fx, Fy, Fz, Tx, Ty, Tz]); got {arr.shape}"
        )
    return arr


class CableEffectModel(RegressorMixin, BaseEstimator):
    """Base of every registered model: scikit-learn style, fitted state ends in ``_``.

    Subclasses set ``name`` (the registry key), take all hyperparameters as keyword
    arguments of ``__init__`` and implement ``_fit``, ``_predict``, ``_check_input_shape``
    and the persistence hooks ``_state_meta``, ``_state_tensors``, ``_load_state``. The
    contract they must meet is ``cablefx.models.checks.check_model`` (docs/models.md, "How to
    add a model").

    Attributes
    ----------
    name : str
        Registry key (class attribute).
    saved_state_keys : frozenset of str
        The top-level ``config.json`` keys that ``_state_meta`` adds (class attribute);
        loading refuses any other key.
    """

    name: ClassVar[str] = ""
    saved_state_keys: ClassVar[frozenset[str]] = frozenset()
    #: Whether ``fit`` takes ``augment=`` (models trained by mini-batches; their ``_fit`` then
    #: accepts an ``augment`` keyword).
    supports_augment: ClassVar[bool] = False

    def fit(
        self,
        X: Any,
        y: Any,
        X_val: Any = None,
        y_val: Any = None,
        sample_weight: Any = None,
        *,
        augment: Any = None,
    ) -> CableEffectModel:
        """Fit the model.

        Parameters
        ----------
        X : array_like, shape (N, ...)
            Encoded training features; the trailing shape each model accepts is in its
            class docstring.
        y : array_like, shape (N, 6)
            Training wrench [Fx, Fy, Fz, Tx, Ty, Tz], N and N·m.
        X_val, y_val : array_like, optional
            Validation set, same trailing shapes; used for early stopping by the networks
            (they split 20 % off ``X`` when it is missing) and ignored by linear models.
        sample_weight : array_like, shape (N,), optional
            Non-negative per-sample weights.
        augment : callable, optional
            A per-mini-batch augmentation of the training samples,
            ``augment(X_batch, y_batch, generator) -> (X_batch, y_batch)`` on torch tensors
            (e.g. :class:`~cablefx.models.augment.YawAugment`), for the models trained by
            mini-batches (``supports_augment``); the others refuse it.

        Returns
        -------
        self
        """
        if augment is not None and not type(self).supports_augment:
            raise ConfigError(
                f"model {self.name!r} is not trained by mini-batches, so it cannot take a "
                "per-batch augmentation (augment=); the networks can (mlp, cnn, bilstm, rcen)"
            )
        if augment is not None and not callable(augment):
            raise ConfigError(f"augment must be callable, got {type(augment).__name__}")
        X = as_features(X, "X")
        y = as_wrench(y, X.shape[0], "y")
        X = self._check_input_shape(X, fitting=True)
        if (X_val is None) != (y_val is None):
            raise DataError("give both X_val and y_val, or neither")
        if X_val is not None:
            X_val = self._check_input_shape(as_features(X_val, "X_val"), fitting=True)
            y_val = as_wrench(y_val, X_val.shape[0], "y_val")
            if X_val.shape[1:] != X.shape[1:]:
                raise DataError(
                    f"X_val sample shape {X_val.shape[1:]} differs from X's {X.shape[1:]}"
                )
        if sample_weight is not None:
            sample_weight = np.asarray(sample_weight, dtype=np.float64)
            if sample_weight.shape != (X.shape[0],) or np.any(~np.isfinite(sample_weight)):
                raise DataError(f"sample_weight must be finite with shape ({X.shape[0]},)")
            if np.any(sample_weight < 0) or sample_weight.sum() <= 0:
                raise DataError("sample_weight must be non-negative and not all zero")
        if augment is None:
            self._fit(X, y, X_val, y_val, sample_weight)
        else:
            if hasattr(augment, "check"):
                augment.check(tuple(X.shape[1:]))
            self._fit(X, y, X_val, y_val, sample_weight, augment=augment)
        self.input_shape_ = tuple(int(s) for s in X.shape[1:])
        return self

    def predict(self, X: Any) -> np.ndarray:
        """Predict the cable wrench.

        Parameters
        ----------
        X : array_like, shape (N, ...)
            Encoded features with the trailing shape seen in ``fit``.

        Returns
        -------
        numpy.ndarray, shape (N, 6), float64
            [Fx, Fy, Fz, Tx, Ty, Tz] in N and N·m.

        Raises
        ------
        sklearn.exceptions.NotFittedError
            The model was not fitted (or loaded).
        DataError
            Wrong shape or non-finite values.
        """
        check_is_fitted(self, "input_shape_")
        X = self._check_input_shape(as_features(X, "X"), fitting=False)
        if X.shape[1:] != self.input_shape_:
            raise DataError(
                f"{self.name} was fitted on samples of shape {self.input_shape_};"
                f" got X of shape {X.shape}"
            )
        return self._predict(X)

    def save(self, directory: str | Path) -> Path:
        """Write ``config.json`` and ``weights.safetensors`` into ``directory``.

        Parameters
        ----------
        directory : str or Path
            Created if missing; existing files of the same names are replaced.

        Returns
        -------
        Path
            The directory.
        """
        from .persistence import save_model

        return save_model(self, directory)

    # Hooks for subclasses.
    def _check_input_shape(self, X: np.ndarray, fitting: bool) -> np.ndarray:
        raise NotImplementedError

    def _fit(self, X, y, X_val, y_val, sample_weight) -> None:
        raise NotImplementedError

    def _predict(self, X: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _state_meta(self) -> dict[str, Any]:
        """JSON-serialisable fitted state besides the tensors (e.g. normalization)."""
        return {}

    def _state_tensors(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    def _load_state(self, input_shape: tuple[int, ...], meta: dict, tensors: dict) -> None:
        """Restore fitted state; must validate ``meta`` and ``tensors`` fully."""
        raise NotImplementedError

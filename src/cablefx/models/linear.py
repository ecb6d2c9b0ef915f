"""The two linear baselines: the rigid payload a UR user sets today, and PLSR.

Both are affine maps of the (flattened) input, ``y = X_flat @ W + b``, which is what their
ONNX export and their saved state hold.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError

from .base import CableEffectModel, ModelFormatError

STANDARD_GRAVITY = (0.0, 0.0, -9.80665)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _expect(tensors: dict, name: str, shape: tuple[int, ...]) -> np.ndarray:
    if name not in tensors:
        raise ModelFormatError(f"weights file lacks tensor {name!r}")
    arr = np.asarray(tensors[name], dtype=np.float64)
    if arr.shape != shape:
        raise ModelFormatError(f"tensor {name!r} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)):
        raise ModelFormatError(f"tensor {name!r} holds non-finite values")
    return arr


class _AffineModel(CableEffectModel):
    """What the two linear models share: their size is what their saved state holds."""

    @property
    def n_parameters_(self) -> int:
        """Values in the fitted state (the saved tensors); AttributeError before ``fit``."""
        return int(sum(np.size(v) for v in self._state_tensors().values()))


class RigidPayloadModel(_AffineModel):
    """The cable treated as a rigid payload: effective mass m and centre of gravity c.

    ``X`` is the clamp's orientation R in the world frame, shape (N, 3, 3) or flattened
    row-major (N, 9). The prediction is the static gravity wrench in the world frame::

        F = m g,    T = (R c) × (m g)

    Both are linear in (m, m·c), so the fit is an ordinary least-squares problem (the force
    rows fix m, the torque rows fix m·c). Velocities, shape and dynamics are ignored: this
    is the baseline the learned models must beat.

    Parameters
    ----------
    gravity : sequence of 3 float
        Gravitational acceleration in the world frame, m/s².
    check_rotation : bool
        Reject inputs that are not rotation matrices (‖RᵀR − I‖ > 1e-3).

    Attributes
    ----------
    mass_ : float
        Effective mass, kg.
    com_ : ndarray, shape (3,)
        Centre of gravity in the clamp frame, m (NaN when the fitted mass is ~0).
    first_moment_ : ndarray, shape (3,)
        m·c, kg·m (what the prediction uses; defined even when m ≈ 0).
    """

    name = "rigid"

    def __init__(
        self, gravity: Sequence[float] = STANDARD_GRAVITY, check_rotation: bool = True
    ) -> None:
        self.gravity = gravity
        self.check_rotation = check_rotation

    def _g(self) -> np.ndarray:
        g = np.asarray(self.gravity, dtype=np.float64)
        if g.shape != (3,) or not np.all(np.isfinite(g)) or np.linalg.norm(g) == 0:
            raise ConfigError(f"gravity must be a finite non-zero 3-vector, got {self.gravity!r}")
        return g

    def _check_input_shape(self, X: np.ndarray, fitting: bool) -> np.ndarray:
        if X.shape[1:] == (9,):
            X = X.reshape(-1, 3, 3)
        if X.shape[1:] != (3, 3):
            raise DataError(
                f"rigid takes clamp rotation matrices, shape (N, 3, 3) or (N, 9); got {X.shape}"
            )
        if self.check_rotation:
            eye = np.eye(3)
            dev = np.abs(np.einsum("nji,njk->nik", X, X) - eye).max(axis=(1, 2))
            if np.any(dev > 1e-3):
                raise DataError(
                    f"rigid: {int(np.count_nonzero(dev > 1e-3))} samples of X are not rotation"
                    " matrices (RᵀR ≠ I); pass the clamp orientation, or check_rotation=False"
                )
        return X

    def _torque_design(self, R: np.ndarray) -> np.ndarray:
        # T = (R p) × g = -[g]× R p with p = m c: one 3×3 block per sample.
        return -np.einsum("ij,njk->nik", _skew(self._g()), R)

    def _fit(self, X, y, X_val, y_val, sample_weight) -> None:
        g = self._g()
        w = np.ones(X.shape[0]) if sample_weight is None else sample_weight
        self.mass_ = float(np.sum(w * (y[:, :3] @ g)) / (np.sum(w) * (g @ g)))
        A = self._torque_design(X)
        sw = np.sqrt(w)[:, None, None]
        p, *_ = np.linalg.lstsq(
            (A * sw).reshape(-1, 3), (y[:, 3:, None] * sw).reshape(-1), rcond=None
        )
        self._set_moment(p)

    def _set_moment(self, p: np.ndarray) -> None:
        self.first_moment_ = np.asarray(p, dtype=np.float64)
        if abs(self.mass_) > 1e-9:
            self.com_ = self.first_moment_ / self.mass_
        else:
            self.com_ = np.full(3, np.nan)

    def affine(self) -> tuple[np.ndarray, np.ndarray]:
        """The prediction as ``y = R.reshape(N, 9) @ W + b``: W (9, 6), b (6,)."""
        g = self._g()
        W = np.zeros((9, 6))
        # T_i = Σ_jk B[i, j] R[j, k] p[k] with B = -[g]×; R[j, k] is flat index 3j + k.
        B = -_skew(g)
        for j in range(3):
            for k in range(3):
                W[3 * j + k, 3:] = B[:, j] * self.first_moment_[k]
        b = np.concatenate([self.mass_ * g, np.zeros(3)])
        return W, b

    def _predict(self, X: np.ndarray) -> np.ndarray:
        F = np.broadcast_to(self.mass_ * self._g(), (X.shape[0], 3))
        T = self._torque_design(X) @ self.first_moment_
        return np.concatenate([F, T], axis=1)

    def _state_tensors(self) -> dict[str, np.ndarray]:
        return {"mass": np.array([self.mass_]), "first_moment": self.first_moment_}

    def _load_state(self, input_shape: tuple[int, ...], meta: dict, tensors: dict) -> None:
        if input_shape != (3, 3):
            raise ModelFormatError(f"rigid input_shape must be [3, 3], got {list(input_shape)}")
        self.mass_ = float(_expect(tensors, "mass", (1,))[0])
        self._set_moment(_expect(tensors, "first_moment", (3,)))


class PLSRModel(_AffineModel):
    """Partial least squares regression (scikit-learn), the preliminary study's model.

    Any input shape (N, ...) is flattened to (N, D). PLSR0 in the paper is this model on
    32 feature points, PLSR1 on the 10 configured ones: the choice is the representation's.

    Parameters
    ----------
    n_components : int
        Latent components; clipped to min(D, N − 1) at fit (the value used is
        ``n_components_``).
    scale : bool
        Scale each feature to unit variance (sklearn's ``scale``).
    max_iter, tol : int, float
        NIPALS iteration limits, as in sklearn.

    Attributes
    ----------
    n_components_ : int
    coef_ : ndarray, shape (6, D)
        Maps centred inputs to outputs (sklearn's ``coef_``).
    intercept_ : ndarray, shape (6,)
    x_mean_ : ndarray, shape (D,)
    """

    name = "plsr"
    saved_state_keys = frozenset({"n_components_"})

    def __init__(
        self, n_components: int = 10, scale: bool = True, max_iter: int = 500, tol: float = 1e-6
    ) -> None:
        self.n_components = n_components
        self.scale = scale
        self.max_iter = max_iter
        self.tol = tol

    def _check_input_shape(self, X: np.ndarray, fitting: bool) -> np.ndarray:
        return X

    def _fit(self, X, y, X_val, y_val, sample_weight) -> None:
        from sklearn.cross_decomposition import PLSRegression

        if not (isinstance(self.n_components, int | np.integer) and self.n_components >= 1):
            raise ConfigError(f"n_components must be a positive int, got {self.n_components!r}")
        if sample_weight is not None:
            raise ConfigError("plsr does not support sample_weight")
        Xf = X.reshape(X.shape[0], -1)
        self.n_components_ = int(min(self.n_components, Xf.shape[1], max(Xf.shape[0] - 1, 1)))
        pls = PLSRegression(
            n_components=self.n_components_, scale=self.scale, max_iter=self.max_iter, tol=self.tol
        ).fit(Xf, y)
        # Keep only the affine map: it is all that predict uses, and it saves without pickle.
        # C order, as loading gives them: BLAS rounds differently for other layouts, and a
        # loaded model must predict bit-identically.
        self.coef_ = np.ascontiguousarray(pls.coef_, dtype=np.float64)
        self.intercept_ = np.ascontiguousarray(pls.intercept_, dtype=np.float64)
        self.x_mean_ = np.ascontiguousarray(pls._x_mean, dtype=np.float64)

    def affine(self) -> tuple[np.ndarray, np.ndarray]:
        """The prediction as ``y = X.reshape(N, D) @ W + b``: W (D, 6), b (6,)."""
        return self.coef_.T, self.intercept_ - self.x_mean_ @ self.coef_.T

    def _predict(self, X: np.ndarray) -> np.ndarray:
        # sklearn's PLSRegression.predict, from the stored arrays.
        return (X.reshape(X.shape[0], -1) - self.x_mean_) @ self.coef_.T + self.intercept_

    def _state_meta(self) -> dict[str, Any]:
        return {"n_components_": self.n_components_}

    def _state_tensors(self) -> dict[str, np.ndarray]:
        return {"coef": self.coef_, "intercept": self.intercept_, "x_mean": self.x_mean_}

    def _load_state(self, input_shape: tuple[int, ...], meta: dict, tensors: dict) -> None:
        d = int(np.prod(input_shape))
        n = meta.get("n_components_")
        if not isinstance(n, int) or not 1 <= n <= d:
            raise ModelFormatError(f"plsr n_components_ must be an int in [1, {d}], got {n!r}")
        self.n_components_ = n
        self.coef_ = _expect(tensors, "coef", (6, d))
        self.intercept_ = _expect(tensors, "intercept", (6,))
        self.x_mean_ = _expect(tensors, "x_mean", (d,))

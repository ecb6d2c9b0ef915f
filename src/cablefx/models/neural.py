"""The four networks as scikit-learn style models: MLP, CNN, bi-LSTM and RCEN.

They share ``TorchModel``: input standardization and the output scaling ŷ = [F, a·T] with
a = Σ‖F‖/Σ‖T‖ from the training data (both carried inside the network, see
``architectures.WrenchNet``), the loss of Eq. 3 with weight ``k`` (default 1.0; the paper
does not give its value, and at 1.0 the cosine term is a small fraction of the MSE once
trained, matching the paper's remark that its loss approximates the MSE) and the shared
trainer. The architectures themselves are in ``architectures``.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from cablefx.config.errors import DataError
from cablefx.config.jsonio import to_jsonable

from .architectures import (
    BiLSTMNet,
    CNNNet,
    MLPNet,
    PhysicalWrench,
    RCENNet,
    WrenchNet,
    count_parameter_layers,
)
from .base import CableEffectModel, ModelFormatError
from .configuration import BiLSTMConfig, CNNConfig, MLPConfig, RCENConfig, TrainingConfig
from .metrics import wrench_scale_factor
from .trainer import resolve_device, train

PREDICT_CHUNK = 8192


def _floored_std(x: np.ndarray) -> np.ndarray:
    # Constant features (zero padding of a feature map) get σ = 1: they stay 0 after
    # centring instead of becoming 0/0.
    std = x.std(axis=0)
    tiny = std <= 1e-8 * max(float(std.max()), 1e-12)
    return np.where(tiny, 1.0, std)


def _channel_stats(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-channel mean and σ of (N, C, ...) maps, broadcast back to the sample shape.

    Cells that are constant over the training set (zero padding) keep mean 0 and σ 1, and
    are left out of their channel's statistics, so that padding stays exactly 0.
    """
    const = x.std(axis=0) <= 1e-12  # (C, ...)
    mean, std = np.zeros(x.shape[1:]), np.ones(x.shape[1:])
    for c in range(x.shape[1]):
        live = ~const[c]
        if live.any():
            v = x[:, c][:, live]
            mean[c][live], std[c][live] = v.mean(), max(float(v.std()), 1e-12)
    return mean, std


def _array(meta: dict, name: str, shape: tuple[int, ...], positive: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(meta[name], dtype=np.float64)
    except KeyError:
        raise ModelFormatError(f"config normalization lacks {name!r}") from None
    except (TypeError, ValueError) as exc:
        raise ModelFormatError(f"config normalization {name!r} is not numeric: {exc}") from exc
    if arr.shape != shape:
        raise ModelFormatError(f"normalization {name!r} has shape {arr.shape}, expected {shape}")
    if not np.all(np.isfinite(arr)) or (positive and np.any(arr <= 0)):
        raise ModelFormatError(f"normalization {name!r} must be finite{' and > 0' * positive}")
    return arr


def _hyperparameter_init(architecture: type) -> Callable[..., None]:
    """An ``__init__`` whose keywords are the fields of ``architecture`` then (keyword-only)
    of ``TrainingConfig``: scikit-learn reads the parameters from this signature, so each
    network declares its hyperparameters once, in its dataclass, instead of in a copied
    signature. The values are validated (ConfigError) and stored as given, as sklearn wants."""
    P = inspect.Parameter
    sig = inspect.Signature(
        [P("self", P.POSITIONAL_OR_KEYWORD)]
        + [P(n, P.POSITIONAL_OR_KEYWORD, default=d) for n, d in _defaults(architecture)]
        + [P(n, P.KEYWORD_ONLY, default=d) for n, d in _defaults(TrainingConfig)]
    )

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        bound = sig.bind(self, *args, **kwargs)
        bound.apply_defaults()
        values = {k: v for k, v in bound.arguments.items() if k != "self"}
        architecture(**{n: values[n] for n in architecture.names()})
        TrainingConfig(**{n: values[n] for n in TrainingConfig.names()})
        for name, value in values.items():
            setattr(self, name, value)

    __init__.__signature__ = sig  # type: ignore[attr-defined]
    return __init__


def _defaults(config: type) -> list[tuple[str, Any]]:
    return [(n, getattr(config, n)) for n in config.names()]


class TorchModel(CableEffectModel):
    """Common base of the networks; not registered itself.

    A subclass sets ``config_class`` (its architecture dataclass); its hyperparameters are
    then the fields of that dataclass and of ``configuration.TrainingConfig``, taken as
    keywords (architecture ones also positionally).

    Attributes
    ----------
    net_ : WrenchNet
        The trained network (raw features → scaled wrench).
    a_ : float
        Torque scale Σ‖F‖/Σ‖T‖ of the training data, 1/m.
    x_mean_, x_std_ : ndarray, shape input_shape_
    y_mean_, y_std_ : ndarray, shape (6,)
        Statistics of the scaled target [F, a·T].
    history_ : dict
        ``train_loss`` and ``val_loss`` per epoch of the kept run.
    runs_ : list of dict
        Per run: seed, best epoch, best validation loss, epochs, history.
    best_val_loss_ : float
    n_parameters_ : int
        Trainable parameters.
    """

    config_class: ClassVar[type | None] = None
    saved_state_keys: ClassVar[frozenset[str]] = frozenset({"a", "k", "normalization", "training"})
    supports_augment: ClassVar[bool] = True

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("config_class") is not None:
            cls.__init__ = _hyperparameter_init(cls.config_class)  # type: ignore[method-assign]

    def architecture_config(self):
        """The architecture hyperparameters as their validated dataclass (``config_class``)."""
        return self.config_class(**{n: getattr(self, n) for n in self.config_class.names()})

    def training_config(self) -> TrainingConfig:
        """The training hyperparameters as a validated ``TrainingConfig``."""
        return TrainingConfig(**{n: getattr(self, n) for n in TrainingConfig.names()})

    # Subclasses: the core network for one sample shape.
    def _build_core(self, input_shape: tuple[int, ...]) -> nn.Module:
        raise NotImplementedError

    def _build_net(self, input_shape: tuple[int, ...]) -> WrenchNet:
        return WrenchNet(
            self._build_core(input_shape),
            self.x_mean_,
            self.x_std_,
            self.y_mean_,
            self.y_std_,
            self.a_,
        )

    def _fit(self, X, y, X_val, y_val, sample_weight, augment=None) -> None:
        # Validated again here: set_params may have changed them since __init__.
        arch, training = self.architecture_config(), self.training_config()
        cfg = training.trainer_config()
        if X_val is None:
            n_val = int(round(training.val_fraction * X.shape[0]))
            if n_val < 1 or X.shape[0] - n_val < 2:
                raise DataError(f"{X.shape[0]} samples are too few to hold out a validation set")
            perm = np.random.default_rng(self.seed).permutation(X.shape[0])
            val, tr = perm[:n_val], perm[n_val:]
            X, X_val, y, y_val = X[tr], X[val], y[tr], y[val]
            if sample_weight is not None:
                sample_weight = sample_weight[tr]
        self.a_ = wrench_scale_factor(y)
        scale = np.array([1.0, 1.0, 1.0, self.a_, self.a_, self.a_])
        ys, yvs = y * scale, y_val * scale
        if getattr(arch, "standardize", "feature") == "channel" and X.ndim == 4:
            self.x_mean_, self.x_std_ = _channel_stats(X)
        else:
            self.x_mean_, self.x_std_ = X.mean(axis=0), _floored_std(X)
        self.y_mean_, self.y_std_ = ys.mean(axis=0), _floored_std(ys)
        shape = tuple(X.shape[1:])
        result = train(
            lambda: self._build_net(shape), X, ys, X_val, yvs, cfg, sample_weight, augment
        )
        self._set_net(result.net)
        self.history_ = result.history
        self.runs_ = result.runs
        self.best_val_loss_ = result.best_val_loss

    def _set_net(self, net: WrenchNet) -> None:
        self.net_ = net.eval()
        self._physical = PhysicalWrench(net).eval()
        self.n_parameters_ = int(sum(p.numel() for p in net.parameters() if p.requires_grad))
        self.n_parameter_layers_ = count_parameter_layers(net)

    def export_module(self) -> nn.Module:
        """The network as raw features (N, *input_shape_) → wrench (N, 6) in N and N·m."""
        return self._physical

    @torch.no_grad()
    def _predict(self, X: np.ndarray) -> np.ndarray:
        device = next(self.net_.parameters()).device
        out = []
        for i in range(0, X.shape[0], PREDICT_CHUNK):
            xb = torch.as_tensor(X[i : i + PREDICT_CHUNK], dtype=torch.float32, device=device)
            out.append(self._physical(xb).cpu().numpy())
        return np.concatenate(out).astype(np.float64)

    # Persistence.
    def _state_meta(self) -> dict[str, Any]:
        return to_jsonable(
            {
                "a": float(self.a_),
                "normalization": {
                    "x_mean": self.x_mean_.tolist(),
                    "x_std": self.x_std_.tolist(),
                    "y_mean": self.y_mean_.tolist(),
                    "y_std": self.y_std_.tolist(),
                },
                "best_val_loss": float(self.best_val_loss_),
                "history": {k: [float(x) for x in v] for k, v in self.history_.items()},
                "runs": [{k: v for k, v in r.items() if k != "history"} for r in self.runs_],
                "n_parameters": self.n_parameters_,
            }
        )

    def _state_tensors(self) -> dict[str, np.ndarray]:
        return {k: v.detach().cpu().numpy() for k, v in self.net_.state_dict().items()}

    def _load_state(self, input_shape: tuple[int, ...], meta: dict, tensors: dict) -> None:
        norm = meta.get("normalization")
        if not isinstance(norm, dict):
            raise ModelFormatError("config lacks the 'normalization' object")
        a = meta.get("a")
        if not isinstance(a, int | float) or not np.isfinite(a) or a <= 0:
            raise ModelFormatError(f"config 'a' must be a finite number > 0, got {a!r}")
        self.a_ = float(a)
        self.x_mean_ = _array(norm, "x_mean", input_shape)
        self.x_std_ = _array(norm, "x_std", input_shape, positive=True)
        self.y_mean_ = _array(norm, "y_mean", (6,))
        self.y_std_ = _array(norm, "y_std", (6,), positive=True)
        net = self._build_net(input_shape)
        expected = net.state_dict()
        if set(tensors) != set(expected):
            missing = sorted(set(expected) - set(tensors))
            extra = sorted(set(tensors) - set(expected))
            raise ModelFormatError(
                f"weights do not fit a {self.name} with these parameters:"
                f" missing {missing[:5]}, unexpected {extra[:5]}"
            )
        state = {}
        for key, ref in expected.items():
            arr = tensors[key]
            if ref.dim() == 0 and arr.shape == (1,):
                arr = arr.reshape(())  # safetensors stores 0-d tensors as (1,)
            if tuple(arr.shape) != tuple(ref.shape):
                raise ModelFormatError(
                    f"tensor {key!r} has shape {tuple(arr.shape)}, expected {tuple(ref.shape)}"
                )
            t = torch.from_numpy(np.ascontiguousarray(arr)).to(ref.dtype)
            if t.is_floating_point() and not bool(torch.isfinite(t).all()):
                raise ModelFormatError(f"tensor {key!r} holds non-finite values")
            state[key] = t
        net.load_state_dict(state, strict=True)
        self._set_net(net.to(resolve_device(self.device)))
        hist = meta.get("history", {"train_loss": [], "val_loss": []})
        if not isinstance(hist, dict) or not all(isinstance(v, list) for v in hist.values()):
            raise ModelFormatError("config 'history' must map names to lists of losses")
        self.history_ = hist
        runs = meta.get("runs", [])
        self.runs_ = runs if isinstance(runs, list) else []
        bvl = meta.get("best_val_loss")
        self.best_val_loss_ = float(bvl) if isinstance(bvl, int | float) else float("nan")


def _map_shape(name: str, X: np.ndarray) -> np.ndarray:
    if X.ndim != 4:
        raise DataError(
            f"{name} takes channels-first feature maps, shape (N, C, H, W); got {X.shape}"
        )
    return X


class MLPModel(TorchModel):
    """Multilayer perceptron, ``len(hidden) + 1`` layers (default 6); flat input (N, D).

    Any (N, ...) input is flattened. Hidden layers use ELU (and batch norm if asked).
    Hyperparameters: ``configuration.MLPConfig`` and ``configuration.TrainingConfig``.
    """

    name = "mlp"

    config_class = MLPConfig

    def _check_input_shape(self, X: np.ndarray, fitting: bool) -> np.ndarray:
        return X

    def _build_core(self, input_shape: tuple[int, ...]) -> nn.Module:
        return MLPNet(int(np.prod(input_shape)), [int(h) for h in self.hidden], self.batch_norm)


class CNNModel(TorchModel):
    """Plain CNN with ``len(channels)`` conv layers (default 6); input (N, C, H, W).

    Hyperparameters: ``configuration.CNNConfig`` and ``configuration.TrainingConfig``.
    """

    name = "cnn"

    config_class = CNNConfig

    def _check_input_shape(self, X: np.ndarray, fitting: bool) -> np.ndarray:
        return _map_shape(self.name, X)

    def _build_core(self, input_shape: tuple[int, ...]) -> nn.Module:
        c, h, w = input_shape
        return CNNNet(c, h, w, [int(x) for x in self.channels], int(self.kernel_size))


class BiLSTMModel(TorchModel):
    """Bi-directional LSTM over the feature-point sequence; input (N, S, F).

    Flat input (N, S·F) is accepted when ``seq_shape=(S, F)`` is given.
    Hyperparameters: ``configuration.BiLSTMConfig`` and ``configuration.TrainingConfig``.
    """

    name = "bilstm"

    config_class = BiLSTMConfig

    def _check_input_shape(self, X: np.ndarray, fitting: bool) -> np.ndarray:
        if X.ndim == 2 and self.seq_shape is not None:
            s, f = (int(v) for v in self.seq_shape)
            if X.shape[1] != s * f:
                raise DataError(f"bilstm: flat X has {X.shape[1]} columns, seq_shape={s}×{f}")
            X = X.reshape(X.shape[0], s, f)
        if X.ndim != 3:
            raise DataError(
                "bilstm takes sequences (N, S, F), or flat (N, S·F) with seq_shape=(S, F);"
                f" got {X.shape}"
            )
        return X

    def _build_core(self, input_shape: tuple[int, ...]) -> nn.Module:
        _, f = input_shape
        return BiLSTMNet(f, int(self.hidden_size), int(self.num_layers), int(self.head))


class RCENModel(TorchModel):
    """Residual cable effect network (11 parameter layers by default); input (N, C, H, W).

    See ``architectures.RCENNet`` and docs/models.md for the layout. Hyperparameters:
    ``configuration.RCENConfig`` and ``configuration.TrainingConfig``.
    """

    name = "rcen"

    config_class = RCENConfig

    def _check_input_shape(self, X: np.ndarray, fitting: bool) -> np.ndarray:
        return _map_shape(self.name, X)

    def _build_core(self, input_shape: tuple[int, ...]) -> nn.Module:
        c, h, w = input_shape
        return RCENNet(
            c, h, w, int(self.channels), int(self.n_blocks), int(self.fc), float(self.dropout)
        )

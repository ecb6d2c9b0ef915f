"""The networks' hyperparameters as validated dataclasses (LeRobot's ``configuration_<name>``).

Each network has one dataclass for its architecture (``MLPConfig``, ``CNNConfig``,
``BiLSTMConfig``, ``RCENConfig``) and all four share ``TrainingConfig``; the modelling side
(layers, forward pass) is in ``architectures`` and ``neural``. A model's ``__init__`` keywords
are exactly the fields of its two dataclasses (architecture first, training keyword-only), so
``get_params`` / ``set_params`` / ``clone`` work as scikit-learn expects, and the ``params``
object of a saved model's ``config.json`` is the two dataclasses as JSON (same keys as before
the split: old runs load unchanged).

Every ``__post_init__`` raises ``ConfigError`` naming the bad field. Only ``device`` is checked
at ``fit`` (whether CUDA is there is a property of the machine, not of the value).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError

OPTIMIZERS = ("adam", "adamw")
LR_SCHEDULES = ("constant", "cosine", "onecycle", "plateau")

STANDARDIZE = ("feature", "channel")


def _positive_int(name: str, v: Any) -> None:
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
        raise ConfigError(f"{name} must be a positive int, got {v!r}")


def _positive_ints(name: str, v: Any, length: int | None = None) -> None:
    if isinstance(v, str) or not isinstance(v, Sequence) or len(v) == 0:
        raise ConfigError(f"{name} must be a non-empty sequence of positive ints, got {v!r}")
    if length is not None and len(v) != length:
        raise ConfigError(f"{name} must hold {length} positive ints, got {v!r}")
    for x in v:
        _positive_int(f"every entry of {name}", x)


def _standardize(v: Any) -> None:
    if v not in STANDARDIZE:
        raise ConfigError(f"standardize must be 'feature' or 'channel', got {v!r}")


class _Config:
    """``asdict`` and ``names`` for the dataclasses below."""

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (JSON-ready apart from tuples, which JSON writes as lists)."""
        return asdict(self)  # type: ignore[call-overload]

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Field names, in declaration order."""
        return tuple(f.name for f in fields(cls))  # type: ignore[arg-type]


def non_negative(name: str, v: object) -> None:
    """Raise ConfigError unless ``v`` is a finite number >= 0."""
    if not isinstance(v, int | float) or not math.isfinite(v) or v < 0:
        raise ConfigError(f"{name} must be a finite number >= 0, got {v!r}")


@dataclass
class OptimizerSettings:
    """The optimisation settings of the networks, declared once: ``TrainConfig`` (one
    ``train`` call) adds ``min_delta``, ``configuration.TrainingConfig`` (a network's
    hyperparameters) adds ``val_fraction``.

    Parameters
    ----------
    max_epochs : int
        Upper bound on epochs per run.
    batch_size : int
        Samples per mini-batch (per process under DDP).
    lr, weight_decay : float
        Peak learning rate and weight decay (L2 in the gradient for Adam, decoupled for AdamW).
    optimizer : {"adam", "adamw"}
        Adam, or AdamW (decoupled weight decay, which does not shrink with the adaptive step).
    lr_schedule : {"constant", "cosine", "onecycle", "plateau"}
        ``constant``: ``lr`` throughout. ``cosine``: per-step cosine decay from ``lr`` to
        ``lr · min_lr_ratio`` over ``max_epochs``. ``onecycle``: per-step linear warm-up
        over the first ``warmup`` share of ``max_epochs`` and cosine decay after it.
        ``plateau``: ``lr`` halves after ``plateau_patience`` epochs without a validation
        improvement. The decaying schedules end at ``max_epochs``: early stopping may cut
        them short, so ``max_epochs`` sets how fast the rate falls.
    warmup, min_lr_ratio : float
        ``onecycle``'s warm-up share of the run; the last rate of the decaying schedules as a
        share of ``lr``.
    plateau_patience : int
        Stale epochs before ``plateau`` halves the rate (keep it below ``patience``).
    patience : int
        Epochs without a validation improvement (of more than ``TrainConfig.min_delta``)
        before a run stops; the best epoch's weights are kept.
    n_runs : int
        Independent restarts (seeds ``seed``, ``seed + 1``, ...); the run with the lowest
        validation loss wins (the paper trains 5 and keeps the best).
    seed : int
        Base seed of initialisation and shuffling; on the CPU a seed fixes the result.
    k : float
        Weight of the cosine term of the loss.
    device : str
        ``"auto"`` (CUDA if available, else CPU), ``"cpu"``, ``"cuda"``, ``"cuda:1"``, ...
    progress : bool
        Show a tqdm bar per run with the train and validation losses.
    """

    max_epochs: int = 200
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 0.0
    optimizer: str = "adam"
    lr_schedule: str = "constant"
    warmup: float = 0.1
    min_lr_ratio: float = 0.01
    plateau_patience: int = 3
    patience: int = 20
    n_runs: int = 1
    seed: int = 0
    k: float = 1.0
    device: str = "auto"
    progress: bool = True

    def __post_init__(self) -> None:
        for name in ("max_epochs", "batch_size", "patience", "n_runs", "plateau_patience"):
            v = getattr(self, name)
            if not isinstance(v, int | np.integer) or v < 1:
                raise ConfigError(f"{name} must be a positive int, got {v!r}")
        for name in ("lr", "weight_decay", "k", "warmup", "min_lr_ratio"):
            non_negative(name, getattr(self, name))
        if self.lr <= 0:
            raise ConfigError(f"lr must be > 0, got {self.lr}")
        if self.optimizer not in OPTIMIZERS:
            raise ConfigError(f"optimizer must be one of {OPTIMIZERS}, got {self.optimizer!r}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ConfigError(
                f"lr_schedule must be one of {LR_SCHEDULES}, got {self.lr_schedule!r}"
            )
        if not self.warmup < 1 or not self.min_lr_ratio <= 1:
            raise ConfigError("warmup must be < 1 and min_lr_ratio <= 1")


@dataclass
class TrainingConfig(OptimizerSettings, _Config):
    """The training hyperparameters every network shares.

    Parameters
    ----------
    max_epochs, batch_size, lr, weight_decay, optimizer, lr_schedule, warmup, min_lr_ratio,
    plateau_patience, patience, n_runs, seed, k, device, progress
        See ``OptimizerSettings``, which declares and validates them (one door for
        the rules; ``train`` gets them as a ``trainer.TrainConfig``).
    val_fraction : float
        Share of the training set held out (randomly, with ``seed``) for early stopping when
        ``fit`` gets no ``X_val``, in (0, 1). Random rows of a time series are correlated with
        their neighbours: pass held-out episodes as ``X_val`` for an honest stop.
    """

    val_fraction: float = 0.2

    def __post_init__(self) -> None:
        super().__post_init__()
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int | np.integer) or s < 0:
            raise ConfigError(f"seed must be a non-negative int, got {s!r}")
        v = self.val_fraction
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < 1:
            raise ConfigError(f"val_fraction must be in (0, 1), got {v}")
        if not isinstance(self.device, str):
            raise ConfigError(f"device must be a string such as 'cpu', got {self.device!r}")

    def trainer_config(self):
        """The ``trainer.TrainConfig`` of these settings (everything but ``val_fraction``)."""
        from .trainer import TrainConfig

        return TrainConfig(**{n: getattr(self, n) for n in self.names() if n != "val_fraction"})


@dataclass(frozen=True)
class MLPConfig(_Config):
    """Multilayer perceptron: ``len(hidden) + 1`` linear layers, ELU between them.

    Parameters
    ----------
    hidden : sequence of int
        Width of each hidden layer.
    batch_norm : bool
        Batch norm after each hidden layer.
    """

    hidden: Sequence[int] = (256, 256, 256, 128, 64)
    batch_norm: bool = False

    def __post_init__(self) -> None:
        _positive_ints("hidden", self.hidden)
        if not isinstance(self.batch_norm, bool | np.bool_):
            raise ConfigError(f"batch_norm must be True or False, got {self.batch_norm!r}")


@dataclass(frozen=True)
class CNNConfig(_Config):
    """Plain CNN over a feature map (N, C, H, W).

    Parameters
    ----------
    channels : sequence of int
        Output channels of each conv layer (one layer per entry).
    kernel_size : int
        Square kernel, 'same' padding.
    standardize : {"feature", "channel"}
        Input standardization per element, or per channel of the map (keeps the relative
        scale of the cells).
    """

    channels: Sequence[int] = (32, 32, 64, 64, 64, 64)
    kernel_size: int = 3
    standardize: str = "feature"

    def __post_init__(self) -> None:
        _positive_ints("channels", self.channels)
        _positive_int("kernel_size", self.kernel_size)
        _standardize(self.standardize)


@dataclass(frozen=True)
class BiLSTMConfig(_Config):
    """Bi-directional LSTM over the feature-point sequence (N, S, F).

    Parameters
    ----------
    hidden_size, num_layers : int
        LSTM width per direction and depth.
    head : int
        Width of the dense layer after the LSTM.
    seq_shape : (int, int) or None
        (S, F): accept flat input (N, S·F) and reshape it.
    """

    hidden_size: int = 64
    num_layers: int = 2
    head: int = 64
    seq_shape: Sequence[int] | None = None

    def __post_init__(self) -> None:
        for name in ("hidden_size", "num_layers", "head"):
            _positive_int(name, getattr(self, name))
        if self.seq_shape is not None:
            _positive_ints("seq_shape", self.seq_shape, length=2)


@dataclass(frozen=True)
class RCENConfig(_Config):
    """Residual cable effect network (see ``architectures.RCENNet``).

    Parameters
    ----------
    channels : int
        Width of the stem and of every residual block.
    n_blocks : int
        Residual blocks.
    fc : int
        Width of the dense layer before the output.
    dropout : float
        Dropout before the output layer, in [0, 1).
    standardize : {"feature", "channel"}
        As ``CNNConfig.standardize``.
    """

    channels: int = 64
    n_blocks: int = 4
    fc: int = 256
    dropout: float = 0.0
    standardize: str = "feature"

    def __post_init__(self) -> None:
        for name in ("channels", "n_blocks", "fc"):
            _positive_int(name, getattr(self, name))
        d = self.dropout
        if isinstance(d, bool) or not isinstance(d, int | float) or not math.isfinite(d):
            raise ConfigError(f"dropout must be a number in [0, 1), got {d!r}")
        if not 0 <= d < 1:
            raise ConfigError(f"dropout must be in [0, 1), got {d!r}")
        _standardize(self.standardize)

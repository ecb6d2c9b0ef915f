"""Model names → classes, imported only when a model of that kind is made (torch is heavy)."""

from __future__ import annotations

import importlib
import inspect
from typing import Any

from cablefx.config.errors import ConfigError

# Table 3's order. Paths are fixed here, never read from a file: loading a model directory
# can only ever instantiate one of these classes.
_MODELS: dict[str, tuple[str, str]] = {
    "rigid": ("cablefx.models.linear", "RigidPayloadModel"),
    "plsr": ("cablefx.models.linear", "PLSRModel"),
    "mlp": ("cablefx.models.neural", "MLPModel"),
    "cnn": ("cablefx.models.neural", "CNNModel"),
    "bilstm": ("cablefx.models.neural", "BiLSTMModel"),
    "rcen": ("cablefx.models.neural", "RCENModel"),
}


def available() -> tuple[str, ...]:
    """Names accepted by ``make``, in the paper's Table 3 order (rigid baseline first)."""
    return tuple(_MODELS)


def model_class(name: str) -> type:
    """The class registered as ``name``.

    Raises
    ------
    ConfigError
        ``name`` is not registered; the message lists the valid names.
    """
    if not isinstance(name, str) or name not in _MODELS:
        raise ConfigError(f"unknown model {name!r}; valid names: {', '.join(_MODELS)}")
    module, cls = _MODELS[name]
    return getattr(importlib.import_module(module), cls)


def param_names(name: str) -> tuple[str, ...]:
    """Hyperparameter names of model ``name`` (its ``__init__`` keywords)."""
    sig = inspect.signature(model_class(name).__init__)
    return tuple(p for p in sig.parameters if p != "self")


def make(name: str, **params: Any):
    """A new, unfitted model.

    Parameters
    ----------
    name : str
        One of ``available()``: ``rigid``, ``plsr``, ``mlp``, ``cnn``, ``bilstm``, ``rcen``.
    **params
        Hyperparameters of that model (see its class docstring).

    Returns
    -------
    CableEffectModel

    Raises
    ------
    ConfigError
        Unknown name or unknown hyperparameter.
    """
    cls = model_class(name)
    valid = param_names(name)
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ConfigError(
            f"model {name!r} has no parameter(s) {', '.join(unknown)}; valid: {', '.join(valid)}"
        )
    return cls(**params)

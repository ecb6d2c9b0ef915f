"""Model names → classes: the six built-in models, and any a user registers.

The built-in classes are imported only when a model of that kind is made (torch is heavy). A
user adds a model with ``register_model`` (see docs/models.md, "How to add a model"); from then
on ``make``, ``load``, ``estimator.training.train`` and the CLI's ``--model`` accept its name.
"""

from __future__ import annotations

import importlib
import inspect
from typing import Any

from cablefx.config.errors import ConfigError

# Table 3's order. Paths are fixed here, never read from a file: loading a model directory can
# only instantiate a class registered in this process (these, or one given to register_model).
_BUILTIN: dict[str, tuple[str, str]] = {
    "rigid": ("cablefx.models.linear", "RigidPayloadModel"),
    "plsr": ("cablefx.models.linear", "PLSRModel"),
    "mlp": ("cablefx.models.neural", "MLPModel"),
    "cnn": ("cablefx.models.neural", "CNNModel"),
    "bilstm": ("cablefx.models.neural", "BiLSTMModel"),
    "rcen": ("cablefx.models.neural", "RCENModel"),
}
_USER: dict[str, type] = {}


def available() -> tuple[str, ...]:
    """Names accepted by ``make``: the paper's Table 3 order, then user models as registered."""
    return (*_BUILTIN, *_USER)


def register_model(name: str, cls: type | None = None, *, replace: bool = False) -> Any:
    """Register a model class under ``name``; usable as a decorator.

    Parameters
    ----------
    name : str
        Registry key: lower-case letters, digits, ``_`` and ``-``; not a built-in name. The
        class's ``name`` attribute is set to it if empty, and must equal it otherwise.
    cls : type, optional
        A subclass of ``CableEffectModel``. Omitted: returns a decorator.
    replace : bool
        Allow replacing a model registered earlier under ``name`` (a notebook cell run twice).

    Returns
    -------
    type or callable
        ``cls``, or the decorator.

    Raises
    ------
    ConfigError
        Bad or built-in name, a name already taken (without ``replace``), or a class that is
        not a ``CableEffectModel``.
    """
    if cls is None:
        return lambda c: register_model(name, c, replace=replace)
    from .base import CableEffectModel

    if not isinstance(name, str) or not name or not all(c.isalnum() or c in "_-" for c in name):
        raise ConfigError(f"model name must be letters, digits, '_' or '-', got {name!r}")
    if name != name.lower():
        raise ConfigError(f"model name must be lower case, got {name!r}")
    if name in _BUILTIN:
        raise ConfigError(f"{name!r} is a built-in model; choose another name")
    if name in _USER and not replace:
        raise ConfigError(f"model {name!r} is registered already (replace=True to replace it)")
    if not (isinstance(cls, type) and issubclass(cls, CableEffectModel)):
        raise ConfigError(f"register_model needs a CableEffectModel subclass, got {cls!r}")
    if cls.name and cls.name != name:
        raise ConfigError(f"{cls.__name__}.name is {cls.name!r}, not {name!r}")
    cls.name = name
    _USER[name] = cls
    return cls


def unregister_model(name: str) -> None:
    """Remove a model added with ``register_model``; built-in models cannot be removed."""
    if name in _BUILTIN:
        raise ConfigError(f"{name!r} is a built-in model and cannot be removed")
    if name not in _USER:
        raise ConfigError(f"no user model {name!r}; registered: {', '.join(_USER) or 'none'}")
    del _USER[name]


def model_class(name: str) -> type:
    """The class registered as ``name``.

    Raises
    ------
    ConfigError
        ``name`` is not registered; the message lists the valid names.
    """
    if isinstance(name, str) and name in _USER:
        return _USER[name]
    if not isinstance(name, str) or name not in _BUILTIN:
        raise ConfigError(f"unknown model {name!r}; valid names: {', '.join(available())}")
    module, cls = _BUILTIN[name]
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
        One of ``available()``: ``rigid``, ``plsr``, ``mlp``, ``cnn``, ``bilstm``, ``rcen``, or
        a name given to ``register_model``.
    **params
        Hyperparameters of that model (see its class docstring).

    Returns
    -------
    CableEffectModel

    Raises
    ------
    ConfigError
        Unknown name, unknown hyperparameter, or a hyperparameter value the model refuses.
    """
    cls = model_class(name)
    valid = param_names(name)
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise ConfigError(
            f"model {name!r} has no parameter(s) {', '.join(unknown)}; valid: {', '.join(valid)}"
        )
    return cls(**params)

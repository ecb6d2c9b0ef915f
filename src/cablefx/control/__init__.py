"""Joint-torque controllers (plain NumPy): PID baseline and the DRSMC of the paper.

Every controller has ``reset()`` and ``update(t, state, reference) -> tau (6,) N·m``; build one
by name with :func:`make`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from cablefx.config.errors import ConfigError

from .base import Controller, ControlState, Reference, as_reference, as_state
from .drsmc import DRSMC
from .metrics import PositioningMetrics, clamp_position_error, clamp_positions, positioning_metrics
from .observers import ExtendedStateObserver, TrackingDifferentiator, fhan
from .pid import PID
from .simulate import NumpyPlant, SimulationResult, simulate

_REGISTRY: dict[str, Callable[..., Controller]] = {
    "pid": PID,
    "drsmc": lambda **kw: DRSMC(feedforward="model", **kw),
    "drsmc-nomodel": lambda **kw: DRSMC(feedforward="none", **kw),
    "drsmc-oracle": lambda **kw: DRSMC(feedforward="oracle", **kw),
}

CONTROLLERS = tuple(_REGISTRY)


def make(name: str, **params: Any) -> Controller:
    """Build the controller registered as ``name`` (one of :data:`CONTROLLERS`) with ``params``."""
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise ConfigError(f"unknown controller {name!r}; valid: {', '.join(CONTROLLERS)}") from None
    try:
        return factory(**params)
    except TypeError as exc:
        raise ConfigError(f"bad parameters for controller {name!r}: {exc}") from None


__all__ = [
    "CONTROLLERS",
    "DRSMC",
    "PID",
    "ControlState",
    "Controller",
    "ExtendedStateObserver",
    "NumpyPlant",
    "PositioningMetrics",
    "Reference",
    "SimulationResult",
    "TrackingDifferentiator",
    "as_reference",
    "as_state",
    "clamp_position_error",
    "clamp_positions",
    "fhan",
    "make",
    "positioning_metrics",
    "simulate",
]

"""The controller interface, its state/reference containers and shared checks."""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.robot import UR5E, RobotSpec


@dataclass
class ControlState:
    """What the controller measures at one tick.

    Attributes
    ----------
    q, qd : ndarray, shape (6,)
        Joint angles (rad) and velocities (rad/s).
    cable_wrench : ndarray, shape (6,), optional
        Latest estimate of the wrench ``[F (N); T (N·m)]`` the cable exerts ON the clamp, base
        frame, torque about the clamp origin.  ``None``: nothing new this tick.
    wrench_time : float, optional
        Time (s) at which ``cable_wrench`` was measured/estimated.
    """

    q: np.ndarray
    qd: np.ndarray
    cable_wrench: np.ndarray | None = None
    wrench_time: float | None = None


@dataclass
class Reference:
    """Desired joint motion: positions (rad), optional velocities (rad/s), accelerations."""

    q: np.ndarray
    qd: np.ndarray | None = None
    qdd: np.ndarray | None = None


def vec6(x: Any, name: str) -> np.ndarray:
    """``x`` as a finite float array of shape (6,), else a ConfigError naming ``name``."""
    x = np.asarray(x, dtype=float)
    if x.shape != (6,):
        raise ConfigError(f"{name} must have shape (6,), got {x.shape}")
    # One reduction instead of isfinite + all: a NaN or inf anywhere makes the sum non-finite
    # (only absurd magnitudes near 1e308 could overflow it, and those are refused too).
    if not math.isfinite(x.sum()):
        raise ConfigError(f"{name} must be finite, got {x} (NaN or inf)")
    return x


def check_nonnegative(owner: str, **values: float) -> None:
    """ConfigError naming ``owner`` and the first of ``values`` that is not finite and >= 0.

    Parameters
    ----------
    owner : str
        The controller's name, e.g. ``"pid"``: the message reads ``"pid zeta must be ..."``.
    **values : float
        Gain name -> value (units as the controller documents them).
    """
    for key, val in values.items():
        if not (np.isfinite(val) and val >= 0):
            raise ConfigError(f"{owner} {key} must be a finite number >= 0, got {val}")


def _get(obj: Any, key: str) -> Any:
    if isinstance(obj, Mapping):
        return obj.get(key)
    return getattr(obj, key, None)


def as_state(state: Any) -> ControlState:
    """Validate a :class:`ControlState` or a mapping with keys ``q``, ``qd``, ..."""
    q, qd = _get(state, "q"), _get(state, "qd")
    if q is None or qd is None:
        raise ConfigError("state must provide 'q' and 'qd'")
    wrench, wt = _get(state, "cable_wrench"), _get(state, "wrench_time")
    if wrench is not None:
        wrench = vec6(wrench, "state.cable_wrench")
        if wt is not None and not np.isfinite(wt):
            raise ConfigError(f"state.wrench_time must be finite, got {wt}")
    return ControlState(vec6(q, "state.q"), vec6(qd, "state.qd"), wrench, wt)


def as_reference(reference: Any) -> Reference:
    """Validate a :class:`Reference`, a mapping (``q``, ``qd``, ``qdd``) or a bare (6,) array."""
    if isinstance(reference, (Reference, Mapping)):
        q, qd, qdd = (_get(reference, k) for k in ("q", "qd", "qdd"))
    else:
        q, qd, qdd = reference, None, None
    if q is None:
        raise ConfigError("reference must provide 'q'")
    return Reference(
        vec6(q, "reference.q"),
        None if qd is None else vec6(qd, "reference.qd"),
        None if qdd is None else vec6(qdd, "reference.qdd"),
    )


class Controller(ABC):
    """Joint-torque controller run at a fixed period.

    Parameters
    ----------
    robot : RobotSpec
        Nominal model; its ``torque_limit`` is enforced on every output.
    dt : float
        Control period, s (1 kHz by default).
    torque_limit : array_like, shape (6,), optional
        Overrides ``robot.torque_limit``, N·m.
    """

    name: str = "controller"
    #: Which wrench the caller should hand over: "estimate", "truth" or None.
    wants_wrench: str | None = None

    def __init__(
        self, robot: RobotSpec = UR5E, dt: float = 0.001, torque_limit: np.ndarray | None = None
    ) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigError(f"dt must be a positive number of seconds, got {dt}")
        self.robot = robot
        self.dt = float(dt)
        limit = robot.torque_limit if torque_limit is None else torque_limit
        self.torque_limit = vec6(limit, "torque_limit")
        if np.any(self.torque_limit <= 0):
            raise ConfigError(f"torque_limit must be positive, got {self.torque_limit}")
        self.saturated = np.zeros(6, dtype=bool)  # which joints hit the limit last tick

    def saturate(self, tau: np.ndarray) -> np.ndarray:
        """Clip ``tau`` (6,) to the torque limits and remember which joints were clipped."""
        out = np.clip(tau, -self.torque_limit, self.torque_limit)
        self.saturated = out != tau
        return out

    @abstractmethod
    def reset(self) -> None:
        """Forget all internal state (integrators, observers, filters, wrench)."""

    @abstractmethod
    def update(self, t: float, state: Any, reference: Any) -> np.ndarray:
        """Joint torques (6,), N·m, for measured ``state`` and desired ``reference`` at ``t`` s."""

    def _check_time(self, t: float) -> float:
        if not np.isfinite(t):
            raise ConfigError(f"time t must be finite, got {t}")
        return float(t)

"""A small robot interface: read the state, send a command, keep the period (plain NumPy).

Backends live in an open registry keyed by name, as the models do: ``make_robot("mujoco")``
(the simulator's scene, :mod:`cablefx.sim.robot_backend`) and ``make_robot("ur_rtde",
host=...)`` (a Universal Robots arm through ur_rtde, :mod:`cablefx.robot.rtde_backend`).
A built-in backend is registered by its entry point, a ``"module:attribute"`` string that is
imported on first use (as Gymnasium's registry does), so this low layer never imports
``sim``, MuJoCo or ur_rtde itself. See docs/robot_loop.md.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from cablefx.config.errors import CablefxError, ConfigError, DataError
from cablefx.config.ranges import Range

#: Control frequency of a backend, Hz (UR e-Series: 500; the simulator: 500 or 1000).
FREQUENCY = Range(1.0, 1000.0, "Hz")
#: Noise σ of a simulated F/T reading, per component, N or N·m.
FT_NOISE = Range(0.0, 100.0)
#: Seconds a backend settles or holds a pose.
HOLD_TIME = Range(0.0, 60.0, "s")


class RobotError(CablefxError, RuntimeError):
    """The robot (or its connection) refused or failed a command."""


@dataclass(frozen=True, eq=False)
class RobotState:
    """One reading of the robot.

    Attributes
    ----------
    t : float
        The robot's clock, s.
    q, qd : ndarray, shape (6,)
        Joint positions (rad) and velocities (rad/s).
    tcp_pose : ndarray, shape (4, 4)
        World pose of the TCP; the TCP is the gripper's cable clamp (its rotation
        ``tcp_pose[:3, :3]`` is the estimator's ``orientation=``).
    tcp_twist : ndarray, shape (6,)
        TCP twist ``[v (m/s); ω (rad/s)]``, world axes (the estimator's ``twist=``).
    wrist_wrench : ndarray, shape (6,)
        F/T reading ``[F (N); T (N·m)]`` in the sensor frame, torque about the sensor origin:
        the wrench the tool side exerts on the sensor (docs/robot_loop.md, "Conventions").
    sensor_pose : ndarray, shape (4, 4)
        World pose of the F/T sensor frame at this reading.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    tcp_pose: np.ndarray
    tcp_twist: np.ndarray
    wrist_wrench: np.ndarray
    sensor_pose: np.ndarray


@runtime_checkable
class RobotInterface(Protocol):
    """What a control loop needs from a robot (docs/robot_loop.md, "The interface").

    Attributes
    ----------
    period : float
        Control period, s (1/500 or 1/1000 on a UR e-Series).
    """

    period: float

    def read(self) -> RobotState:
        """The latest state."""
        ...

    def servo_j(self, q: np.ndarray) -> None:
        """Joint position target (6,), rad, to reach within one period (UR's ``servoJ``)."""
        ...

    def command_torque(self, tau: np.ndarray) -> None:
        """Joint torques (6,), N·m, until the next command (where the backend allows it)."""
        ...

    def wait_period(self) -> None:
        """End the tick: block until the next period starts (the simulator steps its physics)."""
        ...

    def stop(self) -> None:
        """Stop moving (decelerate; the servo target is dropped)."""
        ...

    def close(self) -> None:
        """Release the connection; the object is unusable afterwards."""
        ...


BackendFactory = Callable[..., RobotInterface]

_BACKENDS: dict[str, BackendFactory | str] = {
    "mujoco": "cablefx.sim.robot_backend:MujocoRobot",
    "ur_rtde": "cablefx.robot.rtde_backend:RTDERobot",
}


def register_robot(name: str, factory: BackendFactory | str) -> None:
    """Add a backend: a callable returning a :class:`RobotInterface`, or ``"module:attr"``.

    An existing name is refused (``ConfigError``), so a typo cannot silently replace one.
    """
    if not isinstance(name, str) or not name.strip():
        raise ConfigError(f"a robot backend name must be a non-empty string, got {name!r}")
    if name in _BACKENDS:
        raise ConfigError(f"robot backend {name!r} is already registered")
    if not (callable(factory) or (isinstance(factory, str) and factory.count(":") == 1)):
        raise ConfigError(f"robot backend {name!r}: factory must be callable or 'module:attr'")
    _BACKENDS[name] = factory


def available_robots() -> list[str]:
    """Registered backend names, sorted."""
    return sorted(_BACKENDS)


def make_robot(name: str, **kwargs: Any) -> RobotInterface:
    """Build backend ``name`` with ``kwargs``; an unknown name lists the valid ones."""
    if name not in _BACKENDS:
        raise ConfigError(f"unknown robot backend {name!r}; valid: {available_robots()}")
    factory = _BACKENDS[name]
    if isinstance(factory, str):
        module, attr = factory.split(":")
        factory = getattr(importlib.import_module(module), attr)
    return factory(**kwargs)


# -- shared checks and conversions for the backends ----------------------------------------
def joint_vector(name: str, value: Any, limit: np.ndarray | float | None = None) -> np.ndarray:
    """``value`` as a finite (6,) float array, optionally within ±``limit``; else ``DataError``."""
    a = np.asarray(value, dtype=float) if not isinstance(value, str) else np.empty(0)
    if a.shape != (6,):
        raise DataError(f"{name} must have shape (6,), got {a.shape}")
    if not all(map(math.isfinite, a.tolist())):
        raise DataError(f"{name} contains NaN or inf: {a.tolist()}")
    if limit is not None and np.any(np.abs(a) > limit):
        raise DataError(f"{name} {np.round(a, 4).tolist()} exceeds the limits ±{limit}")
    return a


def pose_from_rotvec(pose6: Any) -> np.ndarray:
    """UR pose ``[x, y, z, rx, ry, rz]`` (m, axis-angle rad) → (4, 4) transform."""
    p = np.asarray(pose6, dtype=float)
    if p.shape != (6,) or not np.all(np.isfinite(p)):
        raise RobotError(f"the robot reported a TCP pose that is not 6 finite numbers: {pose6!r}")
    v = p[3:]
    th = float(np.linalg.norm(v))
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    if th < 1e-12:
        r = np.eye(3) + k
    else:
        k = k / th
        r = np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * (k @ k)  # Rodrigues
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = r, p[:3]
    return t


def move_joints(robot: RobotInterface, q: Any, duration: float) -> RobotState:
    """Go to joint angles ``q`` (6,) rad in ``duration`` s by servo targets on a smooth ramp.

    One ``servo_j`` per period along a cosine blend from the current angles (zero velocity at
    both ends), then the same target for one more period. Returns the last state.
    """
    target = joint_vector("q", q, limit=2 * np.pi)
    if HOLD_TIME.check("duration (s)", duration) == 0:
        raise ConfigError("duration must be > 0 s")
    start = robot.read().q
    n = max(1, int(round(duration / robot.period)))
    for k in range(1, n + 2):
        s = 0.5 - 0.5 * math.cos(math.pi * min(k / n, 1.0))
        robot.servo_j(start + s * (target - start))
        robot.wait_period()
    return robot.read()


def average_wrench(
    robot: RobotInterface, samples: int, hold: Any = None
) -> tuple[np.ndarray, RobotState]:
    """Mean wrist reading (6,) over ``samples`` periods, and the last state.

    ``hold`` (6,) rad: sent as the servo target every period (a UR servo that gets no new
    target stops the program), else no command is sent.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= 100_000:
        raise ConfigError(f"samples must be an integer in [1, 100000], got {samples!r}")
    q = None if hold is None else joint_vector("hold", hold, limit=2 * np.pi)
    acc = np.zeros(6)
    for _ in range(samples):
        state = robot.read()
        acc += state.wrist_wrench
        if q is not None:
            robot.servo_j(q)
        robot.wait_period()
    return acc / samples, state

"""A fixed-rate control loop, its labelled result, and a plain-NumPy plant for tests."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, SimulationError
from cablefx.config.robot import UR5E, RobotSpec
from cablefx.robot.dynamics import dynamics_terms

from .base import Controller, as_reference, vec6

PlantStep = Callable[[np.ndarray, float], Mapping[str, Any]]
WrenchSource = Callable[[float, Mapping[str, Any]], "np.ndarray | None"]

LABELS: dict[str, tuple[str, str]] = {
    "t": ("time", "s"),
    "q": ("joint angle q1..q6", "rad"),
    "qd": ("joint velocity q1..q6", "rad/s"),
    "tau": ("commanded joint torque", "N·m"),
    "reference": ("desired joint angle", "rad"),
    "error": ("joint tracking error reference - q", "rad"),
    "wrench": ("cable wrench handed to the controller [Fx Fy Fz Tx Ty Tz]", "N, N·m"),
}


@dataclass
class SimulationResult:
    """Time series of one closed-loop run, sampled at the control period.

    Attributes
    ----------
    t : ndarray, shape (N,)
    q, qd, tau, reference, error : ndarray, shape (N, 6)
        Sample k holds the state measured at ``t[k]``, the torque computed from it and applied
        over ``[t[k], t[k] + dt)``, the reference at ``t[k]`` and ``reference - q``.
    wrench : ndarray, shape (N, 6)
        Newest cable wrench the controller had been handed by ``t[k]`` (NaN before the first).
    labels : dict
        Channel name -> (description, unit).
    controller : str
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    reference: np.ndarray
    error: np.ndarray
    wrench: np.ndarray
    controller: str
    labels: dict[str, tuple[str, str]] = field(default_factory=lambda: dict(LABELS))


def simulate(
    plant_step: PlantStep,
    controller: Controller,
    reference_fn: Callable[[float], Any],
    t_final: float,
    dt: float = 0.001,
    *,
    initial_state: Mapping[str, Any],
    wrench_fn: WrenchSource | None = None,
    wrench_period: float = 0.1,
    reset: bool = True,
) -> SimulationResult:
    """Run ``controller`` against ``plant_step`` at period ``dt`` from 0 to ``t_final``.

    Parameters
    ----------
    plant_step : callable
        ``plant_step(tau (6,) N·m, dt s) -> mapping`` with at least ``q`` and ``qd`` (6,) after
        the step; any other keys (e.g. ``cable_wrench`` ground truth) are passed to
        ``wrench_fn``.
    controller : Controller
    reference_fn : callable
        ``reference_fn(t) -> Reference | mapping | (6,) joint target``.
    t_final, dt : float
        Duration and control period, s.
    initial_state : mapping
        Plant output at t = 0 (``q``, ``qd``, ...).
    wrench_fn : callable, optional
        ``wrench_fn(t, plant_output) -> (6,) wrench or None``, called every ``wrench_period``
        seconds (the measurement/estimation rate); its value is handed to the controller with
        its timestamp and held in between.  Use ``wrench_period=dt`` for an oracle.
    wrench_period : float
        s.
    reset : bool
        Call ``controller.reset()`` first.

    Returns
    -------
    SimulationResult
    """
    if not (np.isfinite(t_final) and t_final > 0 and np.isfinite(dt) and dt > 0):
        raise ConfigError(f"t_final and dt must be positive, got {t_final}, {dt}")
    if reset:
        controller.reset()
    n = int(round(t_final / dt)) + 1
    t = np.arange(n) * dt
    out = {k: np.empty((n, 6)) for k in ("q", "qd", "tau", "reference")}
    wrench_log = np.full((n, 6), np.nan)
    obs: Mapping[str, Any] = initial_state
    wrench, wrench_t = None, None
    every = max(1, int(round(wrench_period / dt)))
    for k in range(n):
        tk = t[k]
        if wrench_fn is not None and k % every == 0:
            w = wrench_fn(tk, obs)
            if w is not None:
                wrench, wrench_t = vec6(w, "wrench_fn output"), tk
        ref = as_reference(reference_fn(tk))
        state = {"q": obs["q"], "qd": obs["qd"], "cable_wrench": wrench, "wrench_time": wrench_t}
        tau = controller.update(tk, state, ref)
        out["q"][k], out["qd"][k], out["tau"][k], out["reference"][k] = (
            obs["q"],
            obs["qd"],
            tau,
            ref.q,
        )
        if wrench is not None:
            wrench_log[k] = wrench
        if k < n - 1:
            obs = plant_step(tau, dt)
            if not (np.isfinite(obs["q"]).all() and np.isfinite(obs["qd"]).all()):
                raise SimulationError(f"plant state became non-finite at t = {tk:.4f} s")
    return SimulationResult(
        t=t,
        q=out["q"],
        qd=out["qd"],
        tau=out["tau"],
        reference=out["reference"],
        error=out["reference"] - out["q"],
        wrench=wrench_log,
        controller=controller.name,
    )


class NumpyPlant:
    """The nominal rigid arm integrated with semi-implicit Euler, for controller tests.

    ``M qdd + C qd + g + B qd = tau + J^T w_ext(t, q, qd) + tau_dist``.

    Parameters
    ----------
    q0, qd0 : ndarray, shape (6,)
        Initial joint state, rad and rad/s.
    robot : RobotSpec
        The plant's "true" parameters (may differ from the controller's nominal model).
    external_wrench : ndarray (6,) or callable, optional
        Wrench ON the clamp (base frame, about the clamp origin), constant or
        ``f(t, q, qd) -> (6,)``; e.g. a 1.5 kg cable ≈ ``[0, 0, -14.7, Tx, Ty, 0]``.
    joint_disturbance : ndarray, shape (6,), optional
        Constant extra joint torque, N·m.
    substeps : int
        Integration steps per ``step`` call.
    """

    def __init__(
        self,
        q0: np.ndarray,
        qd0: np.ndarray | None = None,
        robot: RobotSpec = UR5E,
        external_wrench: np.ndarray | Callable[..., np.ndarray] | None = None,
        joint_disturbance: np.ndarray | None = None,
        substeps: int = 1,
    ) -> None:
        self.robot = robot
        self.q = vec6(q0, "q0").copy()
        self.qd = np.zeros(6) if qd0 is None else vec6(qd0, "qd0").copy()
        self.t = 0.0
        self.external_wrench = external_wrench
        self.joint_disturbance = (
            np.zeros(6) if joint_disturbance is None else vec6(joint_disturbance, "disturbance")
        )
        self.substeps = int(substeps)

    def wrench(self) -> np.ndarray:
        """True clamp wrench (6,) at the current state (zeros if none)."""
        w = self.external_wrench
        if w is None:
            return np.zeros(6)
        if callable(w):
            return vec6(w(self.t, self.q, self.qd), "external wrench")
        return np.asarray(w, float)

    def observe(self) -> dict[str, Any]:
        """Current output: ``t``, ``q``, ``qd`` and the true ``cable_wrench``."""
        return {
            "t": self.t,
            "q": self.q.copy(),
            "qd": self.qd.copy(),
            "cable_wrench": self.wrench(),
        }

    def step(self, tau: np.ndarray, dt: float) -> dict[str, Any]:
        """Apply ``tau`` (6,) N·m for ``dt`` s; returns :meth:`observe`."""
        tau = vec6(tau, "tau")
        h = dt / self.substeps
        for _ in range(self.substeps):
            terms = dynamics_terms(self.q, self.qd, self.robot, check=False)
            rhs = tau + self.joint_disturbance - terms.bias + terms.jacobian.T @ self.wrench()
            qdd = np.linalg.solve(terms.mass, rhs)
            self.qd = self.qd + h * qdd
            self.q = self.q + h * self.qd
            self.t += h
        return self.observe()

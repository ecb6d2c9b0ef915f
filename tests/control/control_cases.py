"""The move-and-hold case the controller tests share, on the NumPy plant."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from cablefx.control import NumpyPlant, SimulationResult, make, simulate

Q0 = np.array([0.0, -1.6, 1.5, -1.4, -1.57, 0.0])
Q1 = Q0 + np.array([0.3, -0.2, 0.25, 0.2, -0.15, 0.1])
MOVE_S, T_FINAL = 0.8, 2.5
# A 1.5 kg cable hanging from the clamp: its weight plus a bending torque of ~1 N·m.
CABLE_WRENCH = np.array([0.0, 0.0, -1.5 * 9.81, 0.8, -0.6, 0.0])


def quintic_reference(t: float) -> dict[str, np.ndarray]:
    """Rest-to-rest quintic from Q0 to Q1 in MOVE_S, then hold."""
    s = min(t / MOVE_S, 1.0)
    b = 10 * s**3 - 15 * s**4 + 6 * s**5
    bd = (30 * s**2 - 60 * s**3 + 30 * s**4) / MOVE_S
    bdd = (60 * s - 180 * s**2 + 120 * s**3) / MOVE_S**2
    dq = Q1 - Q0
    return {"q": Q0 + dq * b, "qd": dq * bd, "qdd": dq * bdd}


def drive(ctrl: Any, plant: NumpyPlant, reference: Any, duration: float, **kw: Any):
    """``simulate`` ``ctrl`` on ``plant`` from the plant's current state (``kw``: simulate's)."""
    return simulate(plant.step, ctrl, reference, duration, initial_state=plant.observe(), **kw)


def run(
    name: str,
    wrench: np.ndarray | None = None,
    wrench_fn: Callable[[float, Any], np.ndarray | None] | None = None,
    wrench_period: float = 0.1,
    **params: Any,
) -> SimulationResult:
    """One move-and-hold on the NumPy plant; the wrench source defaults to the plant's truth."""
    ctrl = make(name, **params)
    plant = NumpyPlant(Q0, external_wrench=wrench)
    if wrench_fn is None and ctrl.wants_wrench is not None:

        def wrench_fn(t, obs):
            return obs["cable_wrench"]

        if ctrl.wants_wrench == "truth":
            wrench_period = 0.001
    return drive(
        ctrl, plant, quintic_reference, T_FINAL, wrench_fn=wrench_fn, wrench_period=wrench_period
    )

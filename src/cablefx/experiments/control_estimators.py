"""Stand-in cable-effect estimators for the positioning benchmark (when no trained run exists).

Anything with ``node_indices`` and ``step(t, positions, frame_time=...) -> (6,)`` can drive
``drsmc``; these two never look at the simulator's state, only at the measured feature points
they are handed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError


class ConstantEstimator:
    """Returns the same wrench at every call and records what it was given (for tests).

    Parameters
    ----------
    wrench : array_like, shape (6,)
        Returned wrench [F (N); T (N·m)], ON the clamp, world frame.
    node_indices : sequence of int
        Feature nodes it asks the camera for.
    """

    def __init__(self, wrench: Any = (0.0,) * 6, node_indices: Any = (0, 10, 25, 40)) -> None:
        self.wrench = np.asarray(wrench, float).reshape(6)
        self.node_indices = np.asarray(node_indices, int)
        self.calls: list[tuple[float, np.ndarray]] = []
        self.frame_times: list[float] = []

    def step(self, t: float, positions: np.ndarray, frame_time: float | None = None) -> np.ndarray:
        """The fixed wrench (6,); ``positions`` (m, 3) m and ``frame_time`` (s, default ``t``)
        are only recorded."""
        self.calls.append((float(t), np.array(positions, float)))
        self.frame_times.append(float(t if frame_time is None else frame_time))
        return self.wrench.copy()


class StaticTableEstimator:
    """Physics stand-in: the static cable wrench at the nearest task waypoint.

    Before the run the static solver (``cablefx.sim.static``) gives the equilibrium wrench at
    each waypoint of the task (start and targets, tool down, the task's fixture). At run time the
    estimate is the tabulated wrench of the waypoint nearest to the *measured* gripper node
    (feature node 0, noisy): right at the holds up to the cable's swing, a staircase during the
    moves. It stands in for the learned model (``--estimator static``) until a trained run is
    available; it knows the cable's parameters, which the learned model has to learn.

    Parameters
    ----------
    waypoints : ndarray, shape (k, 3)
        Clamp positions, m.
    clamp_rotation : ndarray, shape (3, 3)
        Clamp orientation at every waypoint (world).
    fixture_pose : ndarray, shape (4, 4)
    spec : CableSpec
    node_indices : sequence of int
        Must contain 0.
    """

    def __init__(
        self,
        waypoints: np.ndarray,
        clamp_rotation: np.ndarray,
        fixture_pose: np.ndarray,
        spec: CableSpec | None = None,
        node_indices: Any = (0, 10, 25, 40),
    ) -> None:
        from cablefx.sim.static import static_wrench  # MuJoCo only when this stand-in is used

        self.node_indices = np.asarray(node_indices, int)
        hits = np.nonzero(self.node_indices == 0)[0]
        if hits.size == 0:
            raise ConfigError("StaticTableEstimator needs feature node 0 (the gripper node)")
        self._col = int(hits[0])
        self.waypoints = np.asarray(waypoints, float).reshape(-1, 3)
        table = []
        for p in self.waypoints:
            pose = np.eye(4)
            pose[:3, :3], pose[:3, 3] = clamp_rotation, p
            sol = static_wrench(spec or CableSpec(), fixture_pose, pose, strict=False)
            table.append(sol.gripper_wrench)
        self.table = np.array(table)

    def step(self, t: float, positions: np.ndarray, frame_time: float | None = None) -> np.ndarray:
        """Tabulated wrench (6,) of the waypoint nearest to measured node 0 (positions (m, 3));
        a static table has no use for the capture time ``frame_time``."""
        p0 = np.asarray(positions, float)[self._col]
        if not np.isfinite(p0).all():
            raise ConfigError("feature node 0 is missing from the measurement")
        i = int(np.argmin(np.linalg.norm(self.waypoints - p0, axis=1)))
        return self.table[i].copy()


def static_estimator_for(bench: Any) -> StaticTableEstimator:
    """The :class:`StaticTableEstimator` of a cable :class:`PositioningBench`'s task and fixture."""
    from cablefx.sim.trajectory import DOWN

    task = bench.task
    est = StaticTableEstimator(
        np.array([task.start, *task.targets]),
        DOWN,
        bench.scene.fixture_pose(),
        bench.scene.cable,
    )
    est.description = "static stand-in (static solver at the task waypoints)"
    return est

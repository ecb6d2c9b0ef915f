"""Static equilibrium of the cable alone, clamped at both ends (for users and for tests).

Statics do not depend on inertia or damping, so the solver relaxes the cable with a heavy
artificial armature, an 8 ms step and kinetic damping (all velocities are zeroed whenever the
kinetic energy stops growing): the classic dynamic-relaxation method of form finding. It stops
when the gripper wrench changes by less than ``tol`` over 20 steps and the cable is at rest.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import mujoco
import numpy as np

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError, SimulationError
from cablefx.sim.config import SimSettings
from cablefx.sim.scene import Scene, check_pose

STATIC_DT = 0.008  # s
# A stiff cable (EI ten times the default, short) can go unstable at 8 ms; the solver then starts
# over at half the step, at most this many times (statics do not depend on the step).
STATIC_RETRIES = 2
STATIC_ARMATURE_PER_SEGMENT = 8e-5  # kg·m² per segment count: top mode ~ 230 rad/s, w·dt < 2
# Weld impedance of the static solver: MuJoCo's maximum at any violation. A weld settles with a
# violation proportional to (1 - d), and the simulation's 0.99 at small violations left a floor
# of 0.03-0.3 % in the clamp force (issue 16); statics need no softness for stability.
STATIC_WELD_IMPEDANCE = 0.9999


@dataclass(frozen=True)
class StaticSolution:
    """Result of :func:`static_wrench`; unpacks as ``(gripper_wrench, fixture_wrench, nodes)``.

    Attributes
    ----------
    gripper_wrench : ndarray (6,)
        Cable on the gripper clamp, [F (N); T (N·m) about the clamp origin], world frame.
    fixture_wrench : ndarray (6,)
        Cable on the fixture clamp, same convention.
    nodes : ndarray (n_segments + 1, 3)
        Node positions, m.
    converged : bool
    steps : int
        Relaxation steps taken (in the last attempt).
    timestep : float
        Relaxation step of the attempt that returned, s: ``STATIC_DT``, or a half or a quarter of
        it when a stiff cable went unstable at the longer steps.
    qpos : ndarray (nq,) or None
        The settled joint state of the static scene: pass it as ``qpos0`` to start a nearby
        solve (same pose, slightly different cable) from here instead of from scratch.
    """

    gripper_wrench: np.ndarray
    fixture_wrench: np.ndarray
    nodes: np.ndarray
    converged: bool
    steps: int
    timestep: float = STATIC_DT
    qpos: np.ndarray | None = None

    def __iter__(self):
        return iter((self.gripper_wrench, self.fixture_wrench, self.nodes))


def clamp_frame(
    position: np.ndarray | list | tuple,
    x_axis: np.ndarray | list | tuple,
    y_hint: np.ndarray | list | tuple = (0.0, 1.0, 0.0),
) -> np.ndarray:
    """A 4×4 clamp pose for :func:`static_wrench` from where the cable leaves it.

    Parameters
    ----------
    position : array (3,)
        Clamp origin, world frame, m.
    x_axis : array (3,)
        Direction in which the cable leaves the clamp (normalised here).
    y_hint : array (3,)
        Direction the clamp's y axis should lean towards (made orthogonal to x); world x is
        used when it is nearly parallel to ``x_axis``.

    Returns
    -------
    ndarray (4, 4)
    """
    x = np.asarray(x_axis, float)
    norm = np.linalg.norm(x)
    if not np.isfinite(norm) or norm == 0:
        raise ValueError(f"x_axis must be a finite non-zero 3-vector, got {x_axis!r}")
    x = x / norm
    h = np.asarray(y_hint, float)
    if abs(h @ x) > 0.9:
        h = np.array([1.0, 0.0, 0.0])
    z = np.cross(x, h)
    z /= np.linalg.norm(z)
    y = np.cross(z, x)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, y, z], axis=1)
    t[:3, 3] = position
    return t


@lru_cache(maxsize=8)
def _static_scene(
    spec: CableSpec, n_subchains: int, twist_stride: int, hinge_order: str, weld_impedance: float
) -> Scene:
    settings = SimSettings(
        cable_armature=STATIC_ARMATURE_PER_SEGMENT * spec.n_segments,
        n_subchains=n_subchains,
        twist_stride=twist_stride,
        hinge_order=hinge_order,
    )
    scene = Scene(spec, settings, robot=None)
    scene.model.opt.timestep = STATIC_DT
    scene.model.eq_solref[:, 0] = 2 * STATIC_DT
    scene.model.eq_solimp[:, :2] = weld_impedance
    return scene


def static_wrench(
    spec: CableSpec,
    fixture_pose: np.ndarray,
    gripper_pose: np.ndarray,
    tol: float = 1e-5,
    max_steps: int = 20000,
    strict: bool = True,
    n_subchains: int = 5,
    twist_stride: int = SimSettings.twist_stride,
    hinge_order: str = SimSettings.hinge_order,
    weld_impedance: float = STATIC_WELD_IMPEDANCE,
    qpos0: np.ndarray | None = None,
) -> StaticSolution:
    """Settle the cable between two clamps and return the clamp wrenches and its shape.

    Parameters
    ----------
    spec : CableSpec
    fixture_pose, gripper_pose : ndarray (4, 4)
        World poses of the clamps; at each end the cable leaves along that clamp's +x axis.
    tol : float
        Convergence threshold on the change of the gripper wrench over 20 steps, N / N·m.
    max_steps : int
        Give up after this many relaxation steps (8 ms each; a cable that goes unstable is
        relaxed again from the start at 4, then 2 ms).
    strict : bool
        Raise :class:`SimulationError` when it does not converge (else return with
        ``converged=False``).
    n_subchains : int
        Kinematic sub-chains of the cable model.
    twist_stride : int
        Nodes between two twist hinges (:class:`~cablefx.sim.config.SimSettings`).
    hinge_order : {"alternating", "yz"}
        Order of the bending hinges (:class:`~cablefx.sim.config.SimSettings`).
    weld_impedance : float
        Impedance of the sub-chain and fixture welds at any violation, in [0.99, 0.9999]
        (MuJoCo's maximum); lower values leave the welds softer and bias the wrench.
    qpos0 : ndarray (nq,), optional
        Warm start: relax from this state (``StaticSolution.qpos`` of an earlier solve with the
        same discretisation) instead of the smooth initial shape. Near the equilibrium this
        takes far fewer steps; the answer agrees with a cold start to about ``tol``. The clamp
        and fixture poses given here still apply.

    Returns
    -------
    StaticSolution

    Notes
    -----
    Buckled configurations (a stiff cable pushed together) can have several equilibria; the one
    returned is reached by relaxing from the smooth initial shape of
    :func:`cablefx.sim.initial_shape.initial_frames`, deterministically.
    """
    fixture_pose = check_pose("fixture_pose", fixture_pose)
    gripper_pose = check_pose("gripper_pose", gripper_pose)
    if (
        not isinstance(weld_impedance, (int, float))
        or isinstance(weld_impedance, bool)
        or not 0.99 <= weld_impedance <= 0.9999
    ):
        raise ConfigError(f"weld_impedance must be in [0.99, 0.9999], got {weld_impedance!r}")
    scene = _static_scene(replace(spec), n_subchains, twist_stride, hinge_order, weld_impedance)
    if qpos0 is not None:
        qpos0 = np.asarray(qpos0, dtype=float)
        if qpos0.shape != (scene.model.nq,) or not np.all(np.isfinite(qpos0)):
            raise ConfigError(
                f"qpos0 must be a finite ({scene.model.nq},) state of this discretisation, "
                f"got shape {qpos0.shape}"
            )
    for attempt in range(STATIC_RETRIES + 1):
        dt = STATIC_DT / 2**attempt
        try:
            sol, change = _relax(scene, fixture_pose, gripper_pose, dt, tol, max_steps, qpos0)
            break
        except SimulationError as exc:  # _relax raises only when the physics blows up
            if attempt == STATIC_RETRIES:
                raise SimulationError(
                    f"static solve went unstable even at {dt * 1000:g} ms steps ({exc})"
                ) from exc
    if not sol.converged and strict:
        raise SimulationError(
            f"static solve did not converge in {max_steps} steps (last wrench change {change:.2e})"
        )
    return sol


def damped_step(model: mujoco.MjModel, data: mujoco.MjData, ke_prev: float) -> float:
    """One physics step with kinetic damping, the dynamic relaxation of :func:`static_wrench`.

    Where the kinetic energy falls (the cable passed an energy minimum along its swing) every
    velocity is zeroed, so the cable settles in tens of swings instead of ringing.

    Parameters
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
        The scene; ``data`` is stepped in place.
    ke_prev : float
        The previous step's return value (0.0 at the start).

    Returns
    -------
    float
        This step's ``qvel · qvel`` (each joint's velocity unit, squared), 0.0 where it was
        zeroed.
    """
    mujoco.mj_step(model, data)
    ke = float(data.qvel @ data.qvel)
    if ke < ke_prev:
        data.qvel[:] = 0.0
        ke = 0.0
    return ke


def _relax(
    scene: Scene,
    fixture_pose: np.ndarray,
    gripper_pose: np.ndarray,
    dt: float,
    tol: float,
    max_steps: int,
    qpos0: np.ndarray | None = None,
) -> tuple[StaticSolution, float]:
    """One dynamic-relaxation attempt at step ``dt``: the solution and the last wrench change.

    Raises SimulationError only when the physics goes unstable.
    """
    m, d = scene.model, scene.data
    m.opt.timestep = dt
    m.eq_solref[:, 0] = 2 * dt
    mujoco.mj_resetData(m, d)
    scene.set_clamp_pose(gripper_pose)
    scene.set_fixture_pose(fixture_pose)
    if qpos0 is None:
        scene.shape_cable()
    else:
        d.qpos[:] = qpos0
        mujoco.mj_forward(m, d)
    prev = scene.cable_wrench()
    ke_prev = 0.0
    converged = False
    step = 0
    for step in range(1, max_steps + 1):
        ke_prev = damped_step(m, d, ke_prev)
        if step % 20 == 0:
            scene.check_stable()
            w = scene.cable_wrench()
            if np.max(np.abs(w - prev)) < tol and np.max(np.abs(d.qvel)) < 1e-3:
                converged = True
                break
            prev = w
    mujoco.mj_forward(m, d)
    w = scene.cable_wrench()
    nodes = scene.node_positions()
    sol = StaticSolution(w, scene.fixture_wrench(), nodes, converged, step, dt, d.qpos.copy())
    return sol, float(np.max(np.abs(w - prev)))

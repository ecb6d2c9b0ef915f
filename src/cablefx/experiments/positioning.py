"""The paper's positioning benchmark ("Controller performance", Fig. 11) in the MuJoCo scene.

The gripper carries the cable end from a start pose to three targets in turn (tool pointing
down, average Cartesian speed 0.8 m/s, each target held), under joint-torque control at 1 kHz.
The scene uses torque actuation (no MuJoCo gravity compensation) and the cable's far end is
clamped in a fixed fixture. ``drsmc`` is fed the estimator's output from the feature points of a
camera at the camera's rate (``experiments.feature_sources``: a modelled camera by default, the
rendered camera chain, or the earlier σ = 5 mm, 10 Hz white noise); ``drsmc-oracle`` the
simulator's true cable wrench; ``pid`` and ``drsmc-nomodel`` nothing. See ``docs/drsmc.md``,
"Positioning benchmark".
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import mujoco
import numpy as np

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError, DataError, SimulationError
from cablefx.config.robot import UR5E, RobotSpec
from cablefx.control import make, positioning_metrics
from cablefx.control.metrics import clamp_positions
from cablefx.experiments.feature_sources import DEFAULT_SOURCE, Frame, make_feature_source
from cablefx.robot.kinematics import ik_position
from cablefx.sim.config import SimSettings
from cablefx.sim.episode import fixture_pose
from cablefx.sim.scene import Scene
from cablefx.sim.trajectory import DOWN, Q_HOME

#: The move's transient, for the RMS error "during the move": the move itself and this long
#: after the reference arrives (the overshoot and most of the cable's swing), s.
TRANSIENT_S = 0.5
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL)


class Estimator(Protocol):
    """What the benchmark needs from a cable-effect estimator."""

    node_indices: Any  # cable node indices of the feature points (0 = gripper node)

    def step(self, t: float, positions: np.ndarray, *, frame_time: float) -> np.ndarray:
        """Wrench (6,) the cable exerts on the clamp (world, N, N·m) from positions (m, 3).

        ``t`` is the tick the frame arrived at, ``frame_time`` its capture time (s; earlier by
        the camera's latency). An estimator whose ``gripper_velocity`` attribute is not
        ``"difference"`` (a ``CableEffectEstimator`` trained on the twist) is also given
        ``twist=`` (6,), the clamp twist at the capture, m/s and rad/s, world frame; one
        whose ``tool_axis`` attribute is true ``orientation=`` (3, 3), the clamp's rotation.
        """


@dataclass(frozen=True)
class PositioningTask:
    """Geometry and timing of the task (robot base frame, m, s).

    The targets lie inside the data workspace (centre (0.4, 0, 0.35), half size
    (0.15, 0.25, 0.12)); the clamp paths are 0.264, 0.328 and 0.219 m long. The fixture sits
    on the floor below the workspace centre, as in the data sets.
    """

    start: tuple[float, float, float] = (0.40, 0.10, 0.30)
    targets: tuple[tuple[float, float, float], ...] = (
        (0.45, -0.15, 0.35),
        (0.35, 0.15, 0.40),
        (0.45, 0.00, 0.28),
    )
    speed: float = 0.8  # average Cartesian clamp speed of each move, m/s
    hold: float = 5.0  # each target is held this long, s (PID settles at ~1 rad/s)
    initial_hold: float = 0.5  # at the start pose before the first move, s
    fixture: tuple[float, float, float] = (0.40, 0.0, -0.30)
    settle_time: float = 1.0  # the cable settles with the arm held rigidly before t = 0, s

    def __post_init__(self) -> None:
        if not (self.speed > 0 and self.hold > 0.2 and self.initial_hold >= 0):
            raise ConfigError("task speed must be > 0, hold > 0.2 s (the steady window)")


@dataclass
class Reference:
    """Joint reference at the control rate, and where each move starts and ends.

    Attributes
    ----------
    t : ndarray, shape (N,)
        s.
    q, qd, qdd : ndarray, shape (N, 6)
        rad, rad/s, rad/s².
    pos : ndarray, shape (N, 3)
        Clamp position of ``q`` (forward kinematics), m.
    segments : list of dict
        Per target: ``t_move``, ``t_arrive``, ``t_end`` (s), ``start``, ``target`` (3,) m,
        ``length`` (m, path length of the move), ``q_target`` (6,).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    pos: np.ndarray
    segments: list[dict[str, Any]]
    q_start: np.ndarray


def _pose(p: Any) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = DOWN, p
    return t


def build_reference(task: PositioningTask, dt: float = 0.001, robot: RobotSpec = UR5E) -> Reference:
    """Minimum-jerk joint moves between the IK solutions of the start and the targets.

    Each move lasts ``path length / task.speed``, the path length being that of the clamp along
    the joint-space move (so its average Cartesian speed is ``task.speed``).
    """
    qs, prev = [], Q_HOME
    for p in (task.start, *task.targets):
        q, ok = ik_position(_pose(p), prev, robot, tol=1e-10, max_iter=500)
        if not ok:
            raise ConfigError(f"positioning target {p} is not reachable with the tool down")
        qs.append(q)
        prev = q
    s_grid = np.linspace(0.0, 1.0, 201)
    sm = 10 * s_grid**3 - 15 * s_grid**4 + 6 * s_grid**5
    pieces, segments, t0 = [], [], 0.0
    n0 = int(round(task.initial_hold / dt))
    pieces.append((np.tile(qs[0], (n0, 1)), np.zeros((n0, 6)), np.zeros((n0, 6))))
    t0 = n0 * dt
    for i in range(len(task.targets)):
        qa, qb = qs[i], qs[i + 1]
        path = clamp_positions(qa + np.outer(sm, qb - qa), robot)
        length = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
        n_move = int(round(length / task.speed / dt))
        T = n_move * dt
        tau = np.arange(n_move) / n_move
        s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
        sd = (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
        sdd = (60 * tau - 180 * tau**2 + 120 * tau**3) / T**2
        dq = qb - qa
        n_hold = int(round(task.hold / dt))
        pieces.append((qa + np.outer(s, dq), np.outer(sd, dq), np.outer(sdd, dq)))
        pieces.append((np.tile(qb, (n_hold, 1)), np.zeros((n_hold, 6)), np.zeros((n_hold, 6))))
        segments.append(
            {
                "t_move": t0,
                "t_arrive": t0 + T,
                "t_end": t0 + T + (n_hold - 1) * dt,
                "start": path[0],
                "target": path[-1],
                "length": length,
                "q_target": qb,
            }
        )
        t0 += T + n_hold * dt
    q = np.concatenate([p[0] for p in pieces])
    qd = np.concatenate([p[1] for p in pieces])
    qdd = np.concatenate([p[2] for p in pieces])
    t = np.arange(len(q)) * dt
    return Reference(t, q, qd, qdd, clamp_positions(q, robot), segments, qs[0])


@dataclass
class Run:
    """One controller on one scene: time series at 1 kHz and per-target metrics.

    Attributes
    ----------
    t : (N,) s;  pos : (N, 3) clamp position, m;  error_mm : (N,) distance to the reference
    clamp position, mm;  tau : (N, 6) applied torque, N·m;  q : (N, 6) rad;
    wrench : (N, 6) wrench held by the controller's feedforward input (NaN: none), N, N·m;
    metrics : list of dict per target;  wall_s, cpu_s : cost of the loop, s.
    """

    controller: str
    cable: bool
    t: np.ndarray
    pos: np.ndarray
    error_mm: np.ndarray
    tau: np.ndarray
    q: np.ndarray
    wrench: np.ndarray
    metrics: list[dict[str, float]] = field(default_factory=list)
    wall_s: float = 0.0
    cpu_s: float = 0.0
    #: (arrival tick time, capture time, positions (m, 3)) per frame, when recorded
    measurements: list[tuple[float, float, np.ndarray]] = field(default_factory=list)
    skipped_estimates: int = 0  # estimator frames that gave no (finite) wrench
    frames: int = 0  # feature frames handed to the estimator


def _estimate(estimator: Estimator, t: float, frame: Frame, twist_of: bool) -> np.ndarray:
    """The estimator's wrench (6,) for a camera frame; all NaN for an unusable frame.

    The frame's capture time goes with it (``frame_time``: the estimator differences over
    capture times) and, for a twist-trained estimator (``twist_of``), the twist read with it."""
    kw: dict[str, Any] = {"frame_time": frame.capture_time}
    if twist_of:
        kw["twist"] = frame.twist
    if getattr(estimator, "tool_axis", False):  # a tool-axis run: the clamp's orientation too
        kw["orientation"] = frame.orientation
    try:
        w = np.asarray(estimator.step(t, frame.positions, **kw), float)
    except DataError:
        w = np.full(6, np.nan)  # the estimator's "unusable frame"
    if w.shape != (6,):
        raise ConfigError(f"estimator output must have shape (6,), got {w.shape}")
    return w


class PositioningBench:
    """Builds the scene once per cable setting, settles it once, runs controllers from there.

    Parameters
    ----------
    task : PositioningTask
    cable : bool
        Include the cable (else robot and gripper only).
    settings : SimSettings
    source : str or feature source
        Where ``drsmc``'s feature points come from (``experiments.feature_sources``): a name
        ("model", the default: the modelled 30 Hz camera; "white": σ = 5 mm, 10 Hz, 10 %
        dropped; "rendered": the rendered camera chain) or a source object.
    source_params : dict, optional
        Constructor parameters of a source given by name.
    feature_nodes : sequence of int, optional
        The estimator's feature nodes: needed by a source that puts marker cubes into the
        scene ("rendered"), which the scene is then built with (for every controller).
    """

    def __init__(
        self,
        task: PositioningTask | None = None,
        cable: bool = True,
        settings: SimSettings | None = None,
        spec: CableSpec | None = None,
        source: Any = DEFAULT_SOURCE,
        source_params: dict[str, Any] | None = None,
        feature_nodes: Any = None,
    ) -> None:
        self.task = task or PositioningTask()
        self.settings = settings or SimSettings()
        self.cable = cable
        self.dt = self.settings.timestep
        if isinstance(source, str):
            source = make_feature_source(source, **(source_params or {}))
        elif source_params:
            raise ConfigError("source_params go with a source given by name, not an object")
        if not callable(getattr(source, "poll", None)):
            raise ConfigError(f"a feature source needs start() and poll(); got {source!r}")
        self.source = source
        spec = spec or CableSpec()
        extra: dict[str, Any] = {}
        if cable and getattr(source, "needs_camera_scene", False):
            if feature_nodes is None:
                raise ConfigError(
                    f"the {source.name!r} feature source needs the estimator's feature nodes "
                    "(a trained run, not an estimator factory) to place its marker cubes"
                )
            extra = source.scene_kwargs(feature_nodes, spec.n_segments + 1)
        self.scene = Scene(spec, self.settings, UR5E, actuation="torque", with_cable=cable, **extra)
        self.ref = build_reference(self.task, self.dt)
        self._settle()

    def _settle(self) -> None:
        s, m, d = self.scene, self.scene.model, self.scene.data
        mujoco.mj_resetData(m, d)
        s.set_robot_state(self.ref.q_start)
        mujoco.mj_forward(m, d)
        if self.cable:
            s.set_fixture_pose(fixture_pose(s, np.asarray(self.task.fixture), 0.0))
            s.shape_cable()
            # The arm is held rigidly (state reset every step) while the cable comes to rest,
            # so every controller starts from the same settled cable.
            for _ in range(int(round(self.task.settle_time / self.dt))):
                mujoco.mj_step(m, d)
                s.set_robot_state(self.ref.q_start)
            s.check_stable()
        self._qpos, self._qvel = d.qpos.copy(), d.qvel.copy()
        # mj_resetData also resets the mocap bodies: keep the fixture pose.
        self._mocap = d.mocap_pos.copy(), d.mocap_quat.copy()

    def run(
        self,
        name: str,
        estimator: Estimator | None = None,
        seed: int = 0,
        record_measurements: bool = False,
        **params: Any,
    ) -> Run:
        """Run controller ``name`` over the task; ``estimator`` is required for ``drsmc``."""
        ctrl = make(name, dt=self.dt, **params)
        wants = ctrl.wants_wrench if self.cable else None
        if ctrl.wants_wrench == "estimate" and estimator is None:
            raise ConfigError(f"controller {name!r} needs an estimator (a trained run)")
        s, m, d = self.scene, self.scene.model, self.scene.data
        self._restore_settled()
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            raise SimulationError("initial state is non-finite (NaN or inf in qpos/qvel)")
        if wants == "estimate":
            mujoco.mj_forward(m, d)  # the source checks its nodes against a consistent state
            self.source.start(s, estimator.node_indices, seed)
            if callable(getattr(estimator, "reset", None)):
                estimator.reset()  # a fresh stream: no frames from an earlier run
        # A twist-trained estimator needs the gripper twist with each frame: the robot's
        # encoders know it; here the scene's clamp body velocity is that reading.
        twist_of = getattr(estimator, "gripper_velocity", "difference") != "difference"
        try:
            return self._loop(name, ctrl, wants, estimator, twist_of, record_measurements)
        finally:
            if wants == "estimate" and callable(getattr(self.source, "close", None)):
                self.source.close()

    def _loop(
        self, name: str, ctrl: Any, wants: Any, estimator: Any, twist_of: bool, record: bool
    ) -> Run:
        """The 1 kHz loop: split MuJoCo step, feature frames when they arrive, controller."""
        s, m, d = self.scene, self.scene.model, self.scene.data
        qadr, dadr = s.robot_qpos_index, s.robot_dof_index
        clamp, ref, source, n = s.clamp_body_id, self.ref, self.source, len(self.ref.t)
        pos, tau_log, q_log = np.empty((n, 3)), np.empty((n, 6)), np.empty((n, 6))
        w_log, held = np.full((n, 6), np.nan), np.full(6, np.nan)
        meas: list[tuple[float, float, np.ndarray]] = []
        skipped = frames = 0
        ctrl.reset()
        wall0, cpu0 = time.perf_counter(), time.process_time()
        for k in range(n):
            tk = float(ref.t[k])
            # Split step: positions/velocities at t_k first, then the torque computed from them.
            mujoco.mj_step1(m, d)
            q, qd = d.qpos[qadr], d.qvel[dadr]
            if not (np.isfinite(q).all() and np.isfinite(qd).all()):
                raise SimulationError(f"robot state became non-finite at t = {tk:.3f} s")
            state: dict[str, Any] = {"q": q, "qd": qd}
            if wants == "truth":
                # Acceleration-stage sensors hold the previous step's value: a 1 ms old truth.
                held = s.cable_wrench()
                state["cable_wrench"], state["wrench_time"] = held, tk
            elif wants == "estimate" and (frame := source.poll(k, tk)) is not None:
                frames += 1
                if record:
                    meas.append((tk, frame.capture_time, frame.positions.copy()))
                w = _estimate(estimator, tk, frame, twist_of)
                if np.isfinite(w).all():
                    # The estimate describes the cable when the frame was captured.
                    held = w
                    state["cable_wrench"], state["wrench_time"] = w, frame.capture_time
                else:
                    skipped += 1  # keep the previous estimate
            tau = ctrl.update(tk, state, {"q": ref.q[k], "qd": ref.qd[k], "qdd": ref.qdd[k]})
            d.ctrl[:6] = tau
            pos[k], tau_log[k], q_log[k], w_log[k] = d.xpos[clamp], tau, q, held
            mujoco.mj_step2(m, d)
            if k % 100 == 99:
                s.check_stable()
                # MuJoCo silently resets a non-finite state; refuse to go on from a reset.
                if any(d.warning[w].number for w in _BAD_STATE):
                    raise SimulationError(f"robot state became non-finite by t = {tk:.3f} s")
        run = Run(
            name,
            self.cable,
            ref.t,
            pos,
            np.linalg.norm(pos - ref.pos, axis=1) * 1e3,
            tau_log,
            q_log,
            w_log,
            wall_s=time.perf_counter() - wall0,
            cpu_s=time.process_time() - cpu0,
            measurements=meas,
            skipped_estimates=skipped,
            frames=frames,
        )
        run.metrics = self.metrics(run)
        return run

    def _restore_settled(self) -> None:
        """Back to the state ``_settle`` left: the arm at rest at the start, the cable settled."""
        m, d = self.scene.model, self.scene.data
        mujoco.mj_resetData(m, d)
        d.qpos[:], d.qvel[:] = self._qpos, self._qvel
        d.mocap_pos[:], d.mocap_quat[:] = self._mocap

    def metrics(self, run: Run) -> list[dict[str, float]]:
        """Per-target metrics: steady error (last 0.2 s), settling after arrival (0.1 mm band),
        overshoot, RMS tracking error over move + hold and during the move (to
        ``TRANSIENT_S`` after arrival), mm / s."""
        out = []
        for i, seg in enumerate(self.ref.segments):
            pm = positioning_metrics(
                run.t,
                run.pos,
                seg["target"],
                seg["t_move"],
                seg["t_end"],
                start=seg["start"],
                ref_pos=self.ref.pos,
                t_arrive=seg["t_arrive"],
                transient=TRANSIENT_S,
            )
            settle = pm.settling_time_s - (seg["t_arrive"] - seg["t_move"])
            out.append(
                {
                    "target": i + 1,
                    "steady_error_mm": pm.steady_error_mm,
                    "settling_time_s": max(0.0, settle) if np.isfinite(settle) else float("nan"),
                    "overshoot_mm": pm.overshoot_mm,
                    "rms_error_mm": pm.rms_error_mm,
                    "rms_move_mm": pm.rms_move_mm,
                    "max_abs_tau_ratio": float(
                        np.max(np.abs(run.tau) / UR5E.torque_limit[None, :])
                    ),
                }
            )
        return out

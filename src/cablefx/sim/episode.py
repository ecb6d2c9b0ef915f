"""One data-generation episode: a chaotic trajectory, the robot's servo, recording at 20 Hz.

With a :class:`cablefx.sim.camera.CameraConfig` the scene carries the marker cubes (their mass
on the cable) and a fixed camera; each record then also holds the latest camera frame's
measurement (``CAMERA_FEATURES`` of :mod:`cablefx.sim.schema`).
"""

from __future__ import annotations

import time
from functools import lru_cache

import mujoco
import numpy as np

from cablefx.config.errors import ConfigError, SimulationError
from cablefx.config.robot import UR5E
from cablefx.sim.config import INITIAL_TWISTS, SimConfig
from cablefx.sim.initial_shape import end_twist, initial_frames, stub_roll
from cablefx.sim.motions import (
    BUILTIN_FAMILIES,
    choose_family,
    describe,
    episode_region,
    get_trajectory,
)
from cablefx.sim.scene import Scene
from cablefx.sim.schema import CAMERA_FEATURES, FEATURES, EpisodeResult, frame_shape

#: Evaluate the sensors on every physics step instead of only before each record (slower; the
#: recorded data are the same, which tests/sim/test_episode.py checks by switching this on).
SENSORS_EVERY_STEP = False
_NO_SENSORS = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


@lru_cache(maxsize=2)
def _scene(cable, settings, camera=None) -> Scene:  # compiled once per process and configuration
    if camera is None:
        return Scene(cable, settings, UR5E)
    bad = [i for i in camera.nodes if not 0 < i < cable.n_segments]
    if bad:
        raise ConfigError(
            f"camera nodes {bad} are not interior nodes of the cable (1..{cable.n_segments - 1})"
        )
    return Scene(cable, settings, UR5E, markers=camera.cubes(), camera=camera.spec())


#: Trajectory draws per episode: one that leaves the reach (a tilted tool near the edge of the
#: box) is redrawn from the episode's own generator, so the data set stays deterministic.
ATTEMPTS = 3


class CameraEpisode:
    """``run_episode`` with the camera and/or a custom trajectory generator: a picklable
    ``episode_fn`` for the data generator.

    Parameters
    ----------
    camera : CameraConfig, optional
    trajectory : Trajectory, optional
        Used for every episode instead of the families of ``config.trajectory.motions``.
    """

    def __init__(self, camera=None, trajectory=None) -> None:
        self.camera = camera
        self.trajectory = trajectory

    def __call__(self, config: SimConfig, index: int) -> EpisodeResult:
        return run_episode(config, index, camera=self.camera, trajectory=self.trajectory)


def episode_trajectory(config: SimConfig, index: int, trajectory=None):
    """The joint reference of episode ``index`` and the draws it was made from (no physics).

    Returns
    -------
    traj : JointTrajectory
    speed : float
        Requested mean clamp speed, m/s.
    rng : numpy.random.Generator
        The episode's generator, after the trajectory's draws (the fixture draws follow).
    attempts : int
        Trajectory draws it took (see ``ATTEMPTS``).

    Raises
    ------
    SimulationError
        No draw of ``ATTEMPTS`` could be built.
    """
    rng = np.random.default_rng([config.seed, index])
    traj_cfg, dt = config.trajectory, config.sim.timestep
    lo, hi = traj_cfg.speed_range
    speed = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    if trajectory is None:
        name = choose_family(traj_cfg, rng)
        gen = get_trajectory(name)
    else:
        gen, name = trajectory, getattr(trajectory, "name", describe(trajectory)["name"])
    # the episode's sub-box of the workspace: built-in families only (a custom generator keeps
    # the configured box, its geometry is its own)
    builtin = trajectory is None and name in BUILTIN_FAMILIES
    region = episode_region(traj_cfg, rng) if builtin else traj_cfg
    legacy = traj_cfg.orientation == "orbit"  # old data sets: one draw, as they were made
    for attempt in range(1, 2 if legacy else ATTEMPTS + 1):
        try:
            traj = gen(region, config.episode_duration, speed, rng, dt=dt)
            break
        except SimulationError:
            if legacy or attempt == ATTEMPTS:
                raise
    traj.motion = {**traj.motion, "family": name}  # the name it was drawn by
    if region is not traj_cfg:
        traj.motion["region"] = {"center": list(region.center), "half_size": list(region.half_size)}
    return traj, speed, rng, attempt


def _roll(a: float) -> np.ndarray:
    """Rotation about the local x axis by ``a`` rad."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def fixture_pose(
    scene: Scene, position: np.ndarray, twist: float, rule: str = "fixed"
) -> np.ndarray:
    """Fixture clamp pose: +x up, rolled about the vertical by ``rule`` and ``twist``.

    Parameters
    ----------
    scene : Scene
        The scene, with the gripper clamp already placed (its pose fixes the cable's start).
    position : ndarray, shape (3,)
        Fixture clamp position, world frame, m.
    twist : float
        Roll about the vertical, rad, beyond what ``rule`` sets.
    rule : {"fixed", "untwisted"}
        ``FixtureConfig.initial_twist``. ``"fixed"``: the fixture keeps its world orientation
        (roll ``twist`` only; the initial cable holds the twist its geometry implies).
        ``"untwisted"``: the roll also cancels the twist the gripper clamp's frame arrives with,
        parallel-transported along the initial shape (``initial_shape.end_twist``), so the
        initial cable is untwisted but for ``twist``; this pose turns with the scene.

    Returns
    -------
    ndarray, shape (4, 4)
        World pose of the fixture clamp.
    """
    if rule not in INITIAL_TWISTS:
        raise ConfigError(f"initial twist rule must be one of {list(INITIAL_TWISTS)}, got {rule!r}")
    pose = np.eye(4)
    pose[:3, :3] = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    pose[:3, 3] = position
    grip, length, n = scene.clamp_pose(), scene.cable.length, scene.cable.n_segments
    if rule == "fixed":
        # Computed as every data set before session 12 was, bit for bit: the residual measured
        # on initial_frames' stub, into which the twist is already spread, is ~0 (1e-7 rad),
        # so this is the roll ``twist`` (docs/cable_model.md, "The initial twist").
        phi = stub_roll(initial_frames(grip, pose, length, n)[2], pose)
        pose[:3, :3] = pose[:3, :3] @ _roll(-phi + twist)
        return pose
    # Rolling the fixture by a takes a off the transported twist, so a = that twist.
    phi = end_twist(grip, pose, length, n)
    pose[:3, :3] = pose[:3, :3] @ _roll(phi + twist)
    return pose
    phi = end_twist(grip, pose, length, n)
    pose[:3, :3] = pose[:3, :3] @ _roll(phi + twist)
    return pose


def run_episode(config: SimConfig, index: int, camera=None, trajectory=None) -> EpisodeResult:
    """Simulate episode ``index`` of a data set; deterministic given (config.seed, index).

    Parameters
    ----------
    config : SimConfig
    index : int
    camera : CameraConfig, optional
        Also record the camera measurement (renders off-screen: set ``MUJOCO_GL=egl`` on a
        machine without a display). The trajectory and fixture draws are the same as without.
    trajectory : Trajectory, optional
        A custom generator (``cablefx.sim.motions.Trajectory``) instead of the configured
        families.

    Raises
    ------
    SimulationError
        When the physics goes unstable, or the trajectory cannot be built.
    """
    wall0 = time.perf_counter()
    fix_cfg, sim = config.fixture, config.sim
    traj, speed, rng, attempts = episode_trajectory(config, index, trajectory)
    fixture_pos = np.asarray(fix_cfg.center) + np.asarray(fix_cfg.half_size) * rng.uniform(-1, 1, 3)
    twist = float(rng.uniform(-fix_cfg.twist_range, fix_cfg.twist_range))

    scene = _scene(config.cable, sim, camera)
    m, d = scene.model, scene.data
    mujoco.mj_resetData(m, d)
    scene.set_robot_state(traj.q[0])
    mujoco.mj_kinematics(m, d)
    fixture = fixture_pose(scene, fixture_pos, twist, fix_cfg.initial_twist)
    scene.set_fixture_pose(fixture)
    scene.shape_cable()
    d.ctrl[:6], d.ctrl[6:] = traj.q[0], 0.0
    # The force/torque sensors (and the post-constraint pass they need) are evaluated only on
    # the step before each record: the recorded values are bit-identical, 4 % less per step.
    sensors_on = int(m.opt.disableflags)
    sensors_off = sensors_on if SENSORS_EVERY_STEP else sensors_on | _NO_SENSORS
    n_settle = int(round(sim.settle_time / sim.timestep))
    if n_settle:
        m.opt.disableflags = sensors_off
        try:
            scene.step(n_settle)
        finally:
            m.opt.disableflags = sensors_on
    d.time = 0.0

    every = sim.steps_per_record
    n_frames = len(traj.t) // every
    n_nodes = config.cable.n_nodes
    out = {k: np.empty((n_frames, *frame_shape(k, n_nodes))) for k in FEATURES}
    cam = None
    if camera is not None:
        from cablefx.sim.camera import CameraRecorder

        cam = CameraRecorder(scene, camera, sim.timestep, every, n_frames)
        m_pts = len(camera.nodes)
        out.update(
            {k: np.empty((n_frames, *frame_shape(k, n_nodes, m_pts))) for k in CAMERA_FEATURES}
        )
    try:
        for f in range(n_frames):
            base = f * every
            m.opt.disableflags = sensors_off
            for k in range(every):
                if k == every - 1:
                    m.opt.disableflags = sensors_on
                d.ctrl[:6] = traj.q[base + k]
                d.ctrl[6:] = traj.qd[base + k]
                mujoco.mj_step(m, d)
                if cam is not None:
                    cam.after_step(base + k + 1)
            scene.check_stable()
            _record(scene, out, f, traj.q[base + every - 1])
            if cam is not None:
                cam.record(out, f)
    finally:
        m.opt.disableflags = sensors_on
        if cam is not None:
            cam.close()
    if not all(np.all(np.isfinite(out[k])) for k in FEATURES):
        raise SimulationError("non-finite values in the recorded episode")
    speeds = np.linalg.norm(out["clamp_twist"][:, :3], axis=1)
    meta = {
        "index": index,
        "seed": config.seed,
        "requested_speed": speed,
        "motion": {**traj.motion, "seed": [config.seed, index], "attempts": attempts},
        "mean_speed": float(speeds.mean()),
        "time_scale": traj.time_scale,
        "fixture_position": fixture_pos.tolist(),
        "fixture_twist": twist,
        "duration": n_frames / sim.record_hz,
        "n_frames": n_frames,
        "physics_steps": n_frames * every + n_settle,
        "wall_time": time.perf_counter() - wall0,
    }
    if cam is not None:
        meta.update(cam.totals.meta())
    return EpisodeResult(out, meta)


def _record(scene: Scene, out: dict[str, np.ndarray], f: int, q_ref: np.ndarray) -> None:
    d = scene.data
    pose = scene.clamp_pose()
    out["time"][f] = d.time
    out["node_pos"][f] = scene.node_positions()
    out["node_vel"][f] = scene.node_velocities()
    out["wrench"][f] = scene.cable_wrench()
    out["fixture_wrench"][f] = scene.fixture_wrench()
    out["wrist_wrench"][f] = scene.wrist_wrench()
    out["clamp_pos"][f] = pose[:3, 3]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, pose[:3, :3].ravel())
    out["clamp_quat"][f] = quat
    out["clamp_twist"][f] = scene.clamp_twist()
    out["q"][f] = scene.q
    out["qd"][f] = scene.qd
    out["tau"][f] = scene.joint_torques()
    out["q_ref"][f] = q_ref

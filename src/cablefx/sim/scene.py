"""The physics: a compiled MuJoCo scene with named accessors (as dm_control's Physics).

Tasks and trajectories live elsewhere (``episode.py``, ``trajectory.py``); this module knows only
bodies, joints and sensors.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError, SimulationError
from cablefx.config.robot import RobotSpec
from cablefx.sim.config import SimSettings
from cablefx.sim.initial_shape import initial_frames
from cablefx.sim.mjcf import scene_xml, segment_bounds
from cablefx.sim.named import NamedData


def _quat_wxyz(r: np.ndarray) -> np.ndarray:
    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return np.array([w, x, y, z])


def _pose(pos: np.ndarray, mat9: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = mat9.reshape(3, 3)
    t[:3, 3] = pos
    return t


def check_pose(name: str, pose: np.ndarray) -> np.ndarray:
    """Validate a 4x4 homogeneous transform; returns it as float array."""
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (4, 4):
        raise ConfigError(f"{name} must be a (4, 4) homogeneous transform, got shape {pose.shape}")
    if not np.all(np.isfinite(pose)):
        raise ConfigError(f"{name} contains NaN or inf")
    r = pose[:3, :3]
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise ConfigError(f"{name} rotation part is not a proper rotation matrix")
    return pose


class Scene:
    """UR5e (or a bare mocap clamp) holding a segmented cable whose far end sits in a fixture.

    Parameters
    ----------
    cable : CableSpec
    settings : SimSettings
    robot : RobotSpec or None
        ``None`` builds the cable-only scene of the static solver.
    actuation : {"servo", "torque"}
        "servo": position/velocity servos with gravity compensation (``ctrl[:6]`` = q_ref,
        ``ctrl[6:]`` = qd_ref; data generation). "torque": joint-torque motors without gravity
        compensation (``ctrl`` = tau, N·m, limited to the torque limits; see :meth:`apply_torque`).
    with_cable : bool
        False: robot and gripper only (cable accessors then raise, ``cable_wrench`` is zero).
    markers : cablefx.perception.MarkerCubes, optional
        Marker cubes on interior nodes (their mass is added to the cable's).
    camera : cablefx.perception.CameraSpec, optional
        A fixed camera named "camera" (render with :class:`cablefx.sim.camera.SceneCamera`).

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    named : NamedData
        MuJoCo arrays by element name: ``named.qpos["j1"]``, ``named.xpos["clamp"]``,
        ``named.sensordata["cable_force"]`` (see ``cablefx.sim.named`` and
        docs/cable_model.md).
    """

    def __init__(
        self,
        cable: CableSpec,
        settings: SimSettings,
        robot: RobotSpec | None = None,
        *,
        actuation: str = "servo",
        with_cable: bool = True,
        markers=None,
        camera=None,
    ):
        self.cable, self.settings, self.robot = cable, settings, robot
        self.actuation, self.with_cable = actuation, with_cable
        self.markers, self.camera = markers, camera
        self.xml = scene_xml(cable, settings, robot, actuation, with_cable, markers, camera)
        if markers is None:
            self.model = mujoco.MjModel.from_xml_string(self.xml)
        else:
            from cablefx.sim.camera import marker_assets

            self.model = mujoco.MjModel.from_xml_string(self.xml, marker_assets(markers)[1])
        self.data = mujoco.MjData(self.model)
        m = self.model
        n = cable.n_segments

        def bid(name: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)

        self._node_bodies = np.array([bid(f"seg{i}") for i in range(n)] + [bid("stub")])
        self._clamp_body = bid("clamp")
        self._fixture_mocap = m.body_mocapid[bid("fixture")]
        self._clamp_mocap = m.body_mocapid[self._clamp_body] if robot is None else -1
        self._cable_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "cable_clamp")
        self._fixture_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "fixture_clamp")
        self._wrist_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "wrist_ft")

        def sadr(name: str) -> int:
            return m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)]

        self._s_cf, self._s_ct = sadr("cable_force"), sadr("cable_torque")
        if with_cable:
            self._s_ff, self._s_ft = sadr("fixture_force"), sadr("fixture_torque")
        if robot is not None:
            self._s_wf, self._s_wt = sadr("wrist_force"), sadr("wrist_torque")
            self._robot_qadr = np.array(
                [
                    m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i + 1}")]
                    for i in range(6)
                ]
            )
            self._robot_dadr = np.array(
                [
                    m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"j{i + 1}")]
                    for i in range(6)
                ]
            )
        self._rootid = m.body_rootid[self._node_bodies]
        self._bounds = segment_bounds(n, settings.n_subchains)
        self.named = NamedData(m, self.data)
        # Handed out by the index properties below: read-only, so no caller can corrupt them.
        self._node_bodies.flags.writeable = False
        if robot is not None:
            self._robot_qadr.flags.writeable = False
            self._robot_dadr.flags.writeable = False

    # ------------------------------------------------------------------ indices
    # For hot loops that index ``data`` themselves (the split mj_step1/mj_step2 of the
    # controllers): read-only arrays, so a caller cannot corrupt the scene's bookkeeping.
    @property
    def robot_qpos_index(self) -> np.ndarray:
        """Indices (6,) of the robot joints j1..j6 in ``data.qpos``."""
        self._need_robot()
        return self._robot_qadr

    @property
    def robot_dof_index(self) -> np.ndarray:
        """Indices (6,) of the robot joints j1..j6 in ``data.qvel`` (and every dof array)."""
        self._need_robot()
        return self._robot_dadr

    @property
    def clamp_body_id(self) -> int:
        """Body id of the gripper's cable clamp (row of ``data.xpos``, ``data.xmat``)."""
        return int(self._clamp_body)

    @property
    def node_body_ids(self) -> np.ndarray:
        """Body ids (n_segments + 1,) of the cable nodes, gripper end first (rows of ``xpos``)."""
        self._need_cable()
        return self._node_bodies

    # ------------------------------------------------------------------ accessors
    def _need_cable(self) -> None:
        if not self.with_cable:
            raise ConfigError("this scene was built without the cable")

    def _need_robot(self) -> None:
        if self.robot is None:
            raise ConfigError("the cable-only scene has no robot joints")

    def node_positions(self) -> np.ndarray:
        """Cable node positions (n_segments + 1, 3), world frame, m."""
        self._need_cable()
        return self.data.xpos[self._node_bodies].copy()

    def node_velocities(self) -> np.ndarray:
        """Cable node velocities (n_segments + 1, 3), world frame, m/s."""
        self._need_cable()
        d = self.data
        cvel = d.cvel[self._node_bodies]  # [omega, v] at the tree's subtree centre of mass
        lever = d.xpos[self._node_bodies] - d.subtree_com[self._rootid]
        return cvel[:, 3:] + np.cross(cvel[:, :3], lever)

    def _site_wrench(self, site: int, f_adr: int, t_adr: int) -> np.ndarray:
        # MuJoCo's force/torque sensors give the force the child body exerts on its parent... we
        # rotate to world; the sign convention is pinned down by tests/sim/test_static.py.
        r = self.data.site_xmat[site].reshape(3, 3)
        s = self.data.sensordata
        return np.concatenate([r @ s[f_adr : f_adr + 3], r @ s[t_adr : t_adr + 3]])

    def cable_wrench(self) -> np.ndarray:
        """Wrench (6,) the cable exerts on the gripper clamp: [F (N); T (N·m) about the clamp
        origin], world frame (the paper's F_c)."""
        return -self._site_wrench(self._cable_site, self._s_cf, self._s_ct)

    def fixture_wrench(self) -> np.ndarray:
        """Wrench (6,) the cable exerts on the fixture clamp, [F; T about its origin], world."""
        self._need_cable()
        return self._site_wrench(self._fixture_site, self._s_ff, self._s_ft)

    def wrist_wrench(self) -> np.ndarray:
        """Wrist F/T sensor (6,): what gripper and cable load the flange with, world frame."""
        if self.robot is None:
            raise ConfigError("the cable-only scene has no wrist sensor")
        return -self._site_wrench(self._wrist_site, self._s_wf, self._s_wt)

    def clamp_pose(self) -> np.ndarray:
        """World pose (4, 4) of the gripper's cable clamp."""
        d = self.data
        return _pose(d.xpos[self._clamp_body], d.xmat[self._clamp_body])

    def fixture_pose(self) -> np.ndarray:
        """World pose (4, 4) of the fixture clamp."""
        i = self._fixture_mocap
        t = np.eye(4)
        q = self.data.mocap_quat[i]
        t[:3, :3] = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()
        t[:3, 3] = self.data.mocap_pos[i]
        return t

    def clamp_twist(self) -> np.ndarray:
        """Clamp twist (6,) [v (m/s); omega (rad/s)] at the clamp origin, world frame.

        The same twist a robot reports as ``cablefx.robot.jacobian(q) @ qd``. (``mjOBJ_XBODY``:
        with ``mjOBJ_BODY`` MuJoCo gives the velocity at the body's inertial frame, which for
        the clamp lies 0.15 m from its origin; data sets before ``clamp_twist_point`` was
        recorded in info.json hold that velocity.)"""
        res = np.zeros(6)
        mujoco.mj_objectVelocity(
            self.model, self.data, mujoco.mjtObj.mjOBJ_XBODY, self._clamp_body, res, 0
        )
        return np.concatenate([res[3:], res[:3]])

    @property
    def q(self) -> np.ndarray:
        """Robot joint positions (6,), rad."""
        return self.data.qpos[self._robot_qadr].copy()

    @property
    def qd(self) -> np.ndarray:
        """Robot joint velocities (6,), rad/s."""
        return self.data.qvel[self._robot_dadr].copy()

    def joint_torques(self) -> np.ndarray:
        """Actuator torques (6,) applied at the robot joints (servo + gravity compensation), N·m."""
        return self.data.qfrc_actuator[self._robot_dadr].copy()

    # ------------------------------------------------------------------ setters
    def set_fixture_pose(self, pose: np.ndarray) -> None:
        """Move the fixture clamp (4, 4 world pose)."""
        pose = check_pose("fixture_pose", pose)
        self.data.mocap_pos[self._fixture_mocap] = pose[:3, 3]
        self.data.mocap_quat[self._fixture_mocap] = _quat_wxyz(pose[:3, :3])

    def set_clamp_pose(self, pose: np.ndarray) -> None:
        """Move the gripper clamp (cable-only scene)."""
        if self.robot is not None:
            raise ConfigError("set the robot's joints, not the clamp, when a robot holds the cable")
        pose = check_pose("gripper_pose", pose)
        self.data.mocap_pos[self._clamp_mocap] = pose[:3, 3]
        self.data.mocap_quat[self._clamp_mocap] = _quat_wxyz(pose[:3, :3])

    def follow_clamp(self, poses: list[np.ndarray] | np.ndarray, every: int = 1) -> np.ndarray:
        """Drive the gripper clamp (cable-only scene) along ``poses``, one physics step each.

        Parameters
        ----------
        poses : sequence of ndarray (4, 4)
            Clamp poses, world frame, m, one per physics step (``settings.timestep`` apart).
        every : int
            Record the cable wrench after every ``every``-th step.

        Returns
        -------
        ndarray, shape (len(poses) // every, 6)
            :meth:`cable_wrench` [F (N); T (N·m)] at the recorded steps.
        """
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ConfigError(f"every must be an int >= 1, got {every!r}")
        out = []
        for k, pose in enumerate(poses):
            self.set_clamp_pose(pose)
            mujoco.mj_step(self.model, self.data)
            if k % every == every - 1:
                out.append(self.cable_wrench().copy())
        self.check_stable()
        return np.array(out).reshape(-1, 6)

    def apply_torque(self, tau: np.ndarray) -> None:
        """Command joint torques (6,), N·m, for the next steps (torque actuation only).

        MuJoCo clips them to the motors' ctrlrange (the UR5e torque limits).
        """
        if self.actuation != "torque":
            raise ConfigError("apply_torque needs a scene built with actuation='torque'")
        self.data.ctrl[:6] = tau

    def set_robot_state(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Set the robot's joint positions (rad) and velocities (rad/s)."""
        self.data.qpos[self._robot_qadr] = q
        self.data.qvel[self._robot_dadr] = 0.0 if qd is None else qd

    def _set_hinges(self, tag: str, rel: np.ndarray) -> np.ndarray:
        """Set node ``tag``'s hinges to the relative rotation ``rel`` (3, 3) as far as they can;
        returns the rotation they realise. A node without a twist hinge realises ``rel``'s
        tangent (x axis) exactly and passes the twist on to the next twist node."""
        m, d = self.model, self.data

        def qadr(name: str) -> int:
            j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name + tag)
            return -1 if j < 0 else int(m.jnt_qposadr[j])

        tx, by, bz = qadr("tx"), qadr("by"), qadr("bz")
        # Bending hinges in either order (SimSettings.hinge_order); qpos order = chain order.
        yz = by < bz
        first, second = (by, bz) if yz else (bz, by)
        if tx >= 0:
            angles = Rotation.from_matrix(rel).as_euler("XYZ" if yz else "XZY")
            realised = rel
        else:
            # rel = Ry(b) Rz(c) Rx(twist) (or Rz Ry): the tangent rel[:, 0] fixes both angles.
            u = rel[:, 0]
            if yz:
                c = float(np.arcsin(np.clip(u[1], -1.0, 1.0)))
                b = float(np.arctan2(-u[2], u[0]))
                angles = (0.0, b, c)
            else:
                b = float(np.arcsin(np.clip(-u[2], -1.0, 1.0)))
                c = float(np.arctan2(u[1], u[0]))
                angles = (0.0, c, b)
            realised = Rotation.from_euler("YZ" if yz else "ZY", angles[1:]).as_matrix()
        for adr, a in zip((tx, first, second), angles, strict=True):
            if adr >= 0:
                d.qpos[adr] = a
        ax = qadr("ax")
        if ax >= 0:
            d.qpos[ax] = 0.0
        return realised

    def shape_cable(self) -> None:
        """Put the cable in a smooth shape between the current clamp and fixture poses, at rest.

        Call after placing the robot (or clamp) and the fixture; then let the physics settle.
        """
        self._need_cable()
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        grip = self.clamp_pose()
        nodes, rots, stub = initial_frames(
            grip, self.fixture_pose(), self.cable.length, self.cable.n_segments
        )
        roots = {a for a, _ in self._bounds[1:]}
        prev = grip[:3, :3]
        for i in range(self.cable.n_segments):
            if i in roots:
                j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"root{i}")
                adr = m.jnt_qposadr[j]
                frame = prev @ self._set_hinges(f"g{i}", prev.T @ rots[i])
                d.qpos[adr : adr + 3] = nodes[i]
                d.qpos[adr + 3 : adr + 7] = _quat_wxyz(frame)
            else:
                frame = prev @ self._set_hinges(str(i), prev.T @ rots[i])
            prev = frame
        self._set_hinges("end", prev.T @ stub)
        cable_dofs = np.ones(m.nv, dtype=bool)
        if self.robot is not None:
            cable_dofs[self._robot_dadr] = False
        d.qvel[cable_dofs] = 0.0
        mujoco.mj_forward(m, d)

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps; raise SimulationError if the physics blows up."""
        mujoco.mj_step(self.model, self.data, nstep=n)
        self.check_stable()

    def check_stable(self) -> None:
        """Raise SimulationError on NaN/inf state or runaway accelerations."""
        d = self.data
        warn = d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
        if (
            warn
            or not np.all(np.isfinite(d.qpos))
            or np.max(np.abs(d.qacc)) > self.settings.max_qacc
        ):
            raise SimulationError(
                f"physics went unstable at t = {d.time:.3f} s "
                f"(max |qacc| = {np.max(np.abs(d.qacc)):.3g})"
            )

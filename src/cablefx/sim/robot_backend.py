"""The simulator's UR5e as a :class:`cablefx.robot.interface.RobotInterface` ("mujoco").

The scene's wrist F/T sensor (site ``wrist_ft`` at the flange, gripper body origin) is read in
its own frame, as a real sensor reports it, with optional Gaussian noise and bias; the TCP is
the gripper's cable clamp. ``wait_period`` advances the physics by one control period, so a
loop written against the interface runs unchanged here and on a robot (docs/robot_loop.md).
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np

from cablefx.config.cable import CableSpec
from cablefx.config.errors import ConfigError
from cablefx.config.ranges import SEED
from cablefx.config.robot import UR5E
from cablefx.robot.dynamics import gravity_torque
from cablefx.robot.interface import (
    FREQUENCY,
    FT_NOISE,
    HOLD_TIME,
    RobotError,
    RobotState,
    joint_vector,
)
from cablefx.sim.config import SimSettings
from cablefx.sim.episode import fixture_pose
from cablefx.sim.scene import Scene
from cablefx.sim.trajectory import Q_HOME

#: Integral gain of the servo hold, 1/s: MuJoCo's position servo is a PD that sags under the
#: cable's load (~8 mrad at the wrist); UR's servoJ holds its target, so the backend integrates
#: the position error once per period (5/s: well below the servo's kp/kv ≈ 25/s).
SERVO_KI = 5.0
_MAX_INTEGRAL = 0.05  # rad

#: Default fixture clamp position, robot base frame, m (the data sets' fixture box centre).
FIXTURE_POSITION = (0.4, 0.0, -0.3)


def _vec3(name: str, value: Any) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be 3 finite numbers, got {value!r}")
    return a


class MujocoRobot:
    """The UR5e of the MuJoCo scene behind the robot interface.

    Parameters
    ----------
    scene : Scene, optional
        A scene with the robot; default: one built from ``cable``, ``settings`` and
        ``actuation``, placed at ``q0`` with the cable shaped to a fixture at
        ``fixture_position`` and settled for ``settle`` s.
    cable : CableSpec, optional
        Default ``CableSpec()``. Ignored with ``scene``.
    settings : SimSettings, optional
    actuation : {"servo", "torque"}
        "servo": ``servo_j`` sets the position servos (with gravity compensation of the arm
        and gripper); "torque": ``command_torque`` drives the joint motors.
    with_cable : bool
        False: robot and gripper only (the payload calibration poses).
    q0 : array_like, shape (6,)
        Initial joint angles, rad (default the data sets' home pose).
    fixture_position : array_like, shape (3,)
        Fixture clamp position, world frame, m (untwisted cable, +x up).
    settle : float
        Seconds of physics after shaping the cable, so that a loop starts at rest.
    frequency : float
        Control frequency, Hz; its period must be a whole number of physics steps.
    force_noise, torque_noise : float
        Standard deviation of the F/T reading's noise per sample and component, N and N·m.
    force_bias, torque_bias : array_like, shape (3,)
        Constant offsets of the reading, sensor frame, N and N·m.
    seed : int
        Seed of the noise.
    """

    def __init__(
        self,
        scene: Scene | None = None,
        *,
        cable: CableSpec | None = None,
        settings: SimSettings | None = None,
        actuation: str = "servo",
        with_cable: bool = True,
        q0: Any = Q_HOME,
        fixture_position: Any = FIXTURE_POSITION,
        settle: float = 5.0,
        frequency: float = 500.0,
        force_noise: float = 0.0,
        torque_noise: float = 0.0,
        force_bias: Any = (0.0, 0.0, 0.0),
        torque_bias: Any = (0.0, 0.0, 0.0),
        seed: int = 0,
    ) -> None:
        q0 = joint_vector("q0", q0, limit=2 * np.pi)
        noise = (FT_NOISE.check("force_noise (N)", force_noise),
                 FT_NOISE.check("torque_noise (N·m)", torque_noise))  # fmt: skip
        HOLD_TIME.check("settle (s)", settle)
        FREQUENCY.check("frequency (Hz)", frequency)
        self.bias = np.concatenate(
            [_vec3("force_bias", force_bias), _vec3("torque_bias", torque_bias)]
        )
        if scene is None:
            scene = Scene(cable or CableSpec(), settings or SimSettings(), UR5E,
                          actuation=actuation, with_cable=with_cable)  # fmt: skip
        elif scene.robot is None:
            raise ConfigError("MujocoRobot needs a scene with the robot (robot=UR5E)")
        self.scene = scene
        steps = round(1.0 / (float(frequency) * scene.settings.timestep))
        if steps < 1 or abs(steps * scene.settings.timestep * frequency - 1) > 1e-9:
            raise ConfigError(
                f"frequency {frequency!r} Hz: the period must be a whole number of physics "
                f"steps of {scene.settings.timestep} s"
            )
        self.steps_per_tick, self.period = steps, steps * scene.settings.timestep
        self.noise = np.repeat(noise, 3)
        self._rng = np.random.default_rng(SEED.check("seed", seed))
        m = scene.model
        self._site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "wrist_ft")
        self._ft = scene.named.sensordata.index(["wrist_force", "wrist_torque"])
        self._qi, self._di = scene.robot_qpos_index, scene.robot_dof_index
        self._target = q0.copy()
        self._tick, self._last_servo_tick = 0, -2  # periods stepped; the last servo_j's period
        self._integral = np.zeros(6)  # rad, see SERVO_KI
        self._closed = False
        self._place(q0, _vec3("fixture_position", fixture_position), settle)

    def _place(self, q0: np.ndarray, fixture: np.ndarray, settle: float) -> None:
        s = self.scene
        mujoco.mj_resetData(s.model, s.data)
        s.set_robot_state(q0)
        mujoco.mj_kinematics(s.model, s.data)
        if s.with_cable:
            s.set_fixture_pose(fixture_pose(s, fixture, 0.0))
            s.shape_cable()
        self._hold(q0)
        mujoco.mj_forward(s.model, s.data)
        for _ in range(int(round(settle / self.period))):
            self.wait_period()

    def _hold(self, q: np.ndarray) -> None:
        d = self.scene.data
        if self.scene.actuation == "servo":
            d.ctrl[:6], d.ctrl[6:] = q, 0.0
        else:
            d.ctrl[:6] = gravity_torque(q, UR5E)  # the arm's own weight; the cable is not held

    # -- the interface -------------------------------------------------------------------------
    def read(self) -> RobotState:
        """State now; the F/T reading in the sensor frame, noise and bias added."""
        self._check_open()
        s, d = self.scene, self.scene.data
        # MuJoCo's sensor gives the flange's wrench on the gripper in the site frame; the
        # reading is the opposite one, the tool side's load on the sensor.
        wrench = -d.sensordata[self._ft] + self.bias
        if self.noise.any():
            wrench = wrench + self._rng.normal(0.0, self.noise)
        pose = np.eye(4)
        pose[:3, :3] = d.site_xmat[self._site].reshape(3, 3)
        pose[:3, 3] = d.site_xpos[self._site]
        return RobotState(float(d.time), d.qpos[self._qi].copy(), d.qvel[self._di].copy(),
                          s.clamp_pose(), s.clamp_twist(), wrench, pose)  # fmt: skip

    def servo_j(self, q: Any) -> None:
        """Position target (6,), rad; the velocity target is the step from the previous tick's
        target over one period (zero when the previous tick sent none: no kick on the first)."""
        q = joint_vector("servo_j target", q, limit=2 * np.pi)
        self._check_open()
        if self.scene.actuation != "servo":
            raise ConfigError("servo_j needs actuation='servo'; this scene has joint-torque motors")
        d = self.scene.data
        follows = self._last_servo_tick == self._tick - 1
        d.ctrl[:6], d.ctrl[6:] = q, (q - self._target) / self.period if follows else 0.0
        self._target, self._last_servo_tick = q, self._tick

    def command_torque(self, tau: Any) -> None:
        """Joint torques (6,), N·m, within the UR5e limits (no gravity compensation added)."""
        tau = joint_vector("command_torque", tau, limit=UR5E.torque_limit)
        self._check_open()
        if self.scene.actuation != "torque":
            raise ConfigError("command_torque needs actuation='torque'; this scene has servos")
        self.scene.apply_torque(tau)

    def wait_period(self) -> None:
        """Advance the physics by one control period."""
        self._check_open()
        if self.scene.actuation == "servo":
            d = self.scene.data
            err = self._target - d.qpos[self._qi]
            self._integral = np.clip(self._integral + SERVO_KI * self.period * err,
                                     -_MAX_INTEGRAL, _MAX_INTEGRAL)  # fmt: skip
            d.ctrl[:6] = self._target + self._integral
        self.scene.step(self.steps_per_tick)
        self._tick += 1

    def stop(self) -> None:
        """Hold the current joint angles (servo), or the arm's gravity torque (torque)."""
        self._check_open()
        q = self.scene.data.qpos[self._qi].copy()
        self._target = q
        self._hold(q)

    def close(self) -> None:
        """Mark the backend closed; later calls raise ``RobotError``."""
        self._closed = True

    # -- simulator extras ----------------------------------------------------------------------
    def move_to(self, q: Any, settle: float = 2.0) -> None:
        """Put the arm at ``q`` (rad) at rest and let it settle ``settle`` s (calibration poses).

        With the cable, it is reshaped between the new clamp pose and the fixture first.
        """
        q = joint_vector("q", q, limit=2 * np.pi)
        HOLD_TIME.check("settle (s)", settle)
        self._check_open()
        s = self.scene
        s.set_robot_state(q)
        if s.with_cable:
            s.shape_cable()
        self._target = q
        self._hold(q)
        mujoco.mj_forward(s.model, s.data)
        for _ in range(max(1, int(round(settle / self.period)))):
            self.wait_period()

    def feature_points(self, nodes: Any) -> np.ndarray:
        """Positions (len(nodes), 3), world, m, of cable nodes: the markers a camera would see."""
        self._check_open()
        return self.scene.node_positions()[np.asarray(nodes, dtype=int)]

    def true_cable_wrench(self) -> np.ndarray:
        """The simulator's cable wrench (6,) on the clamp, world axes (the ``wrench`` column)."""
        return self.scene.cable_wrench()

    def _check_open(self) -> None:
        if self._closed:
            raise RobotError("this MujocoRobot was closed")

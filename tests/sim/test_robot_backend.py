"""The robot backends in the simulator: the wrist reading, the payload calibration against the
true cable wrench, and the ur_rtde backend driven through a fake RTDE made of the scene."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cablefx.config.errors import ConfigError, DataError
from cablefx.robot.interface import RobotError, RobotInterface, make_robot
from cablefx.robot.payload import (
    PayloadParams,
    cable_wrench_from_wrist,
    calibration_poses,
    identify_payload,
)
from cablefx.robot.rtde_backend import RTDERobot
from cablefx.sim.robot_backend import MujocoRobot
from cablefx.sim.trajectory import Q_HOME

POSES = calibration_poses(Q_HOME)  # six static poses, the wrist turned about three axes
#: The sensor of the acceptance check: sigma 0.2 N per force sample; torque noise proportional,
#: sigma_T = sigma_F × 0.05 m = 0.01 N·m (a Robotiq FT 300's ratio of torque to force noise),
#: plus a bias, which the identification must find.
SENSOR = dict(force_noise=0.2, torque_noise=0.01, force_bias=(0.5, -0.3, 0.8),
              torque_bias=(0.02, -0.01, 0.015))  # fmt: skip
SAMPLES = 200  # averaged per static pose: 0.4 s at 500 Hz


def _average(robot, n: int = SAMPLES):
    """Mean wrist reading over n ticks at rest, and the last state."""
    acc = np.zeros(6)
    for _ in range(n):
        state = robot.read()
        acc += state.wrist_wrench
        robot.wait_period()
    return acc / n, state


def _calibrate(robot) -> tuple:
    rots, readings = [], []
    for q in POSES:
        robot.move_to(q, settle=0.3)
        w, state = _average(robot)
        rots.append(state.sensor_pose[:3, :3])
        readings.append(w)
    return identify_payload(np.array(rots), np.array(readings))


def test_the_backend_is_a_registered_robot_interface():
    robot = make_robot("mujoco", with_cable=False, settle=0.0)
    assert isinstance(robot, RobotInterface)
    with pytest.raises(ConfigError, match="valid:.*mujoco.*ur_rtde"):
        make_robot("kuka")


def test_reading_is_the_world_wrist_wrench_in_the_sensor_frame():
    robot = MujocoRobot(with_cable=True, settle=0.5)
    s = robot.read()
    r = s.sensor_pose[:3, :3]
    world = np.concatenate([r @ s.wrist_wrench[:3], r @ s.wrist_wrench[3:]])
    np.testing.assert_allclose(world, robot.scene.wrist_wrench(), atol=1e-9)
    np.testing.assert_allclose(s.tcp_pose, robot.scene.clamp_pose(), atol=1e-12)
    np.testing.assert_allclose(s.q, Q_HOME, atol=0.02)


def test_payload_from_six_noisy_poses_gives_the_true_cable_wrench_at_rest(capsys):
    fit = _calibrate(MujocoRobot(with_cable=False, settle=0.2, seed=1, **SENSOR))
    gripper = MujocoRobot(with_cable=False, settle=0.0).scene.robot.gripper
    assert fit.params.mass == pytest.approx(gripper.mass, abs=0.01)
    np.testing.assert_allclose(fit.params.com, gripper.com, atol=0.002)
    np.testing.assert_allclose(fit.params.force_bias, SENSOR["force_bias"], atol=0.05)
    robot = MujocoRobot(settle=6.0, seed=2, **SENSOR)  # the cable, settled to rest
    est, true = np.zeros(6), np.zeros(6)
    for _ in range(SAMPLES):
        s = robot.read()
        est += cable_wrench_from_wrist(s.wrist_wrench, s.sensor_pose, s.tcp_pose[:3, 3],
                                       fit.params) / SAMPLES  # fmt: skip
        true += robot.true_cable_wrench() / SAMPLES
        robot.wait_period()
    df, dt = np.linalg.norm(est[:3] - true[:3]), np.linalg.norm(est[3:] - true[3:])
    with capsys.disabled():
        print(f"\n  payload: m = {fit.params.mass:.4f} ± {fit.mass_std:.4f} kg; cable wrench "
              f"from the wrist at rest: |dF| = {df:.4f} N, |dT| = {dt:.5f} N·m "
              f"(|F| = {np.linalg.norm(true[:3]):.2f} N)")  # fmt: skip
    assert df < 0.1 and dt < 0.02


def test_backend_refuses_bad_commands_without_changing_the_scene():
    robot = MujocoRobot(with_cable=False, settle=0.0)
    ctrl = robot.scene.data.ctrl.copy()
    with pytest.raises(DataError, match="NaN"):
        robot.servo_j([0, 0, 0, 0, 0, np.nan])
    with pytest.raises(DataError, match=r"\(6,\)"):
        robot.servo_j([0, 0, 0])
    with pytest.raises(ConfigError, match="actuation='torque'"):
        robot.command_torque(np.zeros(6))
    np.testing.assert_array_equal(robot.scene.data.ctrl, ctrl)
    with pytest.raises(ConfigError, match="whole number"):
        MujocoRobot(with_cable=False, settle=0.0, frequency=300.0)
    robot.close()
    with pytest.raises(RobotError, match="closed"):
        robot.read()


def test_servo_j_moves_the_arm():
    robot = MujocoRobot(with_cable=False, settle=0.0)
    target = Q_HOME + np.array([0, 0, 0, 0, 0, 0.1])
    for _ in range(250):
        robot.servo_j(target)
        robot.wait_period()
    assert robot.read().q[5] == pytest.approx(target[5], abs=0.01)


# -- ur_rtde against a fake RTDE made of the simulated scene ---------------------------------
class FakeReceive:
    """RTDEReceiveInterface's getters, read from a MujocoRobot as a UR controller reports them:
    TCP pose as [x, y, z, rx, ry, rz] and the TCP force in base axes at the TCP (with the
    installation payload at 0 kg, so nothing is compensated)."""

    def __init__(self, sim: MujocoRobot) -> None:
        self.sim = sim

    def getActualQ(self):
        return self.sim.read().q.tolist()

    def getActualQd(self):
        return self.sim.read().qd.tolist()

    def getActualTCPPose(self):
        t = self.sim.read().tcp_pose
        return [*t[:3, 3], *Rotation.from_matrix(t[:3, :3]).as_rotvec()]

    def getActualTCPSpeed(self):
        return self.sim.read().tcp_twist.tolist()

    def getActualTCPForce(self):
        s = self.sim.read()
        r, o, p = s.sensor_pose[:3, :3], s.sensor_pose[:3, 3], s.tcp_pose[:3, 3]
        f, t = r @ s.wrist_wrench[:3], r @ s.wrist_wrench[3:]
        return [*f, *(t + np.cross(o - p, f))]

    def getTimestamp(self):
        return self.sim.read().t


class FakeControl:
    """RTDEControlInterface's commands, applied to the MujocoRobot; waitPeriod steps it."""

    def __init__(self, sim: MujocoRobot, torque: bool = False) -> None:
        self.sim, self.calls = sim, []
        if torque:
            self.directTorque = lambda tau, friction_comp: self._call("directTorque", tau)

    def _call(self, name, *args):
        self.calls.append((name, args))
        if name == "servoJ":
            self.sim.servo_j(args[0])
        elif name == "directTorque":
            self.sim.command_torque(args[0])
        return True

    def servoJ(self, q, speed, acceleration, time, lookahead_time, gain):
        return self._call("servoJ", q, speed, acceleration, time, lookahead_time, gain)

    def initPeriod(self):
        return len(self.calls)

    def waitPeriod(self, t_start):
        self.sim.wait_period()

    def servoStop(self):
        self._call("servoStop")

    def speedStop(self):
        self._call("speedStop")


def _rtde(sim: MujocoRobot, torque: bool = False) -> tuple[RTDERobot, FakeControl]:
    control = FakeControl(sim, torque)
    return make_robot("ur_rtde", receive=FakeReceive(sim), control=control), control


def test_rtde_backend_reads_the_scene_and_feeds_the_decoupling():
    robot, _ = _rtde(MujocoRobot(with_cable=False, settle=0.2))
    assert isinstance(robot, RobotInterface)
    rots, readings = [], []
    for q in POSES:
        robot.receive.sim.move_to(q, settle=0.3)
        s = robot.read()
        rots.append(s.sensor_pose[:3, :3])
        readings.append(s.wrist_wrench)
    fit = identify_payload(np.array(rots), np.array(readings))
    # the TCP frame is this backend's sensor frame: the com is seen from the clamp
    gripper = robot.receive.sim.scene.robot.gripper
    assert fit.params.mass == pytest.approx(gripper.mass, abs=1e-3)
    sim = MujocoRobot(settle=6.0)
    robot, _ = _rtde(sim)
    s = robot.read()
    np.testing.assert_allclose(s.tcp_pose, sim.scene.clamp_pose(), atol=1e-9)
    np.testing.assert_allclose(s.q, sim.read().q)
    est = cable_wrench_from_wrist(s.wrist_wrench, s.sensor_pose, s.tcp_pose[:3, 3], fit.params)
    np.testing.assert_allclose(est, sim.true_cable_wrench(), atol=2e-3)


def test_rtde_servo_j_moves_the_scene_and_torque_needs_the_firmware():
    sim = MujocoRobot(with_cable=False, settle=0.0)
    robot, control = _rtde(sim)
    target = Q_HOME + np.array([0, 0, 0, 0, 0.1, 0])
    for _ in range(250):
        robot.servo_j(target)
        robot.wait_period()
    assert robot.read().q[4] == pytest.approx(target[4], abs=0.01)
    name, args = control.calls[-1]
    assert name == "servoJ" and args[3] == pytest.approx(robot.period) and args[5] == 300.0
    with pytest.raises(ConfigError, match="directTorque"):
        robot.command_torque(np.zeros(6))
    n = len(control.calls)
    with pytest.raises(DataError, match="limits"):
        robot.servo_j(np.full(6, 10.0))
    assert len(control.calls) == n  # a refused target is never sent
    robot.stop()
    assert [c[0] for c in control.calls[-2:]] == ["servoStop", "speedStop"]
    torque_sim = MujocoRobot(with_cable=False, settle=0.0, actuation="torque")
    robot, control = _rtde(torque_sim, torque=True)
    robot.command_torque(np.full(6, 1.0))
    np.testing.assert_allclose(torque_sim.scene.data.ctrl[:6], 1.0)


def test_rtde_without_the_package_names_the_extra(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_rtde(name, *args, **kwargs):
        if name.startswith("rtde_"):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_rtde)
    with pytest.raises(ConfigError, match=r"cablefx\[ur\]"):
        RTDERobot("192.168.0.2")
    with pytest.raises(ConfigError, match="host"):
        RTDERobot()


def test_payload_params_from_a_fit_feed_json(tmp_path):
    fit = _calibrate(MujocoRobot(with_cable=False, settle=0.2, seed=3, **SENSOR))
    path = fit.params.save(tmp_path / "payload.json")
    assert PayloadParams.load(path) == fit.params


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"frequency": "fast"}, "frequency"),
        ({"settle": -1.0}, "settle"),
        ({"force_noise": float("nan")}, "force_noise"),
        ({"seed": -3}, "seed"),
        ({"q0": [0.0] * 5}, r"\(6,\)"),
    ],
)
def test_backend_options_are_checked(kwargs, match):
    with pytest.raises((ConfigError, DataError), match=match):
        MujocoRobot(**{"with_cable": False, "settle": 0.0, **kwargs})


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"frequency": 5000.0}, "frequency"), ({"gain": 50.0}, "gain"),
     ({"lookahead_time": "x"}, "lookahead_time")],
)  # fmt: skip
def test_rtde_options_are_checked(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        RTDERobot(receive=object(), control=object(), **kwargs)

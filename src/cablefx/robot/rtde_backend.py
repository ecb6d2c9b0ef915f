"""A Universal Robots e-Series arm through ur_rtde (optional extra: ``pip install cablefx[ur]``).

``RTDERobot`` wraps ``rtde_receive.RTDEReceiveInterface`` (``getActualQ``, ``getActualQd``,
``getActualTCPPose``, ``getActualTCPSpeed``, ``getActualTCPForce``, ``getTimestamp``) and
``rtde_control.RTDEControlInterface`` (``servoJ(q, speed, acceleration, time,
lookahead_time, gain)``, ``directTorque`` where the firmware has it, ``servoStop``,
``speedStop``, ``initPeriod`` / ``waitPeriod``). Both objects can be injected, so a test can
drive the backend with a fake (tests/sim/test_robot_backend.py) without the package.

Frames. UR reports ``getActualTCPForce`` in *base* axes, at the TCP, already compensated for
the payload set in the installation. This backend rotates it into the TCP frame and reports
the TCP frame as the "sensor" frame (``sensor_pose = tcp_pose``), so
:func:`cablefx.robot.payload.cable_wrench_from_wrist` applies unchanged: with the installation
payload at 0 kg it identifies the whole gripper, with the payload set it finds only the
residual (docs/robot_loop.md, "UR specifics").
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.ranges import Range
from cablefx.config.robot import UR5E
from cablefx.robot.interface import (
    FREQUENCY,
    RobotError,
    RobotState,
    joint_vector,
    pose_from_rotvec,
)

#: ur_rtde's documented servoJ ranges: lookahead time, s, and proportional gain.
LOOKAHEAD = Range(0.03, 0.2, "s")
GAIN = Range(100.0, 2000.0)


def _import_rtde() -> tuple[Any, Any]:
    try:
        import rtde_control
        import rtde_receive
    except ImportError as e:
        raise ConfigError(
            f"the ur_rtde backend needs the ur_rtde package ({e}); install the optional extra: "
            "pip install 'cablefx[ur]'"
        ) from None
    return rtde_receive, rtde_control


def _vec(value: Any, n: int, what: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise RobotError(f"the robot reported {what} that is not {n} finite numbers: {value!r}")
    return a


class RTDERobot:
    """:class:`cablefx.robot.interface.RobotInterface` for a UR arm over RTDE.

    Parameters
    ----------
    host : str, optional
        Robot IP address; needed unless both ``receive`` and ``control`` are given.
    receive, control : object, optional
        Ready ``RTDEReceiveInterface`` / ``RTDEControlInterface`` (or stand-ins with the
        same methods); ``control=None`` with a ``host`` connects one, with ``read_only=True``
        none is made (then commands raise).
    frequency : float
        Control frequency, Hz (500 on e-Series; 1 to 1000).
    lookahead_time : float
        servoJ lookahead, s, in [0.03, 0.2].
    gain : float
        servoJ proportional gain, in [100, 2000].
    base_pose : ndarray, shape (4, 4), optional
        World pose of the robot base (identity: world = base).
    read_only : bool
        Do not connect a control interface.
    """

    def __init__(
        self,
        host: str | None = None,
        *,
        receive: Any = None,
        control: Any = None,
        frequency: float = 500.0,
        lookahead_time: float = 0.1,
        gain: float = 300.0,
        base_pose: Any = None,
        read_only: bool = False,
    ) -> None:
        FREQUENCY.check("frequency (Hz)", frequency)
        LOOKAHEAD.check("lookahead_time (s)", lookahead_time)
        GAIN.check("gain", gain)
        need_control = control is None and not read_only
        if receive is None or need_control:
            if not host:
                raise ConfigError("RTDERobot needs host=... (or receive= and control= objects)")
            mod_r, mod_c = _import_rtde()
            receive = receive or mod_r.RTDEReceiveInterface(host, float(frequency))
            if need_control:
                control = mod_c.RTDEControlInterface(host, float(frequency))
        self.receive, self.control = receive, control
        self.period = 1.0 / float(frequency)
        self.lookahead_time, self.gain = float(lookahead_time), float(gain)
        self.base_pose = np.eye(4) if base_pose is None else np.asarray(base_pose, dtype=float)
        if self.base_pose.shape != (4, 4) or not np.all(np.isfinite(self.base_pose)):
            raise ConfigError("base_pose must be a finite (4, 4) transform")
        self._t_start = None
        self._closed = False

    # -- reading -------------------------------------------------------------------------------
    def read(self) -> RobotState:
        """The latest RTDE sample as a :class:`RobotState` (world = ``base_pose`` @ base)."""
        self._check_open()
        r = self.receive
        q = _vec(r.getActualQ(), 6, "joint positions")
        qd = _vec(r.getActualQd(), 6, "joint velocities")
        tcp = self.base_pose @ pose_from_rotvec(r.getActualTCPPose())
        rb = self.base_pose[:3, :3]
        speed = _vec(r.getActualTCPSpeed(), 6, "a TCP speed")
        twist = np.concatenate([rb @ speed[:3], rb @ speed[3:]])
        ft = _vec(r.getActualTCPForce(), 6, "a TCP force")
        # base axes at the TCP → TCP axes at the TCP (the "sensor" frame of this backend)
        rt = tcp[:3, :3].T @ rb
        wrench = np.concatenate([rt @ ft[:3], rt @ ft[3:]])
        stamp = getattr(r, "getTimestamp", None)
        t = float(stamp()) if stamp is not None else time.monotonic()
        return RobotState(t, q, qd, tcp, twist, wrench, tcp)

    # -- commands ------------------------------------------------------------------------------
    def _need_control(self, what: str) -> Any:
        self._check_open()
        if self.control is None:
            raise RobotError(f"{what}: this RTDERobot is read-only (no control interface)")
        return self.control

    def servo_j(self, q: Any) -> None:
        """``servoJ(q, 0, 0, period, lookahead_time, gain)`` (speed and acceleration are unused
        by ur_rtde); q (6,) rad, checked before anything is sent."""
        q = joint_vector("servo_j target", q, limit=2 * np.pi)
        c = self._need_control("servo_j")
        ok = c.servoJ(q.tolist(), 0.0, 0.0, self.period, self.lookahead_time, self.gain)
        if ok is False:
            raise RobotError("servoJ was refused by the robot (is the control script running?)")

    def command_torque(self, tau: Any, friction_comp: bool = True) -> None:
        """``directTorque(tau, friction_comp)``: needs ur_rtde with direct torque control and
        PolyScope 5.23 / 10.10 or later; tau (6,) N·m within the UR5e torque limits."""
        tau = joint_vector("command_torque", tau, limit=UR5E.torque_limit)
        c = self._need_control("command_torque")
        direct = getattr(c, "directTorque", None)
        if direct is None:
            raise ConfigError(
                "this ur_rtde control interface has no directTorque (it needs a ur_rtde with "
                "direct torque control and PolyScope >= 5.23); command with servo_j instead"
            )
        if direct(tau.tolist(), bool(friction_comp)) is False:
            raise RobotError("directTorque was refused by the robot")

    def wait_period(self) -> None:
        """``waitPeriod`` of the tick that ``initPeriod`` began; then begin the next one."""
        c = self._need_control("wait_period")
        if self._t_start is not None:
            c.waitPeriod(self._t_start)
        self._t_start = c.initPeriod()

    def zero_ft_sensor(self) -> None:
        """``zeroFtSensor()``: zero UR's force reading (tool still, nothing touching it)."""
        self._need_control("zero_ft_sensor").zeroFtSensor()

    def stop(self) -> None:
        """``servoStop()`` then ``speedStop()``."""
        c = self._need_control("stop")
        c.servoStop()
        c.speedStop()
        self._t_start = None

    def close(self) -> None:
        """Stop the control script and disconnect both interfaces (idempotent)."""
        if self._closed:
            return
        self._closed = True
        for obj, names in ((self.control, ("stopScript", "disconnect")),
                           (self.receive, ("disconnect",))):  # fmt: skip
            for name in names:
                fn = getattr(obj, name, None) if obj is not None else None
                if fn is not None:
                    fn()

    def _check_open(self) -> None:
        if self._closed:
            raise RobotError("this RTDERobot was closed")

"""Joint-space PID with nominal gravity compensation (the industrial baseline)."""

from __future__ import annotations

from typing import Any

import numpy as np

from cablefx.config.robot import UR5E, RobotSpec
from cablefx.robot.dynamics import dynamics_terms, gravity_torque

from .base import Controller, as_reference, as_state, check_nonnegative

#: Pose whose joint-space inertia the gains are tuned on: elbow up, tool down.
TUNING_POSE = np.array([0.0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0.0])


def pid_gains(
    inertia: np.ndarray, bandwidth: float, zeta: float, integral_pole: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pole-placement PID gains for decoupled joints ``I qdd = tau``.

    The closed loop ``I s³ + Kd s² + Kp s + Ki`` is placed at
    ``(s² + 2 ζ ω s + ω²)(s + ω_i)``.

    Parameters
    ----------
    inertia : ndarray, shape (6,)
        Effective joint inertias, kg·m².
    bandwidth, zeta, integral_pole : float
        ω (rad/s), ζ (-), ω_i (rad/s).

    Returns
    -------
    kp, ki, kd : ndarray, shape (6,)
        N·m/rad, N·m/(rad·s), N·m·s/rad.
    """
    w, wi = bandwidth, integral_pole
    kd = inertia * (2 * zeta * w + wi)
    kp = inertia * (w * w + 2 * zeta * w * wi)
    ki = inertia * w * w * wi
    return kp, ki, kd


class PID(Controller):
    """``tau = g(q) + Kp e + Ki ∫e + Kd ė``, saturated, with clamping anti-windup.

    Parameters
    ----------
    bandwidth : float
        Closed-loop natural frequency ω of the dominant pair, rad/s.
    zeta : float
        Damping ratio of the dominant pair.
    integral_pole : float
        ω_i, rad/s.  Kept well below ω, as industrial tunings do, so that point-to-point moves
        do not overshoot; the price is a slow recovery from a sustained load.
    integral_limit : float
        Largest integral torque, as a fraction of each joint's torque limit.
    tuning_pose : ndarray, shape (6,)
        Pose whose diagonal of M(q) gives the per-joint inertias used for tuning.
    gravity_compensation : bool
        Add the nominal model's g(q).
    integrate_in_motion : bool
        If False (default), a joint's integrator is frozen while its reference moves (the
        "integral only at standstill" option of servo drives), so the lag of a move does not
        wind it up and it only acts on the hold error.
    """

    name = "pid"

    def __init__(
        self,
        robot: RobotSpec = UR5E,
        dt: float = 0.001,
        bandwidth: float = 40.0,
        zeta: float = 1.0,
        integral_pole: float = 1.0,
        integral_limit: float = 0.3,
        tuning_pose: np.ndarray = TUNING_POSE,
        gravity_compensation: bool = True,
        integrate_in_motion: bool = False,
        torque_limit: np.ndarray | None = None,
    ) -> None:
        super().__init__(robot, dt, torque_limit)
        check_nonnegative("pid", bandwidth=bandwidth, zeta=zeta, integral_pole=integral_pole)
        inertia = np.diag(dynamics_terms(tuning_pose, None, robot).mass).copy()
        self.kp, self.ki, self.kd = pid_gains(inertia, bandwidth, zeta, integral_pole)
        self.integral_max = integral_limit * self.torque_limit
        self.gravity_compensation = gravity_compensation
        self.integrate_in_motion = integrate_in_motion
        self.reset()

    def reset(self) -> None:
        self.integral = np.zeros(6)  # ∫e dt, rad·s
        self._prev_ref: np.ndarray | None = None

    def update(self, t: float, state: Any, reference: Any) -> np.ndarray:
        self._check_time(t)
        st, ref = as_state(state), as_reference(reference)
        e = ref.q - st.q
        ed = (np.zeros(6) if ref.qd is None else ref.qd) - st.qd
        if self.gravity_compensation:
            tau_ff = gravity_torque(st.q, self.robot, check=False)
        else:
            tau_ff = np.zeros(6)
        pd = tau_ff + self.kp * e + self.kd * ed
        # Clamping anti-windup: integrate only where the output is not saturated, or where the
        # error would pull it back out of saturation.
        trial = self.integral + e * self.dt
        tau_trial = pd + self.ki * trial
        limit = self.torque_limit
        winding = ((tau_trial > limit) & (e > 0)) | ((tau_trial < -limit) & (e < 0))
        if not self.integrate_in_motion:
            moving = np.zeros(6, dtype=bool) if ref.qd is None else np.abs(ref.qd) > 1e-9
            if self._prev_ref is not None:
                moving |= np.abs(ref.q - self._prev_ref) > 1e-12
            self._prev_ref = ref.q
            winding |= moving
        self.integral = np.where(winding, self.integral, trial)
        i_term = np.clip(self.ki * self.integral, -self.integral_max, self.integral_max)
        # Keep the stored integral consistent with the clipped term.
        nz = self.ki > 0
        self.integral[nz] = i_term[nz] / self.ki[nz]
        return self.saturate(pd + i_term)

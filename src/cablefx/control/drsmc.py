"""Disturbance rejection sliding mode control with cable-model feedforward (paper Alg. 2).

Per tick (see ``docs/drsmc.md`` for the equations):

1. the tracking differentiator turns the given joint target into a smooth reference
   (q̃_d, q̃d_d, q̃dd_d);
2. the nominal model gives M(q), h(q, qd) = C qd + g + B qd and J(q); the most recent
   cable-wrench estimate ŵ (wrench ON the clamp), low-passed on a schedule (fast while moving,
   frozen at a hold), is the *known* disturbance ``d_k = M^{-1} J(q)^T ŵ`` (rad/s²);
3. the ESO, fed the position and last tick's applied acceleration ``u + d_k``, estimates the
   residual lumped disturbance d̂_r (what the nominal model and ŵ do not explain);
4. sliding surface ``s = ė + λ e`` (``e = q̃_d - q``) and reaching law
   ``ṡ = -k sat(s/φ) - η s`` give
   ``tau = M (q̃dd_d + λ ė + k sat(s/φ) + η s - d_k - d̂_r) + h``, saturated at the torque
   limits (``M d_k = J^T ŵ``: the feedforward ``tau_fw = -J^T ŵ``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.config.robot import UR5E, RobotSpec
from cablefx.robot.dynamics import dynamics_terms

from .base import Controller, as_reference, as_state, check_nonnegative
from .observers import ExtendedStateObserver, TrackingDifferentiator

FEEDFORWARD_MODES = ("model", "none", "oracle")


def _lowpass_factor(dt: float, time_constant: float, name: str) -> float:
    """Factor ``a`` of ``w_f += a (w - w_f)``: 1 for 0 s (no filter), 0 for inf (frozen)."""
    try:
        tc = float(time_constant)
    except (TypeError, ValueError):
        tc = float("nan")
    if not tc >= 0:  # NaN fails too
        raise ConfigError(f"drsmc {name} must be a time constant >= 0 s, got {time_constant!r}")
    return 1.0 if tc == 0 else float(1.0 - np.exp(-dt / tc))


class DRSMC(Controller):
    """Disturbance rejection sliding mode controller.

    Parameters
    ----------
    robot : RobotSpec
        Nominal model (M, C, g, B, J).
    dt : float
        Control period, s.
    lam : float
        Sliding-surface slope λ, 1/s.
    eta : float
        Linear reaching gain η, 1/s.
    k_switch : float
        Switching gain k, rad/s².
    phi : float
        Boundary-layer width φ of ``s``, rad/s; inside it ``sat(s/φ) = s/φ``.
    eso_bandwidth : float or ndarray, shape (6,)
        ω_o, rad/s.
    td_r : float or ndarray, shape (6,)
        Tracking-differentiator acceleration bound, rad/s².
    td_h0 : float, optional
        Tracking-differentiator filter factor, s (default ``dt``).
    use_td : bool
        Smooth the target with the TD (paper); the reference's ``qd``/``qdd``, when given, are
        passed to it as known derivatives.  If False they are used directly (zero if absent).
    feedforward : {"model", "none", "oracle"}
        "model": use the estimated cable wrench handed in; "none": ignore any wrench (ablation
        drsmc-nomodel); "oracle": the same law, the caller hands the true wrench.
    wrench_filter : float
        Time constant (s) of a first-order low-pass the held wrench estimate passes through
        before it is fed forward (0: use it as is).  A 10 Hz estimate otherwise reaches the
        joints as a staircase, and each noisy step is a fresh disturbance for the ESO.
    wrench_filter_hold : float
        The same time constant once the smoothed reference has been at rest for ``hold_after``
        s (``inf``: the feedforward is frozen).  At a hold the cable is quasi-static, the ESO
        alone cancels a constant load exactly, and all a fresh estimate can add is its noise:
        a changing feedforward is a ramp disturbance for the ESO, which leaves a position
        error proportional to its rate (docs/drsmc.md).
    hold_after : float
        Rest time of the smoothed reference before ``wrench_filter_hold`` applies, s: right
        after a move the cable still swings, and the fast feedforward still helps.
    wrench_timeout : float, optional
        Drop the feedforward if the newest wrench is older than this, s (default: never).
    """

    name = "drsmc"

    def __init__(
        self,
        robot: RobotSpec = UR5E,
        dt: float = 0.001,
        lam: float = 40.0,
        eta: float = 20.0,
        k_switch: float = 1.0,
        phi: float = 0.05,
        eso_bandwidth: float | np.ndarray = 300.0,
        td_r: float | np.ndarray = 30.0,
        td_h0: float | None = None,
        use_td: bool = True,
        feedforward: str = "model",
        wrench_filter: float = 1.0 / 30.0,
        wrench_filter_hold: float = float("inf"),
        hold_after: float = 1.5,
        wrench_timeout: float | None = None,
        torque_limit: np.ndarray | None = None,
    ) -> None:
        super().__init__(robot, dt, torque_limit)
        check_nonnegative("drsmc", lam=lam, eta=eta, k_switch=k_switch)
        if not (np.isfinite(phi) and phi > 0):
            raise ConfigError(f"drsmc phi (boundary layer) must be > 0, got {phi}")
        if feedforward not in FEEDFORWARD_MODES:
            raise ConfigError(
                f"drsmc feedforward must be one of {FEEDFORWARD_MODES}, got {feedforward!r}"
            )
        self.lam, self.eta, self.k_switch, self.phi = (
            float(lam),
            float(eta),
            float(k_switch),
            float(phi),
        )
        self.feedforward = feedforward
        self.wants_wrench = {"model": "estimate", "oracle": "truth", "none": None}[feedforward]
        self.name = {"model": "drsmc", "none": "drsmc-nomodel", "oracle": "drsmc-oracle"}[
            feedforward
        ]
        # Discrete first-order low-pass w_f += a (w - w_f), exact for a held input.
        self.wrench_alpha = _lowpass_factor(dt, wrench_filter, "wrench_filter")
        self.wrench_alpha_hold = _lowpass_factor(dt, wrench_filter_hold, "wrench_filter_hold")
        if not (np.isfinite(hold_after) and hold_after >= 0):
            raise ConfigError(f"drsmc hold_after must be a time >= 0 s, got {hold_after!r}")
        self.hold_after = float(hold_after)
        self.wrench_timeout = wrench_timeout
        self.use_td = use_td
        self.td = TrackingDifferentiator(dt, td_r, td_h0)
        self.eso = ExtendedStateObserver(dt, eso_bandwidth)
        self.reset()

    def reset(self) -> None:
        self.td.reset()
        self.eso.reset()
        self.u_prev = np.zeros(6)  # nominal acceleration actually applied last tick, rad/s²
        self.wrench: np.ndarray | None = None
        self.wrench_time: float | None = None
        self.wrench_filtered: np.ndarray | None = None
        self.rest_since: float | None = None  # when the smoothed reference came to rest, s
        self.tau_fw = np.zeros(6)
        self.d_known = np.zeros(6)  # M^-1 J^T ŵ: the cable's known acceleration, rad/s²
        self.reference = (np.zeros(6), np.zeros(6), np.zeros(6))
        self.surface = np.zeros(6)

    def set_cable_wrench(self, wrench: np.ndarray, t: float) -> None:
        """Hand over a new cable-wrench estimate (6,) (N, N·m; ON the clamp) measured at ``t``."""
        if self.feedforward == "none":
            return
        w = np.asarray(wrench, float)
        if w.shape != (6,) or not np.isfinite(w).all():
            raise ConfigError(f"cable wrench must be a finite (6,) array, got {w}")
        if self.wrench_time is None or t >= self.wrench_time:
            self.wrench, self.wrench_time = w.copy(), float(t)

    def _active_wrench(self, t: float, at_rest: bool) -> np.ndarray | None:
        if self.wrench is None:
            return None
        if self.wrench_timeout is not None and t - self.wrench_time > self.wrench_timeout:
            self.wrench_filtered = None
            return None
        if self.wrench_filtered is None:
            # The first estimate is taken as is: ramping it in would be a disturbance too.
            self.wrench_filtered = self.wrench.copy()
        else:
            if not at_rest:
                self.rest_since = None
            elif self.rest_since is None:
                self.rest_since = t
            hold = at_rest and t - self.rest_since >= self.hold_after - 1e-12
            a = self.wrench_alpha_hold if hold else self.wrench_alpha
            self.wrench_filtered += a * (self.wrench - self.wrench_filtered)
        return self.wrench_filtered

    def update(self, t: float, state: Any, reference: Any) -> np.ndarray:
        t = self._check_time(t)
        st, ref = as_state(state), as_reference(reference)
        if st.cable_wrench is not None:
            self.set_cable_wrench(st.cable_wrench, t if st.wrench_time is None else st.wrench_time)

        if self.use_td:
            if self.td.x1 is None:
                # Bumpless start: the smoothed reference leaves from where the arm is.
                self.td.reset(st.q, st.qd)
            q_r, qd_r, qdd_r = self.td.step(ref.q, ref.qd, ref.qdd)
        else:
            q_r = ref.q
            qd_r = np.zeros(6) if ref.qd is None else ref.qd
            qdd_r = np.zeros(6) if ref.qdd is None else ref.qdd
        self.reference = (q_r, qd_r, qdd_r)

        terms = dynamics_terms(st.q, st.qd, self.robot, check=False)
        w = self._active_wrench(t, bool(np.abs(qd_r).max() < 1e-3))
        # The cable's joint torque is J^T w: its known part, as an acceleration, goes to the
        # ESO as a known input, so that the ESO estimates only the residual (docs/drsmc.md).
        if w is None:
            self.tau_fw, self.d_known = np.zeros(6), np.zeros(6)
        else:
            jtw = terms.jacobian.T @ w
            self.tau_fw, self.d_known = -jtw, np.linalg.solve(terms.mass, jtw)

        if self.eso.z is None:
            self.eso.reset(st.q, st.qd)
        z = self.eso.step(st.q, self.u_prev)
        d_total = self.d_known + z[2]  # known + residual

        e = q_r - st.q
        ed = qd_r - st.qd
        s = ed + self.lam * e
        self.surface = s
        reach = self.k_switch * np.clip(s / self.phi, -1.0, 1.0) + self.eta * s
        v = qdd_r + self.lam * ed + reach - d_total  # the acceleration the joints should get
        tau = terms.mass @ v + terms.bias
        tau_sat = self.saturate(tau)
        if self.saturated.any():
            # Tell the observer what was really applied, so saturation is not mistaken for a
            # disturbance (the ESO analogue of anti-windup).
            v = v + np.linalg.solve(terms.mass, tau_sat - tau)
        # The ESO's model qdd = u + d_residual: u is the applied nominal acceleration plus
        # the known cable acceleration.
        self.u_prev = v + self.d_known
        return tau_sat

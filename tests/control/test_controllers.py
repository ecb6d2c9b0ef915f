"""Controllers on the NumPy plant: accuracy, disturbance rejection, limits, refusals."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from control_cases import CABLE_WRENCH, MOVE_S, Q0, Q1, T_FINAL, drive, quintic_reference, run

from cablefx.config.errors import ConfigError
from cablefx.control import CONTROLLERS, DRSMC, PID, NumpyPlant, make, simulate
from cablefx.control.metrics import clamp_position_error, clamp_positions, positioning_metrics
from cablefx.robot import dynamics_terms


def steady_mm(res) -> float:
    """Mean clamp distance to the target over the last 0.2 s of the hold, mm."""
    pos = clamp_positions(res.q)
    return positioning_metrics(res.t, pos, pos_target(), MOVE_S, T_FINAL).steady_error_mm


def pos_target() -> np.ndarray:
    return clamp_positions(Q1[None])[0]


def test_registry():
    assert set(CONTROLLERS) == {"pid", "drsmc", "drsmc-nomodel", "drsmc-oracle"}
    assert isinstance(make("pid"), PID)
    assert make("drsmc-nomodel").feedforward == "none"
    assert make("drsmc-oracle").wants_wrench == "truth"
    assert make("drsmc").name == "drsmc"
    with pytest.raises(ConfigError, match="valid: pid, drsmc, drsmc-nomodel, drsmc-oracle"):
        make("lqr")
    with pytest.raises(ConfigError, match="bad parameters"):
        make("pid", not_a_gain=1.0)
    with pytest.raises(ConfigError, match="phi"):
        make("drsmc", phi=0.0)


def test_control_does_not_import_mujoco_or_torch():
    code = "import sys, cablefx.control; print(any(m in sys.modules for m in ('mujoco','torch')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("name", CONTROLLERS)
def test_no_disturbance_reaches_target(runs, name):
    assert steady_mm(runs[name, False]) < 0.01


def test_cable_wrench_pid_degrades_drsmc_holds(runs):
    pid_free, pid_cable = steady_mm(runs["pid", False]), steady_mm(runs["pid", True])
    assert pid_cable > 0.1  # mm: the slow integrator has not removed the sag after 1.7 s
    assert pid_cable > 10 * max(pid_free, 1e-3)
    for name in ("drsmc", "drsmc-nomodel", "drsmc-oracle"):
        assert steady_mm(runs[name, True]) < 0.01, name


def test_feedforward_and_observer_share_the_disturbance(runs):
    """With the true wrench fed forward the ESO sees ~nothing; without it, the ESO carries it."""
    q = Q1
    terms = dynamics_terms(q)
    expected = np.linalg.solve(terms.mass, terms.jacobian.T @ CABLE_WRENCH)  # rad/s²
    oracle = make("drsmc-oracle")
    nomodel = make("drsmc-nomodel")
    for ctrl in (oracle, nomodel):
        plant = NumpyPlant(Q1, external_wrench=CABLE_WRENCH)
        drive(
            ctrl,
            plant,
            lambda t: Q1,
            0.5,
            wrench_fn=lambda t, o: o["cable_wrench"],
            wrench_period=0.001,
        )
    np.testing.assert_allclose(oracle.tau_fw, -terms.jacobian.T @ CABLE_WRENCH, atol=1e-3)
    assert np.abs(oracle.eso.disturbance).max() < 1e-3 * np.abs(expected).max()
    np.testing.assert_allclose(nomodel.eso.disturbance, expected, rtol=1e-3, atol=1e-4)


def test_drsmc_with_noisy_asynchronous_estimate():
    """A 10 Hz estimate with 20 % gain error and the paper's error level still holds < 0.01 mm.

    The noise (0.5 N, 0.09 N·m per sample) is the paper's mean estimation error at low speed.
    The feedforward filter is set to the estimate's period, as the benchmark does, and the
    freeze comes after 0.5 s at rest: this hold is only 1.7 s long.
    """
    rng = np.random.default_rng(0)
    sigma = np.array([0.5, 0.5, 0.5, 0.09, 0.09, 0.09])

    def estimate(t, obs):
        return 0.8 * obs["cable_wrench"] + rng.normal(0.0, sigma)

    res = run(
        "drsmc",
        CABLE_WRENCH,
        wrench_fn=estimate,
        wrench_period=0.1,
        wrench_filter=0.1,
        hold_after=0.5,
    )
    assert steady_mm(res) < 0.01
    held = res.wrench[~np.isnan(res.wrench[:, 0])]
    assert len(np.unique(held[:, 2])) == int(T_FINAL / 0.1) + 1  # refreshed at 10 Hz only


def test_known_part_goes_to_the_eso_which_estimates_only_the_residual():
    """ESO input u + d_k with d_k = M^-1 J^T ŵ: with ŵ = 0.8 w the ESO carries 0.2 w."""
    terms = dynamics_terms(Q1)
    full = np.linalg.solve(terms.mass, terms.jacobian.T @ CABLE_WRENCH)  # rad/s²
    ctrl = make("drsmc")
    plant = NumpyPlant(Q1, external_wrench=CABLE_WRENCH)
    drive(
        ctrl,
        plant,
        lambda t: Q1,
        1.0,
        wrench_fn=lambda t, o: 0.8 * o["cable_wrench"],
        wrench_period=0.1,
    )
    np.testing.assert_allclose(ctrl.d_known, 0.8 * full, rtol=1e-3, atol=1e-6)
    np.testing.assert_allclose(ctrl.eso.disturbance, 0.2 * full, rtol=0.02, atol=1e-3)
    np.testing.assert_allclose(ctrl.tau_fw, -0.8 * terms.jacobian.T @ CABLE_WRENCH, rtol=1e-3)


def test_feedforward_follows_while_moving_and_freezes_at_a_hold():
    """Fast low-pass while the reference moves; frozen once it has rested ``hold_after`` s."""
    ctrl = make("drsmc", wrench_filter=0.01, hold_after=0.2)
    ramp = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    plant = NumpyPlant(Q0)
    # an estimate that keeps changing
    res = drive(
        ctrl, plant, quintic_reference, T_FINAL, wrench_fn=lambda t, o: ramp * t, wrench_period=0.01
    )
    assert res.wrench[-1, 0] == pytest.approx(T_FINAL - 0.01, abs=0.011)  # handed over
    # while moving the filtered feedforward is within ~2 filter constants of the estimate
    ctrl2 = make("drsmc", wrench_filter=0.01, hold_after=0.2)
    plant2 = NumpyPlant(Q0)
    seen = []

    def record(t, o):
        seen.append((t, None if ctrl2.wrench_filtered is None else ctrl2.wrench_filtered[0]))
        return ramp * t

    drive(ctrl2, plant2, quintic_reference, T_FINAL, wrench_fn=record, wrench_period=0.01)
    moving = [(t, w) for t, w in seen if 0.1 < t < MOVE_S - 0.05]
    assert all(abs(w - t) < 0.05 for t, w in moving)
    frozen = [w for t, w in seen if t > MOVE_S + 0.3]
    assert max(frozen) - min(frozen) < 1e-12 and frozen[0] < MOVE_S + 0.3  # no longer follows
    # a slow hold filter instead of the freeze keeps following, slowly
    slow = make("drsmc", wrench_filter=0.01, wrench_filter_hold=1.0, hold_after=0.2)
    plant3 = NumpyPlant(Q0)
    drive(
        slow,
        plant3,
        quintic_reference,
        T_FINAL,
        wrench_fn=lambda t, o: ramp * t,
        wrench_period=0.01,
    )
    assert frozen[-1] < slow.wrench_filtered[0] < T_FINAL


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"hold_after": -1.0}, "hold_after"),
        ({"hold_after": float("nan")}, "hold_after"),
        ({"wrench_filter_hold": float("nan")}, "wrench_filter_hold"),
        ({"wrench_filter": "fast"}, "wrench_filter"),
    ],
)
def test_feedforward_schedule_refuses_bad_times(kw, match):
    with pytest.raises(ConfigError, match=match):
        make("drsmc", **kw)


def test_constant_joint_disturbance_estimated():
    tau_d = np.array([5.0, -8.0, 3.0, 1.0, -0.5, 0.2])
    plant = NumpyPlant(Q1, joint_disturbance=tau_d)
    ctrl = make("drsmc-nomodel")
    res = drive(ctrl, plant, lambda t: Q1, 1.0)
    expected = np.linalg.solve(dynamics_terms(plant.q).mass, tau_d)
    np.testing.assert_allclose(ctrl.eso.disturbance, expected, rtol=0.02, atol=1e-3)
    assert clamp_position_error(res.q[-200:], Q1).mean() * 1e3 < 0.01


@pytest.mark.parametrize("name", CONTROLLERS)
def test_torque_limits_respected(name):
    """A large jump and a heavy load saturate every joint; the output never exceeds the limit."""
    limit = np.array([40.0, 40.0, 40.0, 5.0, 5.0, 5.0])
    ctrl = make(name, torque_limit=limit)
    plant = NumpyPlant(Q0, external_wrench=CABLE_WRENCH)
    target = Q0 + np.array([1.0, -0.8, 1.0, 1.2, -1.0, 1.5])
    res = drive(ctrl, plant, lambda t: target, 1.5, wrench_fn=lambda t, o: o["cable_wrench"])
    assert np.all(np.abs(res.tau) <= limit + 1e-12)
    assert np.isclose(np.abs(res.tau), limit).any(axis=0).sum() >= 3  # it did saturate
    assert np.isfinite(res.q).all()
    if isinstance(ctrl, DRSMC):
        # Saturation awareness: the observer's estimate stays physical (no wind-up).
        assert np.abs(ctrl.eso.disturbance).max() < 50.0


def test_pid_anti_windup_limits_integral():
    ctrl = make("pid", torque_limit=np.full(6, 5.0))
    state = {"q": Q0, "qd": np.zeros(6)}
    for k in range(2000):
        ctrl.update(k * 1e-3, state, Q0 + 1.0)  # unreachable: always saturated
    assert np.all(np.abs(ctrl.ki * ctrl.integral) <= ctrl.integral_max + 1e-12)


@pytest.mark.parametrize("name", CONTROLLERS)
@pytest.mark.parametrize(
    ("state", "reference", "match"),
    [
        ({"q": [0, 0, np.nan, 0, 0, 0], "qd": np.zeros(6)}, np.zeros(6), "state.q"),
        ({"q": np.zeros(6), "qd": [0, np.inf, 0, 0, 0, 0]}, np.zeros(6), "state.qd"),
        ({"q": np.zeros(6), "qd": np.zeros(6)}, [0, 0, 0, np.nan, 0, 0], "reference.q"),
        ({"q": np.zeros(5), "qd": np.zeros(6)}, np.zeros(6), r"shape \(6,\)"),
        ({"qd": np.zeros(6)}, np.zeros(6), "'q' and 'qd'"),
        (
            {"q": np.zeros(6), "qd": np.zeros(6), "cable_wrench": [np.nan] * 6},
            np.zeros(6),
            "cable_wrench",
        ),
    ],
)
def test_non_finite_or_malformed_input_refused(name, state, reference, match):
    with pytest.raises(ConfigError, match=match):
        make(name).update(0.0, state, reference)


def test_non_finite_time_refused():
    with pytest.raises(ConfigError, match="time"):
        make("drsmc").update(np.nan, {"q": Q0, "qd": np.zeros(6)}, Q0)


def test_simulation_result_is_labelled(runs):
    res = runs["drsmc", True]
    n = int(round(T_FINAL / 1e-3)) + 1
    assert res.t.shape == (n,)
    for key in ("q", "qd", "tau", "reference", "error", "wrench"):
        assert getattr(res, key).shape == (n, 6)
        assert key in res.labels
    assert res.labels["tau"][1] == "N·m"
    np.testing.assert_allclose(res.error, res.reference - res.q)
    np.testing.assert_allclose(res.reference[-1], quintic_reference(T_FINAL)["q"])
    assert res.controller == "drsmc"


def test_drsmc_robust_to_nominal_model_mismatch():
    """Plant 15 % heavier, 20 % more inertia, 30 % more armature, twice the damping: the ESO
    absorbs the mismatch together with the cable load."""
    from dataclasses import replace

    from cablefx.config.robot import UR5E

    true = replace(
        UR5E,
        mass=UR5E.mass * 1.15,
        inertia=UR5E.inertia * 1.2,
        armature=UR5E.armature * 1.3,
        joint_damping=UR5E.joint_damping * 2,
    )
    plant = NumpyPlant(Q0, robot=true, external_wrench=CABLE_WRENCH)
    res = simulate(
        plant.step, make("drsmc-nomodel"), quintic_reference, T_FINAL, initial_state=plant.observe()
    )
    assert steady_mm(res) < 0.01

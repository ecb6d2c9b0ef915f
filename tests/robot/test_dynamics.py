"""Dynamics: the vectorized terms against RNEA, and both against energy identities."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablefx.config.errors import ConfigError
from cablefx.config.robot import UR5E
from cablefx.robot import (
    coriolis_torque,
    dynamics_terms,
    forward_dynamics,
    gravity_torque,
    inverse_dynamics,
    jacobian,
    jacobian_transpose_wrench,
    kinetic_energy,
    mass_matrix,
    potential_energy,
)

joint_vec = st.lists(st.floats(-np.pi, np.pi), min_size=6, max_size=6).map(np.array)
vel_vec = st.lists(st.floats(-2.0, 2.0), min_size=6, max_size=6).map(np.array)


@settings(max_examples=40, deadline=None)
@given(joint_vec)
def test_mass_matrix_symmetric_positive_definite(q):
    m = mass_matrix(q)
    np.testing.assert_allclose(m, m.T, atol=1e-12)
    # Armature alone bounds the smallest eigenvalue from below.
    assert np.linalg.eigvalsh(m).min() >= UR5E.armature.min() - 1e-9


@settings(max_examples=40, deadline=None)
@given(joint_vec, vel_vec, vel_vec)
def test_rnea_matches_mass_matrix_plus_bias(q, qd, qdd):
    terms = dynamics_terms(q, qd)
    tau = inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(tau, terms.mass @ qdd + terms.bias, atol=1e-9)


def test_mass_matrix_columns_are_unit_acceleration_torques():
    q = np.array([0.3, -1.2, 1.5, -0.8, 1.1, 0.4])
    m = mass_matrix(q)
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1.0
        col = inverse_dynamics(q, np.zeros(6), e, gravity=np.zeros(3), damping=False)
        np.testing.assert_allclose(col, m[:, j], atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_gravity_is_gradient_of_potential(seed):
    q = np.random.default_rng(seed).uniform(-np.pi, np.pi, 6)
    h = 1e-6
    grad = np.array(
        [(potential_energy(q + h * e) - potential_energy(q - h * e)) / (2 * h) for e in np.eye(6)]
    )
    np.testing.assert_allclose(gravity_torque(q), grad, atol=1e-6)


@pytest.mark.parametrize("seed", range(5))
def test_coriolis_from_lagrangian_finite_differences(seed):
    """C qd = Mdot qd - 1/2 d(qd^T M qd)/dq, and Mdot - 2C is skew (passivity)."""
    rng = np.random.default_rng(seed)
    q, qd = rng.uniform(-np.pi, np.pi, 6), rng.uniform(-1.5, 1.5, 6)
    h = 1e-6
    m_dot = (mass_matrix(q + h * qd) - mass_matrix(q - h * qd)) / (2 * h)
    grad_ke = np.array(
        [
            (kinetic_energy(q + h * e, qd) - kinetic_energy(q - h * e, qd)) / (2 * h)
            for e in np.eye(6)
        ]
    )
    c_qd = coriolis_torque(q, qd)
    np.testing.assert_allclose(c_qd, m_dot @ qd - grad_ke, atol=1e-6)
    assert abs(qd @ (m_dot @ qd - 2 * c_qd)) < 1e-6


def test_energy_balance_along_a_free_motion():
    """Unforced, undamped motion: dE/dt = -B qd . qd, which vanishes with B = 0."""
    q, qd = np.array([0.1, -1.0, 1.2, -0.5, 0.7, 0.2]), np.array([0.5, -0.4, 0.8, 1.0, -0.6, 0.9])
    e0 = kinetic_energy(q, qd) + potential_energy(q)
    dt = 2e-4
    for _ in range(500):  # RK4 of the undamped equations, 0.1 s

        def f(x):
            terms = dynamics_terms(x[:6], x[6:])
            return np.concatenate(
                [x[6:], np.linalg.solve(terms.mass, -terms.coriolis - terms.gravity)]
            )

        x = np.concatenate([q, qd])
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q, qd = x[:6], x[6:]
    e1 = kinetic_energy(q, qd) + potential_energy(q)
    assert abs(e1 - e0) < 1e-6 * max(1.0, abs(e0))


def test_external_wrench_sign_and_jacobian():
    rng = np.random.default_rng(3)
    q, qd, qdd = rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6), rng.uniform(-3, 3, 6)
    w = np.array([0.0, 0.0, -15.0, 0.3, -1.0, 0.2])  # a heavy cable pulling down
    np.testing.assert_allclose(dynamics_terms(q).jacobian, jacobian(q), atol=1e-12)
    jt_w = jacobian_transpose_wrench(q, w)
    np.testing.assert_allclose(jt_w, jacobian(q).T @ w, atol=1e-12)
    # The motors must additionally supply -J^T w to hold the same motion under the load.
    np.testing.assert_allclose(
        inverse_dynamics(q, qd, qdd, f_ext=w), inverse_dynamics(q, qd, qdd) - jt_w, atol=1e-9
    )
    np.testing.assert_allclose(
        forward_dynamics(q, qd, inverse_dynamics(q, qd, qdd, f_ext=w), f_ext=w), qdd, atol=1e-8
    )


def test_point_mass_at_clamp_equals_its_weight_as_wrench():
    """A mass hung at the clamp origin loads the joints exactly like the wrench [m g; 0]."""
    from dataclasses import replace

    from cablefx.config.robot import GripperSpec

    g = UR5E.gripper
    extra = 1.5
    m_total = g.mass + extra
    com = (np.asarray(g.com) * g.mass + np.asarray(g.tcp) * extra) / m_total
    # Same inertia about the lumped COM is not needed for a static torque check.
    heavy = replace(UR5E, gripper=GripperSpec(mass=m_total, com=tuple(com), tcp=g.tcp))
    q = np.array([0.4, -1.1, 1.3, -1.7, -1.5, 0.3])
    w = np.array([0.0, 0.0, -9.81 * extra, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(
        gravity_torque(q, heavy), gravity_torque(q) - jacobian_transpose_wrench(q, w), atol=1e-9
    )


def test_non_finite_and_bad_shapes_refused():
    with pytest.raises(ConfigError, match="q contains NaN"):
        dynamics_terms(np.array([0, 0, np.nan, 0, 0, 0.0]))
    with pytest.raises(ConfigError, match="shape"):
        mass_matrix(np.zeros(5))
    with pytest.raises(ConfigError, match="wrench"):
        jacobian_transpose_wrench(np.zeros(6), np.full(6, np.inf))


@pytest.mark.parametrize("gravity", [(0.0, 0.0, -9.81), (1.0, -2.0, 3.0)])
def test_fast_gravity_matches_full_terms(gravity):
    g = np.array(gravity)
    for seed in range(3):
        q = np.random.default_rng(seed).uniform(-np.pi, np.pi, 6)
        np.testing.assert_allclose(
            gravity_torque(q, gravity=g), dynamics_terms(q, gravity=g).gravity, atol=1e-12
        )

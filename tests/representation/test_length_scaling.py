"""Length scaling: the maps are exact inverses, and the wrench rule is exact for a hanging chain
(EI = 0, a catenary) in proportionally scaled poses, torque about the gripper included."""

import numpy as np
import pytest
from scipy.optimize import brentq

from cablefx.config.errors import ConfigError, DataError
from cablefx.representation import (
    bending_number,
    features_to_reference,
    relative_features,
    time_scale,
    wrench_from_reference,
    wrench_to_reference,
)

RHO_G = 1.5 / 1.1 * 9.81  # weight per metre of the paper's cable, N/m


def catenary(length, span, drop, n=400):
    """Flexible chain from a clamp at the origin to a gripper at (span, 0, drop).

    Returns the force the chain exerts on the gripper (N), the gripper position (m) and the
    chain's nodes (m); the force is the end tension of the closed-form catenary.
    """
    assert length > np.hypot(span, drop)
    # sqrt(L^2 - h^2) = 2 a sinh(d / (2 a)) fixes the catenary parameter a.
    a = brentq(lambda a: 2 * a * np.sinh(span / (2 * a)) - np.sqrt(length**2 - drop**2), 1e-3, 1e3)
    x0 = span / 2 - a * np.arctanh(drop / length)  # abscissa of the lowest point
    x = np.linspace(0, span, n + 1)
    z = a * (np.cosh((x - x0) / a) - np.cosh(x0 / a))
    tension_h = RHO_G * a
    force = -tension_h * np.array([1.0, 0.0, np.sinh((span - x0) / a)])
    nodes = np.stack([x, np.zeros_like(x), z], axis=1)
    return force, nodes[-1], nodes


def torque_of_weight_about(point, nodes):
    seg = np.linalg.norm(np.diff(nodes, axis=0), axis=1)
    mid = (nodes[1:] + nodes[:-1]) / 2
    weight = np.zeros_like(mid)
    weight[:, 2] = -RHO_G * seg
    return np.cross(mid - point, weight).sum(axis=0), weight.sum(axis=0)


def test_chain_statics_are_consistent():
    force, grip, nodes = catenary(1.1, 0.7, 0.2)
    assert grip[2] == pytest.approx(0.2)
    assert np.linalg.norm(np.diff(nodes, axis=0), axis=1).sum() == pytest.approx(1.1, rel=1e-4)
    # A chain carries no moment: the weight's torque about the clamp equals the gripper's pull's.
    t_weight, w = torque_of_weight_about(np.zeros(3), nodes)
    np.testing.assert_allclose(np.cross(grip, -force), -t_weight, rtol=1e-4)
    assert abs(w[2]) == pytest.approx(RHO_G * 1.1, rel=1e-4)


@pytest.mark.parametrize("lam", [0.8 / 1.1, 1.4 / 1.1])
def test_rule_is_exact_for_a_hanging_chain(lam):
    lever = np.array([0.0, 0.05, 0.12])  # sensor to cable attachment: gripper, not scaled
    wrench = []
    for scale in (1.0, lam):
        force, grip, _ = catenary(1.1 * scale, 0.7 * scale, 0.2 * scale)
        # Torque about the clamp-fixed world origin, and at a sensor offset by ``lever``.
        about_clamp = np.concatenate([force, np.cross(grip, force)])
        at_sensor = np.concatenate([force, np.cross(lever, force)])
        wrench.append((about_clamp, at_sensor))
    (c0, s0), (c1, s1) = wrench
    assert abs(c0[4]) > 1.0  # a real torque, not a trivial zero
    np.testing.assert_allclose(c1[:3], lam * c0[:3], rtol=1e-6)
    np.testing.assert_allclose(c1[3:], lam**2 * c0[3:], rtol=1e-6)
    # Torque about a point that moves with the pose: scale by lam^2; at the sensor: use the lever.
    # (The end of a chain carries no moment, so the attachment torque is zero and the sensor's
    # torque is all lever x F.)
    np.testing.assert_allclose(wrench_from_reference(s0, lam, lever=lever), s1, atol=1e-9)
    assert not np.allclose(wrench_from_reference(s0, lam), s1, atol=1e-3)


def test_feature_and_wrench_maps_invert():
    rng = np.random.default_rng(0)
    p, v = rng.normal(size=(2, 5, 10, 3))
    clamp = np.array([0.4, -0.2, 0.0])
    lam = 1.3
    p0, v0 = features_to_reference(p, v, lam, origin=clamp)
    np.testing.assert_allclose(clamp + lam * (p0 - clamp), p)
    np.testing.assert_allclose(v0, v / np.sqrt(lam))
    _, v_paper = features_to_reference(p, v, lam, velocity_exponent=1.0)
    np.testing.assert_allclose(v_paper, v / lam)
    # RF does not care about the centre of the similarity.
    a = relative_features(*features_to_reference(p, v, lam, origin=clamp))
    b = relative_features(*features_to_reference(p, v, lam))
    np.testing.assert_allclose(a, b)
    w = rng.normal(size=(5, 6))
    np.testing.assert_allclose(wrench_to_reference(wrench_from_reference(w, lam), lam), w)
    np.testing.assert_allclose(wrench_from_reference(w, lam)[:, 3:], lam**2 * w[:, 3:])
    r = np.array([0.02, -0.01, 0.1])
    back = wrench_to_reference(wrench_from_reference(w, lam, lever=r), lam, lever=r)
    np.testing.assert_allclose(back, w)
    assert time_scale(4.0) == pytest.approx(2.0) and time_scale(4.0, 1.0) == 1.0


def test_bending_number_shows_where_the_rule_breaks():
    b0 = bending_number(0.6, 1.5, 1.1)
    assert b0 == pytest.approx(0.6 / (1.5 * 9.81 * 1.1**2))
    lam = 1.4 / 1.1
    # Same cross-section: mass ~ lam, EI fixed -> the number falls as lam^-3.
    assert bending_number(0.6, 1.5 * lam, 1.1 * lam) == pytest.approx(b0 / lam**3)
    assert bending_number(0.6 * lam**3, 1.5 * lam, 1.1 * lam) == pytest.approx(b0)


def test_errors():
    with pytest.raises(ConfigError, match="lam"):
        wrench_from_reference(np.zeros(6), 0.0)
    with pytest.raises(DataError, match=r"\(\.\.\., 6\)"):
        wrench_from_reference(np.zeros(5), 1.2)
    with pytest.raises(DataError, match="same shape"):
        features_to_reference(np.zeros((4, 3)), np.zeros((3, 3)), 1.2)
    with pytest.raises(DataError, match="origin"):
        features_to_reference(np.zeros((4, 3)), np.zeros((4, 3)), 1.2, origin=np.zeros(2))
    with pytest.raises(DataError, match="lever"):
        wrench_from_reference(np.zeros(6), 1.2, lever=np.zeros(2))

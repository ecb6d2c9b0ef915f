"""Physics checks of the cable model through the static solver."""

import numpy as np
import pytest

from cablefx.config import CableSpec, ConfigError, SimulationError
from cablefx.sim import static_wrench

DOWN, UP = (0, 0, -1), (0, 0, 1)
G = 9.81


def test_vertical_forces_add_up_to_the_weight(pose):
    spec = CableSpec()
    for grip, fix in [
        (pose([0, 0, 1.0], DOWN), pose([0.5, 0, 1.0], DOWN)),  # hanging U
        (pose([0, 0, 1.0], DOWN), pose([0.3, 0.1, 0.3], UP)),  # robot above a floor fixture
        (pose([0, 0, 0.8], (1, 0, -1)), pose([0.6, -0.2, 0.5], (0, -1, 0))),  # skew
    ]:
        sol = static_wrench(spec, fix, grip)
        assert sol.converged
        total = sol.gripper_wrench[2] + sol.fixture_wrench[2]
        assert total == pytest.approx(-spec.mass * G, rel=0.005)
        # and nothing else is pushing: the horizontal forces cancel
        np.testing.assert_allclose(sol.gripper_wrench[:2], -sol.fixture_wrench[:2], atol=0.02)


def test_symmetric_u_shares_the_weight_and_pulls_inwards(pose):
    spec = CableSpec()
    g, f, nodes = static_wrench(spec, pose([0.5, 0, 1.0], DOWN), pose([0, 0, 1.0], DOWN))
    # mirror symmetry about x = 0.25: each clamp carries half the weight
    assert g[2] == pytest.approx(-spec.mass * G / 2, rel=0.01)
    assert f[2] == pytest.approx(g[2], rel=0.01)
    assert g[0] == pytest.approx(-f[0], abs=1e-3)
    assert abs(g[1]) < 1e-3 and abs(g[3]) < 1e-3 and abs(g[5]) < 1e-3
    assert nodes.shape == (spec.n_nodes, 3)
    assert nodes[:, 2].min() < 1.0 - 0.2  # it hangs


def test_converges_with_segment_count(pose):
    grip, fix = pose([0, 0, 1.0], DOWN), pose([0.3, 0.1, 0.3], UP)
    f50 = static_wrench(CableSpec(n_segments=50), fix, grip).gripper_wrench
    f100 = static_wrench(CableSpec(n_segments=100), fix, grip).gripper_wrench
    rel = np.linalg.norm(f100[:3] - f50[:3]) / np.linalg.norm(f100[:3])
    assert rel < 0.02


def test_raising_the_gripper_shifts_weight_onto_it(pose):
    spec = CableSpec()
    fix = pose([0.5, 0, 1.0], DOWN)
    low = static_wrench(spec, fix, pose([0, 0, 1.0], DOWN)).gripper_wrench
    high = static_wrench(spec, fix, pose([0, 0, 1.3], DOWN)).gripper_wrench
    # the higher clamp holds more of the hanging cable
    assert high[2] < low[2] - 0.5


def test_pulling_apart_increases_the_inward_pull(pose):
    spec = CableSpec()
    fix = pose([0.5, 0, 1.0], DOWN)
    near = static_wrench(spec, fix, pose([0.0, 0, 1.0], DOWN)).gripper_wrench
    far = static_wrench(spec, fix, pose([-0.3, 0, 1.0], DOWN)).gripper_wrench
    # the fixture lies in +x: the cable pulls the gripper towards it harder when stretched
    assert far[0] > near[0] + 0.5


def test_heavier_cable_weighs_more(pose):
    grip, fix = pose([0, 0, 1.0], DOWN), pose([0.5, 0, 1.0], DOWN)
    light = static_wrench(CableSpec(mass=1.0), fix, grip).gripper_wrench
    heavy = static_wrench(CableSpec(mass=2.0), fix, grip).gripper_wrench
    assert heavy[2] < light[2]


def test_bad_input_is_refused(pose):
    spec = CableSpec()
    with pytest.raises(ConfigError, match="fixture_pose"):
        static_wrench(spec, np.eye(3), np.eye(4))
    bad = np.eye(4)
    bad[0, 0] = np.nan
    with pytest.raises(ConfigError, match="NaN"):
        static_wrench(spec, np.eye(4), bad)
    with pytest.raises(SimulationError, match="taut"):
        static_wrench(spec, pose([2.0, 0, 1], DOWN), pose([0, 0, 1], DOWN))


def test_unpacks_as_three(pose):
    g, f, n = static_wrench(CableSpec(), pose([0.5, 0, 1.0], DOWN), pose([0, 0, 1.0], DOWN))
    assert g.shape == (6,) and f.shape == (6,) and n.shape == (51, 3)


def test_clamp_frame_is_a_proper_pose_along_the_cable_direction():
    from cablefx.sim import clamp_frame

    t = clamp_frame([0.1, 0.2, 0.3], [0, 0, -2])
    np.testing.assert_allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(t[:3, :3]) == pytest.approx(1.0)
    np.testing.assert_allclose(t[:3, 0], [0, 0, -1])
    np.testing.assert_allclose(t[:3, 3], [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="x_axis"):
        clamp_frame([0, 0, 0], [0, 0, 0])


def test_a_stiff_cable_that_goes_unstable_is_relaxed_again_at_shorter_steps(pose):
    # Ten times the default EI and GJ, 0.8 m long, pushed together above a floor fixture: it
    # blows up at 8 ms steps; the solver starts over at 4 ms and converges.
    from cablefx.sim.static import STATIC_DT

    lam = 0.8 / 1.1
    spec = CableSpec(bend_stiffness=3.0, twist_stiffness=2.0).scaled(lam)
    fix = pose([0.3, 0.1, 0.3], UP)
    grip = pose(fix[:3, 3] + lam * (np.array([0.0, 0.0, 1.0]) - fix[:3, 3]), DOWN)
    sol = static_wrench(spec, fix, grip, max_steps=8000)
    assert sol.converged and sol.timestep < STATIC_DT
    total = sol.gripper_wrench[2] + sol.fixture_wrench[2]
    assert total == pytest.approx(-spec.mass * G, rel=0.005)
    # the default cable needs no retry
    assert static_wrench(CableSpec(), fix, pose([0, 0, 1.0], DOWN)).timestep == STATIC_DT


def test_warm_start_settles_to_the_same_wrench(pose):
    spec = CableSpec(n_segments=20)
    grip, fix = pose([0, 0, 0.8], (1, 0, -1)), pose([0.6, -0.2, 0.5], (0, -1, 0))
    cold = static_wrench(spec, fix, grip, tol=1e-7)
    assert cold.qpos is not None and cold.qpos.ndim == 1
    # another cable's state as the start: same equilibrium, a non-trivial relaxation
    stiff = static_wrench(CableSpec(n_segments=20, bend_stiffness=0.6), fix, grip, tol=1e-7)
    warm = static_wrench(spec, fix, grip, tol=1e-7, qpos0=stiff.qpos)
    np.testing.assert_allclose(warm.gripper_wrench, cold.gripper_wrench, atol=2e-3)
    assert np.max(np.abs(warm.gripper_wrench - stiff.gripper_wrench)) > 0.05
    # from its own solution it is done within a couple of checks
    again = static_wrench(spec, fix, grip, tol=1e-7, qpos0=cold.qpos)
    assert again.steps <= 60
    np.testing.assert_allclose(again.gripper_wrench, cold.gripper_wrench, atol=1e-4)
    with pytest.raises(ConfigError, match="qpos0 must be a finite"):
        static_wrench(spec, fix, grip, qpos0=cold.qpos[:-1])

"""Bending-hinge order (SimSettings.hinge_order): 3-D convergence, model layout, shaping."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest

from cablefx.config import CableSpec, ConfigError
from cablefx.sim import static_wrench
from cablefx.sim.config import SimConfig, SimSettings
from cablefx.sim.initial_shape import initial_frames
from cablefx.sim.scene import Scene
from cablefx.sim.static import clamp_frame

# Strongly 3-D: the cable leaves the gripper sideways (+x, horizontal) and reaches a floor
# fixture offset in both x and y, pointing up (benchmarks/bench_convergence.py).
FIX_3D = clamp_frame([0.3, -0.4, 0.3], (0, 0, 1))
GRIP_3D = clamp_frame([0, 0, 0.9], (1, 0, 0), (0, 0, 1))
U_FIX = clamp_frame([0.5, 0, 1.0], (0, 0, -1))
U_GRIP = clamp_frame([0, 0, 1.0], (0, 0, -1))


def _force(n, order, fix=FIX_3D, grip=GRIP_3D):
    spec = replace(CableSpec(), n_segments=n)
    sol = static_wrench(spec, fix, grip, tol=1e-7, max_steps=100000, hinge_order=order)
    return sol.gripper_wrench[:3]


def test_unknown_hinge_order_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="alternating"):
        SimSettings(hinge_order="xy")


def test_data_sets_without_hinge_order_read_as_the_old_model():
    d = SimConfig().to_dict()
    del d["sim"]["hinge_order"]
    assert SimConfig.from_dict(d).sim.hinge_order == "yz"
    assert SimConfig.from_dict(SimConfig().to_dict()).sim == SimConfig().sim


@pytest.mark.parametrize("impedance", [0.9, 1.0, float("nan"), "0.99"])
def test_static_solver_refuses_bad_weld_impedance(impedance):
    with pytest.raises(ConfigError, match="weld_impedance"):
        static_wrench(CableSpec(n_segments=10), U_FIX, U_GRIP, weld_impedance=impedance)


def test_alternating_order_flips_the_bending_hinges_node_by_node():
    scene = Scene(CableSpec(n_segments=10), SimSettings(n_subchains=3, hinge_order="alternating"))
    m = scene.model

    def adr(name):
        return m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]

    y_first = [adr(f"by{i}") < adr(f"bz{i}") for i in (0, 1, 2, 5, 6)]
    assert y_first == [True, False, True, False, True]
    # A sub-chain root's ghost (here node 3 or 4) carries that node's order.
    ghosts = [
        i for i in range(1, 10) if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"byg{i}") >= 0
    ]
    assert ghosts and all((adr(f"byg{i}") < adr(f"bzg{i}")) == (i % 2 == 0) for i in ghosts)


@pytest.mark.parametrize("order", ["alternating", "yz"])
def test_shape_cable_realises_the_initial_shape_in_either_order(order):
    spec = CableSpec(n_segments=20)
    scene = Scene(spec, SimSettings(n_subchains=4, hinge_order=order, twist_stride=3))
    scene.set_clamp_pose(GRIP_3D)
    scene.set_fixture_pose(FIX_3D)
    scene.shape_cable()
    nodes, _, _ = initial_frames(GRIP_3D, FIX_3D, spec.length, spec.n_segments)
    np.testing.assert_allclose(scene.node_positions()[:-1], nodes[:-1], atol=1e-6)


def test_alternating_order_removes_the_first_order_error_in_3d():
    # The old order changes by ~3 % from 25 to 50 segments on this pose (first order); the
    # alternating one by < 1 %. Both head for the same limit (bench_convergence: 3.694 N).
    f = {o: (_force(25, o), _force(50, o)) for o in ("alternating", "yz")}
    change = {o: np.linalg.norm(a - b) / np.linalg.norm(b) for o, (a, b) in f.items()}
    assert change["alternating"] < 0.012
    assert change["yz"] > 2.5 * change["alternating"]


@pytest.mark.slow
def test_3d_pose_converges_at_second_order_within_2_percent_at_50():
    fs = np.array([_force(n, "alternating") for n in (25, 50, 100, 200)])
    d = np.linalg.norm(np.diff(fs, axis=0), axis=1)
    order = np.log2(d[1] / d[2])
    assert order > 1.7
    limit = fs[-1] + (fs[-1] - fs[-2]) / (2**order - 1)
    assert np.linalg.norm(fs[1] - limit) / np.linalg.norm(limit) < 0.02


@pytest.mark.slow
def test_planar_pose_is_within_1_percent_at_50():
    fs = np.array([_force(n, "alternating", U_FIX, U_GRIP) for n in (50, 100, 200)])
    d = np.linalg.norm(np.diff(fs, axis=0), axis=1)
    order = np.log2(d[0] / d[1])
    limit = fs[-1] + (fs[-1] - fs[-2]) / (2**order - 1)
    assert order > 1.7
    assert np.linalg.norm(fs[0] - limit) / np.linalg.norm(limit) < 0.01

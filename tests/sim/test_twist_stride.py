"""Lumped twist hinges (``SimSettings.twist_stride``): same total compliance, same shape, same
static wrench."""

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cablefx.config import CableSpec, ConfigError
from cablefx.sim import static_wrench
from cablefx.sim.config import SimConfig, SimSettings, get_preset
from cablefx.sim.initial_shape import initial_frames
from cablefx.sim.mjcf import twist_joint_stiffness
from cablefx.sim.scene import Scene

DOWN, UP = (0, 0, -1), (0, 0, 1)


@pytest.mark.parametrize("n, stride", [(50, 1), (50, 5), (50, 7), (20, 3), (100, 5), (10, 50)])
def test_twist_compliances_add_up_to_the_cable_s(n, stride):
    spec = CableSpec(n_segments=n)
    k = twist_joint_stiffness(spec, stride)
    assert 0 in k and n in k
    assert sorted(k) == sorted(set(range(0, n + 1, stride)) | {n})
    assert sum(1 / v for v in k.values()) == pytest.approx(spec.length / spec.twist_stiffness)


def test_stride_one_is_the_per_node_model():
    spec = CableSpec()
    k = twist_joint_stiffness(spec, 1)
    gj_l = spec.twist_stiffness / spec.segment_length
    assert k[0] == pytest.approx(2 * gj_l) and k[spec.n_segments] == pytest.approx(2 * gj_l)
    assert all(k[i] == pytest.approx(gj_l) for i in range(1, spec.n_segments))


def _twist_joints(scene: Scene) -> list[str]:
    m = scene.model
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
    return [n for n in names if n.startswith("tx")]


def test_scene_has_a_twist_hinge_every_stride_nodes():
    spec = CableSpec()
    every = Scene(spec, SimSettings(twist_stride=1))
    lumped = Scene(spec, SimSettings(twist_stride=5))
    assert len(_twist_joints(every)) == spec.n_nodes
    assert len(_twist_joints(lumped)) == 11
    assert every.model.nv - lumped.model.nv == spec.n_nodes - 11


@pytest.mark.parametrize("stride", [1, 5])
def test_shape_cable_places_the_nodes_and_keeps_the_welds_closed(stride, pose):
    # A rolled gripper twists the initial shape; lumped hinges must still realise it exactly.
    spec = CableSpec()
    scene = Scene(spec, SimSettings(twist_stride=stride))
    grip = pose([0.0, 0.0, 1.0], DOWN)
    grip[:3, :3] = grip[:3, :3] @ Rotation.from_euler("x", 0.8).as_matrix()
    fix = pose([0.5, 0.1, 0.6], UP)
    scene.set_clamp_pose(grip)
    scene.set_fixture_pose(fix)
    scene.shape_cable()
    nodes, _, _ = initial_frames(grip, fix, spec.length, spec.n_segments)
    np.testing.assert_allclose(scene.node_positions()[:-1], nodes[:-1], atol=1e-9)
    # weld residuals (junctions and fixture) are zero: efc_pos of the equality rows
    d = scene.data
    eq_rows = d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert np.max(np.abs(d.efc_pos[eq_rows])) < 1e-6


def test_lumped_twist_leaves_the_static_wrench_unchanged(pose):
    spec = CableSpec()
    grip = pose([0.0, 0.0, 0.8], (1, 0, -1))
    grip[:3, :3] = grip[:3, :3] @ Rotation.from_euler("x", 0.6).as_matrix()
    fix = pose([0.6, -0.2, 0.5], (0, -1, 0))
    a = static_wrench(spec, fix, grip, twist_stride=1).gripper_wrench
    b = static_wrench(spec, fix, grip, twist_stride=5).gripper_wrench
    assert np.linalg.norm(a[3:]) > 1.0  # a twisted, bent cable: the torque is not trivial
    assert np.linalg.norm(b[:3] - a[:3]) < 0.005 * np.linalg.norm(a[:3])
    assert np.linalg.norm(b[3:] - a[3:]) < 0.005 * np.linalg.norm(a[3:])


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_bad_stride_is_refused(bad):
    with pytest.raises(ConfigError, match="twist_stride"):
        SimSettings(twist_stride=bad)


def test_data_sets_from_before_the_setting_load_as_stride_one():
    d = get_preset("quick").to_dict()
    del d["sim"]["twist_stride"]
    assert SimConfig.from_dict(d).sim.twist_stride == 1
    assert SimConfig.from_dict(get_preset("quick").to_dict()).sim.twist_stride == 5

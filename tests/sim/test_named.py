"""``Scene.named`` and the index properties address the same memory as MuJoCo's own ids."""

import mujoco
import numpy as np
import pytest

from cablefx.config import UR5E, CableSpec, ConfigError
from cablefx.sim.config import SimSettings
from cablefx.sim.scene import Scene
from cablefx.sim.trajectory import Q_HOME


@pytest.fixture(scope="module")
def scene():
    s = Scene(CableSpec(n_segments=10), SimSettings(n_subchains=2), UR5E)
    s.set_robot_state(Q_HOME, qd=np.arange(1.0, 7.0) / 10)
    mujoco.mj_forward(s.model, s.data)
    return s


def test_joint_reads_agree_with_q_and_the_index(scene):
    joints = [f"j{i}" for i in range(1, 7)]
    np.testing.assert_array_equal(scene.named.qpos[joints], scene.q)
    np.testing.assert_array_equal(scene.named.qvel[joints], scene.qd)
    assert scene.named.qpos["j2"] == scene.q[1]
    np.testing.assert_array_equal(scene.data.qpos[scene.robot_qpos_index], scene.q)
    np.testing.assert_array_equal(scene.data.qvel[scene.robot_dof_index], scene.qd)


def test_body_reads_agree_with_the_accessors(scene):
    np.testing.assert_array_equal(scene.named.xpos["clamp"], scene.clamp_pose()[:3, 3])
    rot = scene.named.xmat["clamp"].reshape(3, 3)
    np.testing.assert_array_equal(rot, scene.clamp_pose()[:3, :3])
    nodes = scene.node_positions()
    np.testing.assert_array_equal(scene.data.xpos[scene.node_body_ids], nodes)
    np.testing.assert_array_equal(scene.named.xpos[["seg0", "stub"]], nodes[[0, -1]])
    assert scene.data.xpos[scene.clamp_body_id].tolist() == nodes[0].tolist()


def test_sensor_width_and_ctrl(scene):
    assert scene.named.sensordata["cable_force"].shape == (3,)
    assert "j1" in scene.named.qpos.names() and "clamp" in scene.named.xpos.names()


def test_writes_go_into_data_and_reads_are_copies(scene):
    before = scene.q
    scene.named.qpos["j1"] = 0.25
    assert scene.data.qpos[scene.robot_qpos_index[0]] == 0.25
    copy = scene.named.xpos["clamp"]
    copy[:] = 99.0
    assert not np.any(scene.data.xpos[scene.clamp_body_id] == 99.0)
    scene.set_robot_state(before)


def test_unknown_name_and_wrong_width_are_refused(scene):
    with pytest.raises(ConfigError, match="qpos has no element named 'shoulder'.*valid.*j1"):
        scene.named.qpos["shoulder"]
    with pytest.raises(ConfigError, match="different widths"):
        scene.named.qpos[["j1", "root5"]]  # a hinge and a sub-chain's free joint
    with pytest.raises(ConfigError, match="takes 3 values, got 2"):
        scene.named.xpos["clamp"] = [1.0, 2.0]


def test_index_arrays_are_read_only(scene):
    with pytest.raises(ValueError):
        scene.robot_qpos_index[0] = 3
    with pytest.raises(ValueError):
        scene.node_body_ids[0] = 0


def test_cable_only_scene_has_no_robot_index():
    s = Scene(CableSpec(n_segments=6), SimSettings(n_subchains=1), None)
    with pytest.raises(ConfigError, match="no robot joints"):
        _ = s.robot_qpos_index

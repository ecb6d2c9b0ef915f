"""The MuJoCo scene agrees with the NumPy robot model, and its accessors are consistent."""

import mujoco
import numpy as np
import pytest

from cablefx.config import UR5E, CableSpec, ConfigError
from cablefx.robot.kinematics import clamp_pose
from cablefx.sim.config import SimSettings
from cablefx.sim.scene import Scene


@pytest.fixture(scope="module")
def scene():
    return Scene(CableSpec(n_segments=20), SimSettings(n_subchains=4), UR5E)


def test_mjcf_robot_matches_dh_kinematics(scene):
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 6)
        scene.set_robot_state(q)
        mujoco.mj_kinematics(scene.model, scene.data)
        np.testing.assert_allclose(scene.clamp_pose(), clamp_pose(q), atol=1e-9)


def test_robot_mass_matches_spec(scene):
    m = scene.model
    names = [f"link{i}" for i in range(1, 7)] + ["gripper"]
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in names]
    total = m.body_mass[ids].sum()
    assert total == pytest.approx(UR5E.mass.sum() + UR5E.gripper.mass)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(m.nbody)]
    cable = [i for i, n in enumerate(names) if n.startswith(("seg", "ghost", "stub"))]
    cable_mass = m.body_mass[cable].sum()
    assert cable_mass == pytest.approx(1.5 + 1e-3, rel=1e-9)  # cable + 1 g end stub


def test_shaped_cable_has_segment_spacing_and_starts_in_the_clamp(scene):
    from cablefx.sim.trajectory import Q_HOME

    scene.set_robot_state(Q_HOME)
    mujoco.mj_kinematics(scene.model, scene.data)
    fix = np.eye(4)
    fix[:3, :3] = [[0, 0, -1], [0, 1, 0], [1, 0, 0]]
    fix[:3, 3] = [0.4, 0.0, -0.3]
    scene.set_fixture_pose(fix)
    scene.shape_cable()
    nodes = scene.node_positions()
    assert nodes.shape == (21, 3)
    np.testing.assert_allclose(np.linalg.norm(np.diff(nodes, axis=0), axis=1), 1.1 / 20, rtol=1e-6)
    np.testing.assert_allclose(nodes[0], scene.clamp_pose()[:3, 3], atol=1e-9)
    assert np.linalg.norm(nodes[-1] - fix[:3, 3]) < 0.01
    np.testing.assert_allclose(scene.node_velocities(), 0.0, atol=1e-9)


def test_node_velocities_match_finite_differences(scene):
    from cablefx.sim.trajectory import Q_HOME

    scene.set_robot_state(Q_HOME, qd=np.array([0.3, -0.2, 0.1, 0.2, 0.1, 0.3]))
    mujoco.mj_forward(scene.model, scene.data)
    v = scene.node_velocities()
    p0 = scene.node_positions()
    h = 1e-6
    scene.data.qpos[:] = scene.data.qpos  # integrate positions by h with the same qvel
    mujoco.mj_integratePos(scene.model, scene.data.qpos, scene.data.qvel, h)
    mujoco.mj_kinematics(scene.model, scene.data)
    np.testing.assert_allclose((scene.node_positions() - p0) / h, v, atol=1e-4)


def test_clamp_twist_is_the_clamp_origins_and_the_robots_jacobian_twist(scene):
    """The recorded twist is what a robot reports as jacobian(q) @ qd, at the clamp origin
    (not at the clamp body's inertial frame, 0.15 m away)."""
    from cablefx.robot import jacobian
    from cablefx.sim.trajectory import Q_HOME

    q = Q_HOME + np.array([0.2, -0.3, 0.4, 0.1, -0.5, 0.3])
    qd = np.array([0.5, -0.4, 0.3, 0.8, -0.6, 0.9])
    scene.set_robot_state(q, qd=qd)
    mujoco.mj_forward(scene.model, scene.data)
    twist = scene.clamp_twist()
    p0 = scene.clamp_pose()[:3, 3]
    h = 1e-6
    mujoco.mj_integratePos(scene.model, scene.data.qpos, scene.data.qvel, h)
    mujoco.mj_kinematics(scene.model, scene.data)
    np.testing.assert_allclose((scene.clamp_pose()[:3, 3] - p0) / h, twist[:3], atol=1e-5)
    np.testing.assert_allclose(jacobian(q) @ qd, twist, atol=1e-6)


def test_cable_only_scene_refuses_robot_calls():
    s = Scene(CableSpec(n_segments=10), SimSettings(n_subchains=2), None)
    with pytest.raises(ConfigError):
        s.wrist_wrench()
    with pytest.raises(ConfigError, match="4, 4"):
        s.set_clamp_pose(np.eye(3))

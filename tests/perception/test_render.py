"""Rendered frames of a settled cable with marker cubes: accuracy, occlusion, conventions."""

import mujoco
import numpy as np
import pytest
from tests.sim.conftest import clamp_pose

from cablefx.config import CableSpec
from cablefx.perception import CameraSpec, MarkerCubes, detect_markers, look_at
from cablefx.sim.camera import SceneCamera, mujoco_camera_rotation
from cablefx.sim.config import SimSettings
from cablefx.sim.scene import Scene
from cablefx.sim.static import damped_step

CUBES = MarkerCubes(nodes=(5, 9, 14, 18, 23, 29, 36, 43))
CAMERA = CameraSpec.from_fovy(1280, 960, 45.0, look_at([0.2, -0.75, 0.1], [0.2, 0.0, 0.0]))


def _settled_scene(twist_stride: int):
    spec = CableSpec()
    # The static solver's relaxation (heavy armature, 8 ms steps, kinetic damping).
    settings = SimSettings(
        cable_armature=8e-5 * spec.n_segments, n_subchains=5, twist_stride=twist_stride
    )
    scene = Scene(spec, settings, None, markers=CUBES, camera=CAMERA)
    m, d = scene.model, scene.data
    m.opt.timestep = 0.008
    m.eq_solref[:, 0] = 0.016
    scene.set_clamp_pose(clamp_pose([0.0, 0.0, 0.3], [0, 0, -1]))
    scene.set_fixture_pose(clamp_pose([0.4, 0.0, 0.3], [0, 0, -1]))
    scene.shape_cable()
    ke = 0.0
    for _ in range(600):
        ke = damped_step(m, d, ke)
    mujoco.mj_forward(m, d)
    assert np.max(np.abs(d.qvel)) < 1e-3
    return scene, SceneCamera(scene), scene.node_positions()[list(CUBES.nodes)]


@pytest.fixture(scope="module")
def settled():
    # The twist discretisation sets each cube's roll about the cable, hence which faces this
    # camera sees head-on. This scene (a twist hinge at every node) is the one the accuracy
    # figures were established on; the default stride's scene is tested below.
    scene, cam, truth = _settled_scene(twist_stride=1)
    yield scene, cam, truth
    cam.close()


def test_default_twist_scene_measures_every_visible_marker_within_2_mm():
    # Cube 7 here shows one face at 18 deg and 30 px with its edges nearly parallel to the
    # pixel grid: the old mid-level edge crossing put it 9 mm off (5 mm of it depth from a
    # 0.2 px corner bias, the rest a flipped tilt); the blurred-step edge fit measures it
    # (docs/perception.md, "Near-frontal markers").
    scene, cam, truth = _settled_scene(twist_stride=SimSettings.twist_stride)
    try:
        frame = measure(cam.render())
    finally:
        cam.close()
    err_mm = 1000 * np.linalg.norm(frame.positions - truth, axis=1)
    seen = ~frame.missing
    assert seen.sum() >= 6
    assert np.all(err_mm[seen] < 2.0), err_mm


def measure(img):
    return detect_markers(
        img, CAMERA, CUBES.marker_size, CUBES.cube_size, CUBES.ids_to_points(), timestamp=0.5
    )


def test_camera_element_follows_the_opencv_pose(settled):
    scene, _, _ = settled
    cam = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_CAMERA, "camera")
    np.testing.assert_allclose(scene.data.cam_xpos[cam], CAMERA.pose[:3, 3], atol=1e-9)
    r = scene.data.cam_xmat[cam].reshape(3, 3)
    np.testing.assert_allclose(r, mujoco_camera_rotation(CAMERA.pose), atol=1e-9)
    # MuJoCo looks along its -z: that is OpenCV's +z (the optical axis).
    np.testing.assert_allclose(-r[:, 2], CAMERA.pose[:3, 2], atol=1e-9)


def test_marker_mass_is_added_to_the_cable(settled):
    scene, _, _ = settled
    m = scene.model
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(m.nbody)]
    cable = [i for i, n in enumerate(names) if n.startswith(("seg", "ghost", "stub"))]
    assert m.body_mass[cable].sum() == pytest.approx(1.5 + 1e-3 + len(CUBES.nodes) * CUBES.mass)


def test_static_frame_measures_visible_markers_within_2_mm(settled):
    scene, cam, truth = settled
    frame = measure(cam.render())
    assert frame.timestamp == 0.5
    err_mm = 1000 * np.linalg.norm(frame.positions - truth, axis=1)
    seen = ~frame.missing
    assert seen.sum() >= 6, frame.info  # this view sees a good face of nearly every cube
    assert np.all(err_mm[seen] < 2.0), err_mm
    for k, ok in enumerate(seen):
        assert (frame.info[k].status == "ok") == ok


def test_occluded_marker_is_nan_never_a_wrong_point(settled):
    scene, cam, truth = settled
    base = measure(cam.render())
    j = int(np.flatnonzero(~base.missing)[len(CUBES.nodes) // 2 - 1])
    eye = CAMERA.pose[:3, 3]
    # An opaque box on the line of sight, 40 % of the way to the cube, hiding it whole.
    box = (eye + 0.6 * (truth[j] - eye), np.array([0.03, 0.01, 0.03]))
    frame = measure(cam.render(boxes=[box]))
    assert frame.missing[j] and frame.info[j].status == "unseen"
    others = ~frame.missing
    err_mm = 1000 * np.linalg.norm(frame.positions[others] - truth[others], axis=1)
    assert np.all(err_mm < 2.0)
    assert others.sum() >= base.missing.size - base.missing.sum() - 2  # the box hides little else

"""The OpenCV path alone (no MuJoCo): markers drawn with a known projection are recovered."""

import cv2
import numpy as np
import pytest

from cablefx.perception import CameraSpec, MarkerCubes, detect_markers, look_at, marker_image
from cablefx.perception.detect import marker_poses

MARKER, CUBE = 0.01875, 0.025


def draw_face(img, camera, r_cam_face, t_cam_face, marker_id):
    """Warp a face texture (marker + white margin, CUBE wide) onto ``img`` in place."""
    # 64 px for the CUBE-wide face, about its imaged size: warping a much finer texture
    # without prefiltering aliases, snapping the marker's edges to whole pixels.
    tex = cv2.resize(marker_image(marker_id, 384, 64), (64, 64), interpolation=cv2.INTER_AREA)
    n = tex.shape[0]
    h = CUBE / 2
    # Texture pixel centres (OpenCV convention): pixel i spans [i - 0.5, i + 0.5].
    face = np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]])
    src = np.array([[-0.5, -0.5], [n - 0.5, -0.5], [n - 0.5, n - 0.5], [-0.5, n - 0.5]])
    pc = face @ r_cam_face.T + t_cam_face
    dst = (pc[:, :2] / pc[:, 2:]) * [camera.fx, camera.fy] + [camera.cx, camera.cy]
    hom = cv2.getPerspectiveTransform(src.astype(np.float32), dst.astype(np.float32))
    warped = cv2.warpPerspective(tex, hom, (camera.width, camera.height), flags=cv2.INTER_LINEAR)
    mask = cv2.warpPerspective(
        np.full_like(tex, 255), hom, (camera.width, camera.height), flags=cv2.INTER_LINEAR
    )
    a = mask.astype(float) / 255
    img[:] = (img * (1 - a) + warped * a).round().astype(np.uint8)


def rot(axis, deg):
    return cv2.Rodrigues(np.radians(deg) * np.asarray(axis, float))[0]


@pytest.fixture
def camera():
    return CameraSpec.from_fovy(1280, 960, 45.0, look_at([0.0, -0.6, 0.2], [0.0, 0.0, 0.0]))


def test_look_at_and_projection_match_opencv(camera):
    r = camera.pose[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    pts = np.random.default_rng(0).uniform(-0.2, 0.2, (10, 3))
    r_cw = r.T
    t_cw = -r.T @ camera.pose[:3, 3]
    ref, _ = cv2.projectPoints(pts, cv2.Rodrigues(r_cw)[0], t_cw, camera.K, camera.dist)
    np.testing.assert_allclose(camera.project(pts), ref.reshape(-1, 2), atol=1e-9)
    # The target is on the optical axis; world z (up) is image up (decreasing v).
    np.testing.assert_allclose(camera.project([0, 0, 0]), [[camera.cx, camera.cy]], atol=1e-9)
    assert camera.project([0, 0, 0.05])[0, 1] < camera.cy


@pytest.mark.parametrize("tilt", [0.0, 25.0, 45.0])
def test_marker_pose_recovered_from_a_projected_marker(camera, tilt):
    img = np.full((camera.height, camera.width), 90, np.uint8)
    # Face frame in the camera frame: facing the camera (normal along -z), marker upright.
    r = rot([0, 1, 0], tilt) @ rot([1, 0, 0], 15.0) @ np.diag([1.0, -1.0, -1.0])
    t = np.array([0.03, -0.02, 0.5])
    draw_face(img, camera, r, t, 7)
    poses = marker_poses(img, camera, MARKER)
    assert set(poses) == {7}
    r_est, t_est, err = poses[7]
    assert err < 0.3
    assert np.linalg.norm(t_est - t) < 2e-3
    # Seen nearly face-on, the normal is the weak part of a small marker's pose (IPPE), but
    # a few degrees move the cube centre, half an edge behind, by well under a millimetre.
    assert np.degrees(np.arccos(np.clip(r_est[:, 2] @ r[:, 2], -1, 1))) < 4.0


def test_cube_centre_from_two_faces_and_unknown_ids_ignored():
    # From 45 deg above, so that both the -y and the +z face are seen well.
    camera = CameraSpec.from_fovy(1280, 960, 45.0, look_at([0.0, -0.4, 0.4], [0.0, 0.0, 0.0]))
    cubes = MarkerCubes(nodes=(4,))
    img = np.full((camera.height, camera.width), 90, np.uint8)
    # Cube at a known world point, turned so that two faces (-y and +z) face the camera.
    centre_w = np.array([0.02, 0.01, 0.03])
    r_wc, t_wc = camera.pose[:3, :3], camera.pose[:3, 3]
    r_w_cube = rot([0, 0, 1], 20.0)
    from cablefx.perception.markers import FACE_FRAMES

    for face in ("-y", "+z"):
        f = FACE_FRAMES[face]
        r_c_face = r_wc.T @ r_w_cube @ f
        t_c_face = r_wc.T @ (centre_w + r_w_cube @ f[:, 2] * CUBE / 2 - t_wc)
        draw_face(img, camera, r_c_face, t_c_face, cubes.marker_id(0, face))
    # A marker whose ID is not a cube's.
    draw_face(img, camera, np.diag([1.0, -1.0, -1.0]), np.array([-0.1, 0.0, 0.5]), 40)
    frame = detect_markers(img, camera, MARKER, CUBE, cubes.ids_to_points(), timestamp=1.25)
    assert frame.timestamp == 1.25
    assert frame.info[0].status == "ok" and len(frame.info[0].ids) == 2
    assert np.linalg.norm(frame.positions[0] - centre_w) < 1e-3
    assert 40 in frame.ignored_ids


def test_blank_image_gives_nan(camera):
    img = np.full((camera.height, camera.width, 3), 200, np.uint8)
    pos, info = detect_markers(img, camera, MARKER, CUBE, {0: 0, 1: 1})
    assert pos.shape == (2, 3) and np.all(np.isnan(pos))
    assert [i.status for i in info] == ["unseen", "unseen"]

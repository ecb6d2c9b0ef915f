"""MuJoCo side of the camera measurement: marker-cube MJCF, the camera element, rendering.

Camera conventions: :class:`cablefx.perception.CameraSpec` poses are OpenCV camera frames
(+z forward, +y down the image); a MuJoCo camera looks along its −z with +y up the image. The
two differ by a half turn about x: ``R_mujoco = R_opencv @ diag(1, -1, -1)``.
"""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from cablefx.perception.camera import CameraSpec
from cablefx.perception.markers import FACE_FRAMES, MarkerCubes, face_texture_png

CAMERA_NAME = "camera"
PLATE_THICKNESS = 0.001  # m: thin enough that the marker faces lie on the cube surface
OPENCV_TO_MUJOCO = np.diag([1.0, -1.0, -1.0])
MARKER_WHITE = 0.65  # texture tint: headlight (0.7) + the scene's top light (0.7) stay < 1


def _v(x: np.ndarray | tuple | list) -> str:
    return " ".join(f"{float(v):.10g}" for v in np.ravel(x))


def _quat(r: np.ndarray) -> str:
    x, y, z, w = Rotation.from_matrix(r).as_quat()
    return _v([w, x, y, z])


def mujoco_camera_rotation(pose: np.ndarray) -> np.ndarray:
    """MuJoCo camera orientation (3, 3) in the world for an OpenCV ``T_world_camera``."""
    return np.asarray(pose, float)[:3, :3] @ OPENCV_TO_MUJOCO


def check_renderable(camera: CameraSpec) -> None:
    """MuJoCo renders square pixels around the image centre and without distortion."""
    if not (
        np.isclose(camera.fx, camera.fy, rtol=1e-9)
        and np.isclose(camera.cx, (camera.width - 1) / 2)
        and np.isclose(camera.cy, (camera.height - 1) / 2)
        and not np.any(camera.dist)
    ):
        raise ValueError(
            "MuJoCo renders only ideal cameras: fx == fy, centred principal point, no distortion "
            "(use CameraSpec.from_fovy)"
        )


def camera_xml(camera: CameraSpec, name: str = CAMERA_NAME) -> str:
    """A fixed ``<camera>`` for the worldbody; ``fovy`` is in degrees whatever the compiler."""
    check_renderable(camera)
    return (
        f'<camera name="{name}" pos="{_v(camera.pose[:3, 3])}" '
        f'quat="{_quat(mujoco_camera_rotation(camera.pose))}" fovy="{camera.fovy_deg:.10g}"/>'
    )


def visual_xml(camera: CameraSpec) -> str:
    """Off-screen buffer large enough for the camera, and a headlight (it travels with the
    rendering camera, as a ring light on a real one)."""
    return (
        f'<visual><global offwidth="{camera.width}" offheight="{camera.height}"/>'
        '<headlight ambient="0.2 0.2 0.2" diffuse="0.5 0.5 0.5" specular="0 0 0"/></visual>'
    )


def marker_assets(cubes: MarkerCubes) -> tuple[str, dict[str, bytes]]:
    """``<asset>`` body (textures and materials) and the PNG files it names.

    Material ``aruco{id}`` shows marker ``id``; ``cube_plain`` is the white of the bare faces.
    The markers' white is a light grey (``MARKER_WHITE``) so that no light in the scene
    saturates it: a clipped white eats into the anti-aliased edge pixels, shrinking the
    imaged marker by a fraction of a pixel and pushing its estimate ~1 % too far away.
    """
    xml = ['<material name="cube_plain" rgba="1 1 1 1" specular="0" shininess="0"/>']
    files = {}
    for j in range(len(cubes.nodes)):
        for f in cubes.faces:
            i = cubes.marker_id(j, f)
            files[f"aruco{i}.png"] = face_texture_png(cubes, i)
            xml.append(
                f'<texture name="aruco{i}" type="2d" file="aruco{i}.png"/>'
                f'<material name="aruco{i}" texture="aruco{i}" rgba="{_v([MARKER_WHITE] * 3)} 1" '
                'specular="0" shininess="0"/>'
            )
    return "".join(xml), files


def cube_geoms(cubes: MarkerCubes, cube: int) -> str:
    """Six thin plates forming cube ``cube`` around its node (in the node's segment frame).

    Each plate is its own geom so each face shows its own texture: MuJoCo maps a 2-D texture
    onto every face of a box, and a plate's outer (+z) face shows the image upright, as the
    marker frame of OpenCV expects. The cube's mass is spread evenly over the plates.
    """
    s, th = cubes.cube_size, PLATE_THICKNESS
    mass = cubes.mass / 6
    out = []
    for face, frame in FACE_FRAMES.items():
        mat = f"aruco{cubes.marker_id(cube, face)}" if face in cubes.faces else "cube_plain"
        out.append(
            f'<geom name="cube{cube}_{face}" type="box" size="{s / 2:.10g} {s / 2:.10g} '
            f'{th / 2:.10g}" pos="{_v((s - th) / 2 * frame[:, 2])}" quat="{_quat(frame)}" '
            f'mass="{mass:.10g}" material="{mat}"/>'
        )
    return "".join(out)


def add_box_geom(scene: mujoco.MjvScene, pos: np.ndarray, size: np.ndarray, rgba=None) -> None:
    """Append an extra opaque box (centre (3,), half sizes (3,), m) to a rendering scene
    (an occluder that is only seen, never simulated)."""
    if scene.ngeom >= scene.maxgeom:
        raise RuntimeError("rendering scene is full")
    rgba = np.array([0.4, 0.3, 0.2, 1.0] if rgba is None else rgba, dtype=np.float32)
    mujoco.mjv_initGeom(
        scene.geoms[scene.ngeom],
        mujoco.mjtGeom.mjGEOM_BOX,
        np.asarray(size, float),
        np.asarray(pos, float),
        np.eye(3).ravel(),
        rgba,
    )
    scene.ngeom += 1


class SceneCamera:
    """Off-screen renderer of a :class:`cablefx.sim.scene.Scene` built with ``camera=``.

    Parameters
    ----------
    scene : Scene
        Built with a ``camera`` (its ``CameraSpec`` gives the image size).
    """

    def __init__(self, scene) -> None:
        if scene.camera is None:
            raise ValueError("the scene was built without a camera")
        self.scene, self.camera = scene, scene.camera
        self._renderer = mujoco.Renderer(scene.model, self.camera.height, self.camera.width)

    def render(self, boxes: list[tuple[np.ndarray, np.ndarray]] = ()) -> np.ndarray:
        """RGB image (height, width, 3), uint8, row 0 at the top, of the current state.

        ``boxes``: extra opaque boxes ``(centre, half sizes)`` drawn into this frame only.
        """
        r = self._renderer
        r.update_scene(self.scene.data, camera=CAMERA_NAME)
        for pos, size in boxes:
            add_box_geom(r.scene, pos, size)
        return r.render()

    def close(self) -> None:
        """Free the OpenGL context."""
        self._renderer.close()

    def __enter__(self) -> SceneCamera:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

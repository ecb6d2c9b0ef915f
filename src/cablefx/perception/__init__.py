"""Camera measurement of the cable's feature points (ArUco marker cubes; OpenCV, no MuJoCo).

The same code measures rendered and real images, given the camera's intrinsics and extrinsics.
"""

from cablefx.perception.camera import CameraSpec, look_at
from cablefx.perception.detect import MarkerFrame, PointInfo, detect_markers, marker_poses
from cablefx.perception.markers import FACE_FRAMES, MarkerCubes, marker_image

__all__ = [
    "FACE_FRAMES",
    "CameraSpec",
    "MarkerCubes",
    "MarkerFrame",
    "PointInfo",
    "detect_markers",
    "look_at",
    "marker_image",
    "marker_poses",
]

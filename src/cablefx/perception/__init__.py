"""Camera measurement of the cable's feature points (ArUco marker cubes; OpenCV, no MuJoCo).

The same code measures rendered and real images, given the camera's intrinsics and extrinsics.
The OpenCV names load on first use, so that the plain-NumPy marker tracking
(:mod:`cablefx.perception.tracking`, used by the estimator's feature path) needs no OpenCV.
"""

from importlib import import_module
from typing import Any

_LAZY = {
    "CameraSpec": "camera",
    "look_at": "camera",
    "MarkerFrame": "detect",
    "PointInfo": "detect",
    "detect_markers": "detect",
    "marker_poses": "detect",
    "FACE_FRAMES": "markers",
    "MarkerCubes": "markers",
    "marker_image": "markers",
    "MarkerTracker": "tracking",
    "TrackerConfig": "tracking",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'cablefx.perception' has no attribute {name!r}")
    return getattr(import_module(f"cablefx.perception.{_LAZY[name]}"), name)

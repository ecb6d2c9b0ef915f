"""Camera measurement of the cable's feature points (ArUco marker cubes; OpenCV, no MuJoCo).

The same code measures rendered and real images, given the camera's intrinsics and extrinsics.
The OpenCV names load on first use, so that the plain-NumPy marker tracking
(:mod:`cablefx.perception.tracking`, used by the estimator's feature path) needs no OpenCV.
"""

from cablefx.lazy import lazy_getattr

_LAZY = {
    "CameraSpec": "cablefx.perception.camera",
    "look_at": "cablefx.perception.camera",
    "MarkerFrame": "cablefx.perception.detect",
    "PointInfo": "cablefx.perception.detect",
    "detect_markers": "cablefx.perception.detect",
    "marker_poses": "cablefx.perception.detect",
    "FACE_FRAMES": "cablefx.perception.markers",
    "MarkerCubes": "cablefx.perception.markers",
    "marker_image": "cablefx.perception.markers",
    "MarkerTracker": "cablefx.perception.tracking",
    "TrackerConfig": "cablefx.perception.tracking",
}

__all__ = sorted(_LAZY)


__getattr__ = lazy_getattr(__name__, _LAZY)

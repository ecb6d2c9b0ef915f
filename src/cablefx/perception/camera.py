"""A calibrated pinhole camera in OpenCV's convention (no MuJoCo here: real cameras use it too).

Frames
------
* camera frame (OpenCV): origin at the optical centre, +z along the optical axis (forward),
  +x to the right of the image, +y down the image.
* pixel coordinates (OpenCV): ``u`` to the right, ``v`` down, the *centre* of the top-left pixel
  at (0, 0), so an image of width ``w`` spans u in [-0.5, w - 0.5].
* ``pose`` is ``T_world_camera``: it maps camera-frame points to the world,
  ``p_world = pose[:3, :3] @ p_cam + pose[:3, 3]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, eq=False)
class CameraSpec:
    """Intrinsics and extrinsics of a pinhole camera.

    Attributes
    ----------
    width, height : int
        Image size, px.
    fx, fy : float
        Focal lengths, px.
    cx, cy : float
        Principal point, px (OpenCV pixel-centre convention, see the module docstring).
    pose : ndarray (4, 4)
        ``T_world_camera`` (camera frame in OpenCV's convention), m.
    dist : ndarray (5,)
        OpenCV distortion coefficients (k1, k2, p1, p2, k3); zero for a rendered camera.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    pose: np.ndarray = field(default_factory=lambda: np.eye(4))
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))

    def __post_init__(self) -> None:
        pose = np.asarray(self.pose, dtype=float)
        if pose.shape != (4, 4):
            raise ValueError(f"pose must be (4, 4), got {pose.shape}")
        r = pose[:3, :3]
        if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
            raise ValueError("pose rotation is not a proper rotation matrix")
        object.__setattr__(self, "pose", pose)
        object.__setattr__(self, "dist", np.asarray(self.dist, dtype=float).ravel())
        if self.width <= 0 or self.height <= 0 or self.fx <= 0 or self.fy <= 0:
            raise ValueError("image size and focal lengths must be positive")

    @classmethod
    def from_fovy(
        cls, width: int, height: int, fovy_deg: float, pose: np.ndarray | None = None
    ) -> CameraSpec:
        """Ideal camera (square pixels, centred principal point) with vertical field of view.

        The principal point is the image centre, ``((w - 1) / 2, (h - 1) / 2)`` in OpenCV's
        pixel-centre convention; the focal length is ``(h / 2) / tan(fovy / 2)``, as a renderer
        (MuJoCo, OpenGL) that maps the full frustum onto the full image uses.
        """
        f = 0.5 * height / np.tan(np.radians(fovy_deg) / 2)
        return cls(
            width,
            height,
            f,
            f,
            (width - 1) / 2,
            (height - 1) / 2,
            np.eye(4) if pose is None else pose,
        )

    @property
    def fovy_deg(self) -> float:
        """Vertical field of view, degrees."""
        return float(np.degrees(2 * np.arctan(0.5 * self.height / self.fy)))

    @property
    def K(self) -> np.ndarray:  # noqa: N802 (the conventional name)
        """Camera matrix (3, 3)."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def with_pose(self, pose: np.ndarray) -> CameraSpec:
        """The same intrinsics at another pose."""
        return CameraSpec(
            self.width, self.height, self.fx, self.fy, self.cx, self.cy, pose, self.dist
        )

    def project(self, points: np.ndarray) -> np.ndarray:
        """Pixel coordinates (n, 2) of world points (n, 3), undistorted pinhole model.

        Points behind the camera come out NaN.
        """
        p = np.atleast_2d(np.asarray(points, dtype=float))
        r, t = self.pose[:3, :3], self.pose[:3, 3]
        pc = (p - t) @ r  # = R^T (p - t), row-wise
        z = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            uv = np.stack([self.fx * pc[:, 0] / z + self.cx, self.fy * pc[:, 1] / z + self.cy], 1)
        uv[z <= 0] = np.nan
        return uv


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``T_world_camera`` (4, 4), OpenCV convention, for a camera at ``eye`` looking at ``target``.

    The image's "up" (−y of the camera) is as close to the world direction ``up`` as possible.
    """
    eye, target, up = (np.asarray(v, dtype=float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)  # right = forward × up, since camera y points down
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("viewing direction is parallel to 'up'")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    t = np.eye(4)
    t[:3, :3] = np.stack([x, y, z], axis=1)
    t[:3, 3] = eye
    return t

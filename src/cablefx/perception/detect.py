"""Feature points from one camera image: ArUco detection, marker poses, cube centres.

Works on rendered and real images alike (OpenCV and NumPy only). Conventions: see
:mod:`cablefx.perception.camera` and docs/perception.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.perception.cable_prior import CablePrior, constrained_pose, tangents
from cablefx.perception.camera import CameraSpec
from cablefx.perception.markers import DICTIONARY
from cablefx.perception.refine import refine_corners

# Faces seen at more than 60 deg from their normal are foreshortened to a sliver: their
# corners, hence their normal, are poorly determined (IPPE's two solutions both fit), and the
# half-cube step inwards turns a wrong normal into a centre centimetres off. In rendered
# frames faces at 75-80 deg gave 5-70 mm errors, faces within 20 deg 0.0-0.9 mm.
MIN_COS_VIEW = 0.5
# A marker whose shortest imaged side is below this is too small for a pose, px.
MIN_SIDE_PX = 12.0
# Mean reprojection error above which a marker pose is not trusted, px.
MAX_REPROJ_PX = 1.0
# Blur-aware rejection (refine.py fits a blurred step to each edge). A marker is dropped when
# an edge could not be fitted at all (in rendered episodes the ArUco corners such markers kept
# put the cube 31-56 mm off on average), or when an edge is blurred by more than
# BLURRED_PX (1 sigma) *and* the straight blurred step explains it worse than MAX_EDGE_RMS
# (residual RMS / contrast): such edges are motion-smeared into the bit cells, and their
# faces were 2-8 mm off at 0.5-1 m/s. Sharp edges with a poor fit (partial occlusion by the
# cable, shading) stayed sub-millimetre and are kept. Chosen on 8 rendered 1 s episodes,
# 0.1-1 m/s (benchmarks/bench_camera_speed.py; the trade-off table is in docs/perception.md):
# at 60 Hz / 3 ms and 0.65 m/s point speed, (1.2 px, 0.06) missed 12 % of the points at
# 0.51 / 1.7 mm (mean / p95); (0.9, 0.03) 31 % at 0.30 / 1.1 mm; no such rule 3 % at
# 0.90 / 3.6 mm.
BLURRED_PX = 1.2
MAX_EDGE_RMS = 0.06


@dataclass(frozen=True)
class PointInfo:
    """How one feature point was measured.

    Attributes
    ----------
    ids : tuple of int
        Marker IDs whose pose entered the estimate.
    status : str
        "ok", "unseen" (no marker of the cube detected) or "inconsistent" (its faces disagree
        by more than ``max_spread``; the point is then NaN rather than possibly wrong).
    spread : float
        Largest distance of a face's cube-centre estimate from the fused one, m (0 for one face).
    reproj_px : float
        Mean reprojection error of the markers used, px (NaN when none).
    """

    ids: tuple[int, ...] = ()
    status: str = "unseen"
    spread: float = 0.0
    reproj_px: float = float("nan")


@dataclass(frozen=True)
class MarkerFrame:
    """Measured feature points of one frame; unpacks as ``(positions, info)``.

    Attributes
    ----------
    timestamp : float
        The time passed to :func:`detect_markers`, s.
    positions : ndarray (m, 3)
        Cube centres in the world frame, m; NaN rows for points not measured.
    info : list of PointInfo
        One per point.
    ignored_ids : tuple of int
        Detected IDs not used: unknown to ``ids_to_points``, seen twice, or with a bad pose.
    """

    timestamp: float
    positions: np.ndarray
    info: list[PointInfo]
    ignored_ids: tuple[int, ...] = field(default=())

    def __iter__(self):
        return iter((self.positions, self.info))

    @property
    def missing(self) -> np.ndarray:
        """Boolean mask (m,) of points not measured."""
        return np.isnan(self.positions[:, 0])


@lru_cache(maxsize=4)
def _detector(dictionary: int) -> cv2.aruco.ArucoDetector:
    params = cv2.aruco.DetectorParameters()
    # Sub-pixel corners: the pose (mostly its depth) is only as good as the corners.
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    params.cornerRefinementWinSize = 3
    return cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(dictionary), params)


def _square(size: float) -> np.ndarray:
    # OpenCV's SOLVEPNP_IPPE_SQUARE order: top-left, top-right, bottom-right, bottom-left in the
    # marker frame (x right, y up, z out of the marker towards the viewer).
    h = size / 2
    return np.array([[-h, h, 0], [h, h, 0], [h, -h, 0], [-h, -h, 0]], dtype=np.float64)


@dataclass(frozen=True)
class _Observation:
    """One decoded marker: refined corners and IPPE's pose solutions (best first)."""

    corners: np.ndarray  # (4, 2) px
    solutions: list[tuple[np.ndarray, np.ndarray, float]]  # (R, t, reprojection px)
    blur_px: np.ndarray  # (4,) fitted edge blur, px
    edge_rms: np.ndarray  # (4,) edge-fit residual / contrast


def _observe(
    image: np.ndarray, camera: CameraSpec, marker_size: float, dictionary: int
) -> tuple[dict[int, _Observation], list[int]]:
    """Decoded markers with refined corners and poses, and the IDs rejected on the way
    (seen twice, edges not fitted or blurred past a step, too small)."""
    gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    corners, ids, _ = _detector(dictionary).detectMarkers(np.ascontiguousarray(gray))
    if ids is None:
        return {}, []
    ids = ids.ravel()
    counts = {int(i): int(np.sum(ids == i)) for i in ids}
    obj = _square(marker_size)
    out, rejected = {}, []
    for c, i in zip(corners, ids, strict=True):
        if counts[int(i)] > 1:
            rejected.append(int(i))
            continue
        refined = refine_corners(gray, c.reshape(4, 2))
        if not refined.ok or (
            np.max(refined.blur_px) > BLURRED_PX and np.max(refined.rms) > MAX_EDGE_RMS
        ):
            rejected.append(int(i))
            continue
        c = refined.corners
        if np.min(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1)) < MIN_SIDE_PX:
            rejected.append(int(i))
            continue
        n, rvecs, tvecs, errs = cv2.solvePnPGeneric(
            obj,
            c.reshape(4, 1, 2).astype(np.float64),
            camera.K,
            camera.dist,
            flags=cv2.SOLVEPNP_IPPE_SQUARE,
        )
        if not n:
            rejected.append(int(i))
            continue
        errs = np.ravel(errs)
        sols = [(cv2.Rodrigues(rvecs[k])[0], np.ravel(tvecs[k]), float(errs[k])) for k in range(n)]
        sols.sort(key=lambda sol: sol[2])
        out[int(i)] = _Observation(c, sols, refined.blur_px, refined.rms)
    return out, sorted(set(rejected))


def marker_poses(
    image: np.ndarray, camera: CameraSpec, marker_size: float, dictionary: int = DICTIONARY
) -> dict[int, tuple[np.ndarray, np.ndarray, float]]:
    """Camera-frame poses of the markers detected once in ``image``.

    Parameters
    ----------
    image : ndarray (h, w) or (h, w, 3)
        Grey or RGB image, uint8.
    camera : CameraSpec
    marker_size : float
        Side of the black marker square, m.

    Returns
    -------
    dict
        ``{id: (R (3, 3), t (3,), reprojection error px)}``: marker frame to camera frame
        (OpenCV convention), t in m; IPPE's solution with the smaller reprojection error. IDs
        seen more than once are left out (ambiguous).
    """
    obs, _ = _observe(image, camera, marker_size, dictionary)
    return {i: o.solutions[0] for i, o in obs.items()}


def _fuse(
    poses: dict[int, tuple[np.ndarray, np.ndarray, float]],
    camera: CameraSpec,
    cube_size: float,
    ids_to_points: dict[int, int],
    m: int,
    max_spread: float,
) -> tuple[np.ndarray, list[PointInfo], list[int]]:
    """Cube centres (m, 3) world m from marker poses: reject, step inwards, fuse faces."""
    r_wc, t_wc = camera.pose[:3, :3], camera.pose[:3, 3]
    per_point: dict[int, list[tuple[int, np.ndarray, float, float]]] = {}
    ignored = []
    for mid, (r, t, err) in poses.items():
        if mid not in ids_to_points:
            ignored.append(mid)
            continue
        normal = r[:, 2]  # outward face normal, camera frame
        cos_view = float(-normal @ t / np.linalg.norm(t))
        if err > MAX_REPROJ_PX or cos_view < MIN_COS_VIEW:
            ignored.append(mid)
            continue
        centre = r_wc @ (t - 0.5 * cube_size * normal) + t_wc
        per_point.setdefault(ids_to_points[mid], []).append((mid, centre, cos_view, err))
    positions = np.full((m, 3), np.nan)
    info = [PointInfo() for _ in range(m)]
    for j, faces in per_point.items():
        ids = tuple(f[0] for f in faces)
        c = np.array([f[1] for f in faces])
        w = np.array([f[2] for f in faces])
        fused = w @ c / w.sum()
        spread = float(np.max(np.linalg.norm(c - fused, axis=1)))
        reproj = float(np.mean([f[3] for f in faces]))
        if spread > max_spread:
            info[j] = PointInfo(ids, "inconsistent", spread, reproj)
            continue
        positions[j] = fused
        info[j] = PointInfo(ids, "ok", spread, reproj)
    return positions, info, ignored


def _prior_poses(
    obs: dict[int, _Observation],
    camera: CameraSpec,
    marker_size: float,
    ids_to_points: dict[int, int],
    prior: CablePrior,
    positions: np.ndarray,
) -> dict[int, tuple[np.ndarray, np.ndarray, float]]:
    """Marker poses re-fitted under the tangent prior, the tangents from ``positions``."""
    tau_world = tangents(positions, prior.along)
    r_cw = camera.pose[:3, :3].T
    obj = _square(marker_size)
    out = {}
    for mid, o in obs.items():
        j = ids_to_points.get(mid)
        axis = prior.axes.get(mid)
        if j is None or axis is None or j >= len(tau_world) or np.isnan(tau_world[j, 0]):
            out[mid] = o.solutions[0]
            continue
        pts = o.corners.reshape(4, 1, 2).astype(np.float64)
        normalized = cv2.undistortPoints(pts, camera.K, camera.dist).reshape(4, 2)
        starts = [(r, t) for r, t, _ in o.solutions]
        out[mid] = constrained_pose(
            obj,
            normalized,
            camera.fx,
            starts,
            np.asarray(axis, float),
            r_cw @ tau_world[j],
            prior.sigma,
        )
    return out


def detect_markers(
    image: np.ndarray,
    camera: CameraSpec,
    marker_size: float,
    cube_size: float,
    ids_to_points: dict[int, int],
    timestamp: float = 0.0,
    n_points: int | None = None,
    max_spread: float = 0.004,
    dictionary: int = DICTIONARY,
    prior: CablePrior | None = None,
) -> MarkerFrame:
    """Measure the world positions of the marker cubes' centres in one image.

    Each detected marker's pose comes from ``cv2.solvePnP`` (IPPE_SQUARE) with the known marker
    size; the cube centre lies half the cube edge behind the face centre, along the face's
    inward normal; it is moved to the world with ``camera.pose``. The faces seen of one cube are
    averaged, weighted by the cosine of their viewing angle. With a ``prior``, the poses are
    then re-fitted twice with the cable's tangent (from the points just measured) pinning the
    faces' tilt (:mod:`cablefx.perception.cable_prior`).

    Parameters
    ----------
    image : ndarray (h, w) or (h, w, 3)
        Grey or RGB image, uint8, undistorted or with ``camera.dist`` describing it.
    camera : CameraSpec
        Intrinsics and ``T_world_camera``.
    marker_size, cube_size : float
        Black-square side and cube edge, m.
    ids_to_points : dict
        ``{marker id: feature-point index}``; other IDs are ignored.
    timestamp : float
        Capture time, s, copied into the result.
    n_points : int, optional
        Number of feature points (default: largest index in ``ids_to_points`` + 1).
    max_spread : float
        Faces of a cube whose estimates lie farther than this from their mean make the point
        NaN ("inconsistent"): a missing point is safer than a wrong one. m.
    prior : CablePrior, optional
        The cubes' places along the cable and their faces' cable axes
        (:meth:`cablefx.perception.MarkerCubes.cable_prior`); None: every face on its own.

    Returns
    -------
    MarkerFrame
        ``positions`` (m, 3), world frame, m, NaN where not measured; per-point ``info``.
    """
    m = n_points if n_points is not None else max(ids_to_points.values(), default=-1) + 1
    if prior is not None and len(prior.along) != m:
        raise ConfigError(
            f"the cable prior describes {len(prior.along)} points, the markers {m} "
            "(build it with MarkerCubes.cable_prior() of the same cubes)"
        )
    obs, rejected = _observe(image, camera, marker_size, dictionary)
    poses = {i: o.solutions[0] for i, o in obs.items()}
    positions, info, ignored = _fuse(poses, camera, cube_size, ids_to_points, m, max_spread)
    if prior is not None:
        # Twice: the first tangents come from points some of which have a wrong tilt.
        for _ in range(2):
            poses = _prior_poses(obs, camera, marker_size, ids_to_points, prior, positions)
            positions, info, ignored = _fuse(poses, camera, cube_size, ids_to_points, m, max_spread)
    return MarkerFrame(float(timestamp), positions, info, tuple(sorted({*ignored, *rejected})))

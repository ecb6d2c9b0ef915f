"""The cable-tangent prior on a marker's pose (fixes the near-frontal tilt ambiguity).

A small marker seen nearly face-on has an ill-conditioned tilt: its four corners move by a
few hundredths of a pixel when the face turns by tens of degrees, so a 0.2 px corner error
can turn the normal by 30 deg, and the cube centre, half a cube behind the face along that
normal, lands centimetres off. The cube, though, turns with its cable segment: its x axis
(the cable's direction) lies in every lateral face. The tangent of the cable at a cube is
known roughly from the neighbouring cubes, and that is enough to pin the tilt:

    minimise  sum_corners |proj(R X_i + t) - u_i|^2 / sigma_px^2 + |(R a) x tau|^2 / sigma^2

over the marker pose (R, t), with ``a`` the cable direction in the marker frame (a lateral
face: an in-plane axis; a ±x face: its normal) and ``tau`` the cable's unit tangent in the
camera frame. A well-seen marker's corners dominate; a near-frontal one's tilt follows the
tangent. See docs/perception.md, "The cable-tangent prior".
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.optimize import least_squares

from cablefx.config.errors import ConfigError

#: Corner noise assumed by the prior's weighting, px (refined corners of rendered markers are
#: 0.02-0.2 px off).
SIGMA_PX = 0.1


@dataclass(frozen=True)
class CablePrior:
    """Where the marker cubes sit along the cable and how their faces lie on it.

    Attributes
    ----------
    along : tuple of float
        Position of each feature point along the cable, any unit proportional to arc length
        (node indices of equal segments do); shape (m,).
    axes : dict
        ``{marker id: (3,) unit vector}``: the cable's direction (the cube's x axis) in that
        marker's frame (OpenCV marker frame: x right, y up, z out of the face).
    sigma : float
        Trust in the tangent estimated from the neighbouring cubes, rad (1 sigma).
    """

    along: tuple[float, ...]
    axes: dict[int, np.ndarray] = field(default_factory=dict)
    sigma: float = 0.03

    def __post_init__(self) -> None:
        try:
            along = tuple(float(a) for a in self.along)
        except (TypeError, ValueError):
            along = ()
        if len(along) < 3 or len(set(along)) != len(along) or not np.all(np.isfinite(along)):
            raise ConfigError(
                f"cable prior: along must be >= 3 distinct finite positions, got {self.along!r}"
            )
        sigma = self.sigma
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not sigma > 0:
            raise ConfigError(f"cable prior: sigma must be an angle > 0 (rad), got {sigma!r}")
        if not np.isfinite(sigma):
            raise ConfigError(f"cable prior: sigma must be finite (rad), got {sigma!r}")
        object.__setattr__(self, "along", along)


def tangents(positions: np.ndarray, along: tuple[float, ...]) -> np.ndarray:
    """Unit cable tangents (m, 3) at the points, from a quadratic through each point and its
    two nearest measured neighbours along the cable; NaN where fewer than three are measured.

    Parameters
    ----------
    positions : ndarray (m, 3)
        Measured points, m, NaN rows where missing.
    along : tuple of float (m,)
        Their positions along the cable (see :class:`CablePrior`).
    """
    s = np.asarray(along, float)
    ok = np.flatnonzero(np.isfinite(positions[:, 0]))
    out = np.full(positions.shape, np.nan)
    if len(ok) < 3:
        return out
    for j in range(len(s)):
        near = ok[np.argsort(np.abs(s[ok] - s[j]), kind="stable")[:3]]
        ds = s[near] - s[j]
        a = np.stack([np.ones_like(ds), ds, ds**2], axis=1)
        coef = np.linalg.lstsq(a, positions[near], rcond=None)[0]
        norm = np.linalg.norm(coef[1])
        if norm > 0:
            out[j] = coef[1] / norm
    return out


def constrained_pose(
    obj: np.ndarray,
    normalized: np.ndarray,
    f_px: float,
    starts: list[tuple[np.ndarray, np.ndarray]],
    axis: np.ndarray,
    tangent: np.ndarray,
    sigma: float,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Marker pose that fits the corners and keeps ``axis`` along the cable's ``tangent``.

    Parameters
    ----------
    obj : ndarray (4, 3)
        Marker corners in the marker frame, m.
    normalized : ndarray (4, 2)
        Their undistorted image positions, normalised (x/z, y/z).
    f_px : float
        Focal length, px (turns normalised residuals into pixels).
    starts : list of (R (3, 3), t (3,))
        Initial poses (IPPE's two solutions); the best local optimum is kept.
    axis : ndarray (3,)
        The cable's direction in the marker frame.
    tangent : ndarray (3,)
        The cable's unit tangent in the camera frame (its sign does not matter).
    sigma : float
        Tangent trust, rad.

    Returns
    -------
    R : ndarray (3, 3), t : ndarray (3,), reprojection error : float
        Marker frame to camera frame (m); RMS corner reprojection error of that pose, px.
    """

    def residuals(x: np.ndarray) -> np.ndarray:
        r, _ = cv2.Rodrigues(x[:3])
        p = obj @ r.T + x[3:]
        e = (p[:, :2] / p[:, 2:] - normalized).ravel() * (f_px / SIGMA_PX)
        return np.concatenate([e, np.cross(r @ axis, tangent) / sigma])

    best = None
    for r0, t0 in starts:
        x0 = np.concatenate([cv2.Rodrigues(r0)[0].ravel(), t0])
        sol = least_squares(residuals, x0, method="lm", xtol=1e-10)
        if best is None or sol.cost < best.cost:
            best = sol
    r, _ = cv2.Rodrigues(best.x[:3])
    reproj = float(np.sqrt(np.mean(best.fun[:8] ** 2)) * SIGMA_PX)
    return r, best.x[3:].copy(), reproj

"""Sub-pixel marker corners from the marker's four straight edges.

``cv2.cornerSubPix`` (ArUco's CORNER_REFINE_SUBPIX) is meant for X-junctions; on the convex
corners of a blurred black square it drifts into the square by ~0.4 px, which shrinks a 30 px
marker by ~3 % and puts it ~3 % too far away (2 cm at 0.75 m). Here each edge is located
where the intensity crosses halfway between the black border and the white quiet zone, a
position that symmetric blur (optics, anti-aliasing, motion) leaves unbiased, and the corners
are the intersections of the lines fitted to those edge points. Lens distortion must have been
removed first (edges must be straight).
"""

from __future__ import annotations

import numpy as np


def _bilinear(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    h, w = img.shape
    x = np.clip(x, 0, w - 1.001)
    y = np.clip(y, 0, h - 1.001)
    x0, y0 = np.floor(x).astype(int), np.floor(y).astype(int)
    fx, fy = x - x0, y - y0
    a = img[y0, x0] * (1 - fx) + img[y0, x0 + 1] * fx
    b = img[y0 + 1, x0] * (1 - fx) + img[y0 + 1, x0 + 1] * fx
    return a * (1 - fy) + b * fy


def _edge_line(
    img: np.ndarray, p0: np.ndarray, p1: np.ndarray, centre: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """Line (point, unit direction) through the mid-level crossings along edge p0 -> p1."""
    d = p1 - p0
    length = float(np.linalg.norm(d))
    if length < 4:
        return None
    d /= length
    n = np.array([-d[1], d[0]])
    if n @ (p0 - centre) < 0:  # normal pointing out of the marker (dark -> bright)
        n = -n
    # Profile half-width: within the one-cell black border (side / 6) and the white margin.
    half = float(np.clip(0.12 * length, 1.5, 4.0))
    s = np.linspace(-half, half, int(40 * half) + 1)
    ts = np.linspace(0.2, 0.8, max(5, int(length * 0.6)))  # clear of the corners
    pts = p0 + ts[:, None] * (p1 - p0)
    xs = pts[:, 0, None] + s[None, :] * n[0]
    ys = pts[:, 1, None] + s[None, :] * n[1]
    prof = _bilinear(img, xs, ys)  # (samples, profile)
    lo, hi = prof[:, : len(s) // 4].mean(1), prof[:, -len(s) // 4 :].mean(1)
    edge_pts = []
    for k in range(len(ts)):
        if hi[k] - lo[k] < 20:  # no contrast: occluded or blurred away
            continue
        mid = 0.5 * (lo[k] + hi[k])
        above = np.nonzero(prof[k] >= mid)[0]
        if len(above) == 0 or above[0] == 0:
            continue
        i = above[0]
        f = (mid - prof[k, i - 1]) / (prof[k, i] - prof[k, i - 1])
        edge_pts.append(pts[k] + (s[i - 1] + f * (s[i] - s[i - 1])) * n)
    if len(edge_pts) < 3:
        return None
    e = np.array(edge_pts)
    c = e.mean(0)
    _, _, vt = np.linalg.svd(e - c)
    return c, vt[0]


def _intersect(l1: tuple[np.ndarray, np.ndarray], l2: tuple[np.ndarray, np.ndarray]):
    (p, u), (q, v) = l1, l2
    a = np.array([u, -v]).T
    if abs(np.linalg.det(a)) < 1e-6:
        return None
    s = np.linalg.solve(a, q - p)
    return p + s[0] * u


def refine_corners(gray: np.ndarray, corners: np.ndarray, max_shift: float = 2.0) -> np.ndarray:
    """Refined corners (4, 2) of one marker, px; the input where refinement fails.

    Parameters
    ----------
    gray : ndarray (h, w)
        Grey image.
    corners : ndarray (4, 2)
        Approximate corners in ArUco order (clockwise in the image), px.
    max_shift : float
        A refined corner farther than this from its input is rejected (keeps the input), px.
    """
    c = np.asarray(corners, dtype=float).reshape(4, 2)
    img = gray.astype(np.float64)
    centre = c.mean(0)
    lines = [_edge_line(img, c[k], c[(k + 1) % 4], centre) for k in range(4)]
    if any(line is None for line in lines):
        return c
    out = c.copy()
    for k in range(4):
        # Corner k joins edge k-1 (into it) and edge k (out of it).
        p = _intersect(lines[k - 1], lines[k])
        if p is None or np.linalg.norm(p - c[k]) > max_shift:
            return c
        out[k] = p
    return out

"""Sub-pixel marker corners from the marker's four straight edges, and how blurred they are.

Each edge is located by fitting a blurred straight step to the pixels of a band along it,

    I(p) = lo + (hi - lo) * Phi((n . (p - p_mid) - a - b * s) / sigma),

with ``Phi`` the normal CDF, ``s`` the position along the edge (px), ``a`` the edge's offset and
``b`` its slope against the first guess, ``sigma`` its blur (px) and ``lo``/``hi`` the border
black and the quiet-zone white. The corners are the intersections of the four fitted lines.

Why a model fit: ``cv2.cornerSubPix`` drifts ~0.4 px into a blurred convex corner, and the
earlier mid-level crossing of an interpolated profile is biased by up to ~0.2 px on edges
nearly parallel to the pixel grid (the bias depends on the edge's sub-pixel phase, which is
the same all along such an edge, so the line fit cannot average it out). On a 30 px marker
0.2 px is a 0.7 % scale error: 5 mm of depth at 0.75 m (the near-frontal cube of
tests/perception/test_render.py). Fitting the pixel values where they are sampled has no such
phase bias, and a symmetric blur (optics, anti-aliasing, motion) leaves the step's centre in
place. ``sigma`` measures the blur, ``rms`` how well a straight step explains the band: the
detector widens the band for blurred edges and rejects markers whose edges are no step.
Lens distortion must have been removed first (edges must be straight).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.special import erf

SQRT2 = np.sqrt(2.0)
#: Band along each edge used by the fit, as fractions of the edge (clear of the corners).
EDGE_SPAN = (0.1, 0.9)
#: Least contrast between the border and the quiet zone for an edge, grey levels.
MIN_CONTRAST = 20.0
#: Floor of the fitted edge blur (1 sigma), px: the renderer's texture filtering and a real
#: lens both blur by about this much; see :func:`_fit_step`.
MIN_BLUR_PX = 0.3


@dataclass(frozen=True)
class Corners:
    """Refined corners of one marker.

    Attributes
    ----------
    corners : ndarray (4, 2)
        Corners in ArUco order, px; the input corners where ``ok`` is False.
    blur_px : ndarray (4,)
        Fitted edge blur (1 sigma of a Gaussian step) of each edge, px; NaN where unfitted.
    rms : ndarray (4,)
        RMS residual of each edge's fit over its contrast (0 = a perfect blurred step).
    ok : bool
        All four edges were fitted and the corners stayed within ``max_shift``.
    """

    corners: np.ndarray
    blur_px: np.ndarray
    rms: np.ndarray
    ok: bool


def _band(img: np.ndarray, p0: np.ndarray, d: np.ndarray, n: np.ndarray, length: float, half):
    """Pixels of the band ``|offset| <= half`` along the middle of edge p0 + s d: their
    position along the edge from its middle (px), offset along ``n`` (px) and value."""
    p1 = p0 + length * d
    box = np.array([p0 + half * n, p0 - half * n, p1 + half * n, p1 - half * n])
    h, w = img.shape
    x0, y0 = np.maximum(np.floor(box.min(0)).astype(int), 0)
    x1, y1 = np.minimum(np.ceil(box.max(0)).astype(int), [w - 1, h - 1])
    if x1 <= x0 or y1 <= y0:
        return None
    yy, xx = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
    rel = np.stack([xx.ravel() - p0[0], yy.ravel() - p0[1]], axis=1).astype(float)
    s, off = rel @ d, rel @ n
    lo, hi = EDGE_SPAN
    sel = (s > lo * length) & (s < hi * length) & (np.abs(off) <= half)
    if sel.sum() < 10:
        return None
    val = img[yy.ravel()[sel], xx.ravel()[sel]].astype(np.float64)
    return s[sel] - 0.5 * length, off[sel], val


def _fit_step(s: np.ndarray, off: np.ndarray, val: np.ndarray, half: float):
    """Least-squares blurred step (a, b, sigma, lo, hi) and its RMS residual / contrast."""
    lo0, hi0 = val[off < -0.5 * half].mean(), val[off > 0.5 * half].mean()
    if not hi0 - lo0 >= MIN_CONTRAST:
        return None

    def parts(x, sig):
        a, b, lo, hi = x
        z = (off - a - b * s) / sig
        return z, 0.5 * (1 + erf(z / SQRT2)), np.exp(-0.5 * z * z) / np.sqrt(2 * np.pi)

    def res(x, sig=None):
        sig = x[4] if sig is None else sig
        _, phi, _ = parts(x[:4], sig)
        return x[2] + (x[3] - x[2]) * phi - val

    def jac(x, sig=None):
        free = sig is None
        sig = x[4] if free else sig
        z, phi, pdf = parts(x[:4], sig)
        g = (x[3] - x[2]) * pdf / sig  # d model / d (offset of the pixel from the edge)
        cols = [-g, -g * s, 1 - phi, phi] + ([-g * z] if free else [])
        return np.stack(cols, axis=1)

    x0 = np.array([0.0, 0.0, lo0, hi0, 0.6])
    sol = least_squares(res, x0, jac=jac, method="lm", xtol=1e-8)
    if sol.x[4] < MIN_BLUR_PX:
        # A step sharper than the pixel spacing is located only to within a pixel: any
        # offset between two samples fits. The imaging chain is never that sharp (measured
        # 0.3 px on every slanted edge), so hold the blur at its floor.
        sol = least_squares(res, x0[:4], jac=jac, method="lm", xtol=1e-8, args=(MIN_BLUR_PX,))
        sol.x = np.append(sol.x, MIN_BLUR_PX)
    a, b, lo, hi, sig = sol.x
    if not (hi - lo >= MIN_CONTRAST and 0 < sig < 2 * half and abs(a) < half):
        return None
    return a, b, sig, float(np.sqrt(np.mean(sol.fun**2)) / (hi - lo))


def _edge(img: np.ndarray, p0: np.ndarray, p1: np.ndarray, centre: np.ndarray, max_half: float):
    """Fitted line (point, unit direction), blur (px) and RMS of edge p0 -> p1, or None."""
    d = p1 - p0
    length = float(np.linalg.norm(d))
    if length < 4:
        return None
    d /= length
    n = np.array([-d[1], d[0]])
    if n @ (p0 - centre) < 0:  # normal pointing out of the marker (dark -> bright)
        n = -n
    # Band half-width: within the one-cell black border (side / 6) and the white margin.
    half = float(np.clip(0.12 * length, 1.5, 4.0))
    fit = None
    for _ in range(2):
        band = _band(img, p0, d, n, length, half)
        fit = _fit_step(*band, half) if band is not None else None
        if fit is None:
            return None
        # Blur-aware: a step blurred over more than the band is truncated (its plateaus
        # unseen); widen the band to 3 sigma once, but never past ``max_half``.
        wider = min(3.0 * fit[2], max_half)
        if wider <= half * 1.05:
            break
        half = wider
    a, b, sig, rms = fit
    u = d + b * n
    return p0 + 0.5 * length * d + a * n, u / np.linalg.norm(u), sig, rms


def _intersect(l1: tuple[np.ndarray, np.ndarray], l2: tuple[np.ndarray, np.ndarray]):
    (p, u), (q, v) = l1, l2
    a = np.array([u, -v]).T
    if abs(np.linalg.det(a)) < 1e-6:
        return None
    s = np.linalg.solve(a, q - p)
    return p + s[0] * u


def refine_corners(gray: np.ndarray, corners: np.ndarray, max_shift: float = 2.0) -> Corners:
    """Refined corners of one marker from blurred-step fits of its four edges.

    Parameters
    ----------
    gray : ndarray (h, w)
        Grey image.
    corners : ndarray (4, 2)
        Approximate corners in ArUco order (clockwise in the image), px.
    max_shift : float
        A refined corner farther than this from its input fails the refinement, px.

    Returns
    -------
    Corners
        The corners (4, 2) px, each edge's blur (px) and fit residual, and whether it worked
        (otherwise the input corners are returned).
    """
    c = np.asarray(corners, dtype=float).reshape(4, 2)
    nan = np.full(4, np.nan)
    failed = Corners(c, nan, nan, False)
    img = np.asarray(gray)
    centre = c.mean(0)
    side = float(np.min(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1)))
    # The band may grow up to the border cell (side / 6): beyond it lie the bits.
    edges = [_edge(img, c[k], c[(k + 1) % 4], centre, max(side / 6, 1.5)) for k in range(4)]
    if any(e is None for e in edges):
        return failed
    out = c.copy()
    for k in range(4):
        # Corner k joins edge k-1 (into it) and edge k (out of it).
        p = _intersect(edges[k - 1][:2], edges[k][:2])
        if p is None or np.linalg.norm(p - c[k]) > max_shift:
            return failed
        out[k] = p
    return Corners(out, np.array([e[2] for e in edges]), np.array([e[3] for e in edges]), True)

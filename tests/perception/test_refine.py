"""Blurred-step edge fits (perception/refine.py) on synthetic squares with known corners."""

import cv2
import numpy as np
import pytest

from cablefx.perception.refine import refine_corners


def square_image(corners: np.ndarray, blur: float = 0.0, smear_px: int = 0) -> np.ndarray:
    """A black square with the given corners (4, 2) px on grey-white, area-sampled (8x
    supersampling), then Gaussian ``blur`` (1 sigma, px) and a horizontal box ``smear_px``."""
    ss = 8
    # Sub-sample centres of pixel (u, v), which spans [u - 0.5, u + 0.5] (OpenCV convention).
    sub = (np.arange(ss) + 0.5) / ss - 0.5
    x = (np.arange(160)[:, None] + sub[None, :]).ravel()
    y = (np.arange(120)[:, None] + sub[None, :]).ravel()
    xx, yy = np.meshgrid(x, y)
    inside = np.ones(xx.shape, bool)
    for k in range(4):  # a convex polygon, clockwise in the image: right of every edge
        (x0, y0), (x1, y1) = corners[k], corners[(k + 1) % 4]
        inside &= (x1 - x0) * (yy - y0) - (y1 - y0) * (xx - x0) >= 0
    cover = inside.reshape(120, ss, 160, ss).mean(axis=(1, 3))
    img = 200.0 - 170.0 * cover
    if blur:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if smear_px:
        img = cv2.blur(img, (smear_px, 1))
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


@pytest.mark.parametrize("phase", [0.0, 0.25, 0.5, 0.75])
def test_axis_aligned_square_corners_have_no_sub_pixel_phase_bias(phase):
    # Edges parallel to the pixel grid keep one sub-pixel phase all along: a per-sample
    # crossing bias does not average out there (docs/perception.md, near-frontal markers).
    true = np.array([[50.0, 40.0], [80.0, 40.0], [80.0, 70.0], [50.0, 70.0]]) + phase
    img = square_image(true, blur=0.5)
    guess = true + np.array([[0.8, -0.6], [-0.7, 0.5], [0.6, 0.9], [-0.5, -0.8]])
    out = refine_corners(img, guess)
    assert out.ok
    assert np.max(np.linalg.norm(out.corners - true, axis=1)) < 0.05, out.corners - true


def test_blur_is_measured_per_edge():
    true = np.array([[50.3, 40.6], [85.1, 42.2], [83.4, 75.9], [48.8, 74.1]])
    sharp = refine_corners(square_image(true, blur=0.5), true + 0.5)
    blurred = refine_corners(square_image(true, blur=1.5), true + 0.5)
    assert sharp.ok and blurred.ok
    assert np.all(np.abs(blurred.blur_px - 1.5) < 0.25), blurred.blur_px
    assert np.all(blurred.blur_px > sharp.blur_px + 0.7)
    # A symmetric blur leaves the corners where they were.
    assert np.max(np.linalg.norm(blurred.corners - true, axis=1)) < 0.1


def test_motion_smear_widens_only_the_edges_across_the_motion():
    true = np.array([[50.3, 40.6], [85.1, 41.2], [84.4, 75.9], [49.8, 75.1]])
    out = refine_corners(square_image(true, blur=0.4, smear_px=7), true)
    assert out.ok
    # Edges 1 and 3 (right, left) are across the horizontal motion, 0 and 2 along it.
    assert min(out.blur_px[1], out.blur_px[3]) > 1.5
    assert max(out.blur_px[0], out.blur_px[2]) < 1.0
    # A box smear is no Gaussian step: the fit residual says so.
    assert max(out.rms[1], out.rms[3]) > 2 * max(out.rms[0], out.rms[2])


def test_no_contrast_fails_and_returns_the_input():
    flat = np.full((120, 160), 128, np.uint8)
    guess = np.array([[50.0, 40.0], [80.0, 40.0], [80.0, 70.0], [50.0, 70.0]])
    out = refine_corners(flat, guess)
    assert not out.ok
    np.testing.assert_array_equal(out.corners, guess)
    assert np.all(np.isnan(out.blur_px))

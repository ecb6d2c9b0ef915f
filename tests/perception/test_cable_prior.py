"""The cable-tangent prior (perception/cable_prior.py): tangents from neighbouring points and
the tilt it pins on a near-frontal marker whose corners are slightly off."""

import cv2
import numpy as np
import pytest

from cablefx.config.errors import ConfigError
from cablefx.perception import CameraSpec, MarkerCubes, detect_markers
from cablefx.perception.cable_prior import CablePrior, constrained_pose, tangents
from cablefx.perception.detect import _square


def test_tangents_of_a_parabola_are_exact_and_nan_without_neighbours():
    s = np.array([0.0, 1.0, 2.5, 4.0, 6.0])
    pts = np.stack([s, 0.3 * s**2, np.zeros_like(s)], axis=1)
    tau = tangents(pts, tuple(s))
    expect = np.stack([np.ones_like(s), 0.6 * s, np.zeros_like(s)], axis=1)
    expect /= np.linalg.norm(expect, axis=1, keepdims=True)
    np.testing.assert_allclose(tau, expect, atol=1e-9)
    pts[2:] = np.nan
    assert np.isnan(tangents(pts, tuple(s))).all()


def test_prior_settings_are_validated():
    with pytest.raises(ConfigError, match="distinct"):
        CablePrior((1.0, 1.0, 2.0))
    with pytest.raises(ConfigError, match="sigma"):
        CablePrior((1.0, 2.0, 3.0), sigma=0.0)
    prior = MarkerCubes(nodes=(5, 9, 14)).cable_prior()
    # Lateral faces hold the cable's direction in their plane (no normal component).
    axes = np.array(list(prior.axes.values()))
    assert len(axes) == 12 and np.allclose(axes[:, 2], 0)
    assert np.allclose(np.linalg.norm(axes, axis=1), 1)


def _normal_errors(seed: int, sigma: float) -> tuple[float, float]:
    """Normal errors (deg) of IPPE's best solution and of the prior's pose for one marker 10
    deg off frontal at 0.75 m with 0.15 px corner noise; the cable along the marker's up."""
    rng = np.random.default_rng(seed)
    obj = _square(0.01875)
    r_true = cv2.Rodrigues(np.radians([7.0, 7.0, 0.0]))[0] @ np.diag([1.0, -1, -1])
    t_true = np.array([0.02, -0.01, 0.75])
    axis, f = np.array([0.0, 1.0, 0.0]), 1159.0
    p = obj @ r_true.T + t_true
    uv = p[:, :2] / p[:, 2:] + rng.normal(0, 0.15 / f, (4, 2))
    k = np.array([[f, 0, 640], [0, f, 480], [0, 0, 1.0]])
    n, rv, tv, errs = cv2.solvePnPGeneric(
        obj, (uv * f + [640, 480]).reshape(4, 1, 2), k, None, flags=cv2.SOLVEPNP_IPPE_SQUARE
    )
    starts = [(cv2.Rodrigues(rv[i])[0], tv[i].ravel()) for i in range(n)]
    r_free = starts[int(np.argmin(np.ravel(errs)))][0]
    r, _, reproj = constrained_pose(obj, uv, f, starts, axis, r_true @ axis, sigma)
    assert reproj < 0.5
    ang = lambda r: np.degrees(np.arccos(np.clip(r[:, 2] @ r_true[:, 2], -1, 1)))  # noqa: E731
    return ang(r_free), ang(r)


def test_prior_pins_the_tilt_of_near_frontal_markers():
    # The prior fixes the tilt across the cable; the roll about the cable stays free, so on
    # average the normal error drops by about half, and the flipped IPPE solutions are gone.
    free, pinned = np.array([_normal_errors(seed, 0.01) for seed in range(20)]).T
    assert pinned.mean() < 0.5 * free.mean(), (free.mean(), pinned.mean())
    assert pinned.max() < free.max()


def test_a_prior_for_other_cubes_is_refused():
    cubes = MarkerCubes(nodes=(5, 9, 14, 18))
    img = np.full((96, 128), 200, np.uint8)
    camera = CameraSpec.from_fovy(128, 96, 45.0, np.eye(4))
    with pytest.raises(ConfigError, match="cable prior describes 3 points, the markers 4"):
        detect_markers(
            img, camera, cubes.marker_size, cubes.cube_size, cubes.ids_to_points(),
            prior=MarkerCubes(nodes=(5, 9, 14)).cable_prior(),
        )  # fmt: skip

"""The mirror image of an episode (cablefx.data.mirror): the y = 0 plane, vectors by kind."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cablefx.config.errors import DataError
from cablefx.data.mirror import mirror_episode

M = np.diag([1.0, -1.0, 1.0])


def _episode(rng: np.random.Generator, frames: int = 7, nodes: int = 5) -> dict:
    q = Rotation.random(frames, random_state=1).as_quat(scalar_first=True)
    return {
        "time": np.arange(frames) * 0.05,
        "node_pos": rng.normal(size=(frames, nodes, 3)),
        "node_vel": rng.normal(size=(frames, nodes, 3)),
        "wrench": rng.normal(size=(frames, 6)),
        "clamp_pos": rng.normal(size=(frames, 3)),
        "clamp_quat": q,
        "clamp_twist": rng.normal(size=(frames, 6)),
    }


def test_twice_is_the_identity_and_the_input_is_untouched():
    ep = _episode(np.random.default_rng(0))
    before = {k: v.copy() for k, v in ep.items()}
    back = mirror_episode(mirror_episode(ep))
    for k, v in ep.items():
        np.testing.assert_array_equal(v, before[k])
        np.testing.assert_allclose(back[k], v, rtol=0, atol=0)


def test_points_reflect_and_the_clamp_rotation_is_conjugated():
    ep = _episode(np.random.default_rng(1))
    mir = mirror_episode(ep)
    np.testing.assert_allclose(mir["node_pos"][..., 1], -ep["node_pos"][..., 1])
    np.testing.assert_array_equal(mir["node_pos"][..., [0, 2]], ep["node_pos"][..., [0, 2]])
    r = Rotation.from_quat(ep["clamp_quat"], scalar_first=True).as_matrix()
    rm = Rotation.from_quat(mir["clamp_quat"], scalar_first=True).as_matrix()
    np.testing.assert_allclose(rm, M @ r @ M, atol=1e-12)
    assert np.allclose(np.linalg.det(rm), 1.0)  # still a rotation, not a reflection


def test_axial_vectors_follow_from_their_definitions():
    """A torque is r x F and a point on a rigid body moves with v + ω x r: the mirrored torque
    and angular velocity must reproduce the mirrored cross products."""
    rng = np.random.default_rng(2)
    r, f = rng.normal(size=(9, 3)), rng.normal(size=(9, 3))
    v, w = rng.normal(size=(9, 3)), rng.normal(size=(9, 3))
    ep = {"wrench": np.hstack([f, np.cross(r, f)]), "clamp_twist": np.hstack([v, w])}
    mir = mirror_episode(ep)
    rm = r @ M
    np.testing.assert_allclose(mir["wrench"][:, 3:], np.cross(rm, mir["wrench"][:, :3]))
    point_vel = v + np.cross(w, r)
    mirrored_point_vel = mir["clamp_twist"][:, :3] + np.cross(mir["clamp_twist"][:, 3:], rm)
    np.testing.assert_allclose(mirrored_point_vel, point_vel @ M)


def test_missing_points_stay_missing():
    ep = _episode(np.random.default_rng(3))
    ep["node_pos"][2, 1] = np.nan
    mir = mirror_episode(ep)
    assert np.isnan(mir["node_pos"][2, 1]).all()
    assert np.isfinite(np.delete(mir["node_pos"], 2, axis=0)).all()


def test_columns_without_a_mirror_image_are_refused_by_name():
    with pytest.raises(DataError, match="'q'.*clamp_quat"):
        mirror_episode({"time": np.zeros(3), "q": np.zeros((3, 6))})
    with pytest.raises(DataError, match="'wrench' must end in an axis of 6"):
        mirror_episode({"wrench": np.zeros((3, 3))})

"""The one FK/IK home: batched and single-pose kinematics agree, the closed-form IK inverts FK."""

import numpy as np
import pytest

from cablefx.config.robot import UR5E
from cablefx.robot.kinematics import (
    clamp_pose,
    dh_batch,
    dh_transform,
    fk_batch,
    fk_frames,
    flange_to_clamp,
    ik_branch_batch,
)

BRANCHES = [(a, b, c) for a in (1, -1) for b in (1, -1) for c in (1, -1)]


def _random_q(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))


def test_dh_transform_is_one_pose_of_dh_batch():
    theta = np.array([0.3, -1.2, 2.9])
    batch = dh_batch(theta, 0.16, -0.42, np.pi / 2)
    for k, th in enumerate(theta):
        np.testing.assert_array_equal(dh_transform(th, 0.16, -0.42, np.pi / 2), batch[k])


def test_fk_batch_matches_single_pose_fk():
    q = _random_q(50)
    batch = fk_batch(q, UR5E)
    for k in range(len(q)):
        np.testing.assert_allclose(batch[k], fk_frames(q[k])[6], atol=1e-12)
        np.testing.assert_allclose(batch[k] @ flange_to_clamp(UR5E), clamp_pose(q[k]), atol=1e-12)


@pytest.mark.parametrize("flags", BRANCHES)
def test_closed_form_ik_inverts_fk_on_every_branch(flags):
    flange = fk_batch(_random_q(200, seed=1), UR5E)
    q = ik_branch_batch(flange, UR5E, flags)
    ok = np.all(np.isfinite(q), axis=1)
    assert ok.mean() > 0.5  # most random poses are reachable on each branch
    np.testing.assert_allclose(fk_batch(q[ok], UR5E), flange[ok], atol=1e-9)


def test_closed_form_ik_marks_unreachable_poses_nan():
    flange = np.tile(np.eye(4), (2, 1, 1))
    flange[:, :3, 3] = [[3.0, 0.0, 0.0], [0.0, 0.0, 5.0]]  # far beyond the UR5e's 0.85 m reach
    assert np.isnan(ik_branch_batch(flange, UR5E, (1, 1, 1))).any(axis=1).all()

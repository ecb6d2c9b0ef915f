"""The fixture's roll: the "untwisted" rule leaves the initial cable untwisted whatever the
scene's heading; the default "fixed" rule keeps the fixture's world orientation (what every
data set before session 12 did, though its docstring said "untwisted"), so the cable starts
with the twist its geometry implies (up to ~105 degrees on the quick data set).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cablefx.sim.episode import fixture_pose
from cablefx.sim.initial_shape import end_twist, initial_frames

LENGTH, N = 1.1, 50


def _scene(grip: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(
        clamp_pose=lambda: grip, cable=SimpleNamespace(length=LENGTH, n_segments=N)
    )


def _grips(n: int, seed: int = 0):
    """Clamp poses like the generator's: above the fixture, the cable's way out tilted down."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        g = np.eye(4)
        down = np.array([[0.0, 0, 1], [0, 1, 0], [-1, 0, 0]])  # +x (the way out) along -z
        tilt = Rotation.from_rotvec(rng.uniform(-0.5, 0.5, 3)).as_matrix()
        g[:3, :3], g[:3, 3] = tilt @ down, [rng.uniform(0.2, 0.7), rng.uniform(-0.4, 0.4), 0.35]
        yield g, np.array([rng.uniform(0.28, 0.52), rng.uniform(-0.15, 0.15), -0.3])


@pytest.mark.parametrize("twist", [0.0, 0.3, -0.25])
def test_the_fixture_roll_cancels_the_transported_twist(twist):
    for grip, fixture in _grips(12):
        before = np.eye(4)
        before[:3, :3] = [[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]
        before[:3, 3] = fixture
        pose = fixture_pose(_scene(grip), fixture, twist, "untwisted")
        assert end_twist(grip, pose, LENGTH, N) == pytest.approx(-twist, abs=1e-9)
        assert np.allclose(pose[:3, 0], [0, 0, 1])  # still facing up: a roll about the vertical
    # ... and without the roll the geometry's own twist would be left in: the test can fail.
    assert max(abs(end_twist(g, _fixed(f), LENGTH, N)) for g, f in _grips(12)) > 0.3


def _fixed(position: np.ndarray) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = [[0.0, 0, -1], [0, 1, 0], [1, 0, 0]], position
    return pose


@pytest.mark.parametrize("theta", [0.4, np.pi / 2, -2.8])
def test_the_untwisted_start_turns_with_the_scene(theta):
    R = Rotation.from_rotvec([0, 0, theta]).as_matrix()
    for grip, fixture in _grips(6, seed=1):
        turned = grip.copy()
        turned[:3, :3], turned[:3, 3] = R @ grip[:3, :3], R @ grip[:3, 3]
        a = fixture_pose(_scene(grip), fixture, 0.1, "untwisted")
        b = fixture_pose(_scene(turned), R @ fixture, 0.1, "untwisted")
        np.testing.assert_allclose(b[:3, :3], R @ a[:3, :3], atol=1e-9)
        na, ra, _ = initial_frames(grip, a, LENGTH, N)
        nb, rb, _ = initial_frames(turned, b, LENGTH, N)
        np.testing.assert_allclose(nb, na @ R.T, atol=1e-9)
        np.testing.assert_allclose(rb, R @ ra, atol=1e-9)


def test_the_default_rule_is_recorded_only_when_not_the_default():
    """Data sets written before the option existed (no key) load as "fixed", the rule they
    were generated with, and today's default writes no key, so they can be resumed."""
    from cablefx.config.errors import ConfigError
    from cablefx.sim.config import FixtureConfig, SimConfig

    new = SimConfig()
    assert new.fixture.initial_twist == "fixed"
    assert "initial_twist" not in new.to_dict()["fixture"]
    assert SimConfig.from_dict(new.to_dict()) == new
    other = new.replace(fixture=FixtureConfig(initial_twist="untwisted"))
    assert other.to_dict()["fixture"]["initial_twist"] == "untwisted"
    assert SimConfig.from_dict(other.to_dict()) == other
    with pytest.raises(ConfigError, match="initial_twist"):
        FixtureConfig(initial_twist="none")
    grip, fixture = next(_grips(1))
    with pytest.raises(ConfigError, match="initial twist rule"):
        fixture_pose(_scene(grip), fixture, 0.0, "none")


def test_the_fixed_rule_keeps_the_world_orientation_and_the_geometry_twist():
    """The default: the fixture rolled by the random twist only, so the cable keeps the
    transported twist of its geometry (the same whatever the heading of the gripper's path)."""
    for grip, fixture in _grips(6, seed=2):
        pose = fixture_pose(_scene(grip), fixture, 0.2)
        roll = Rotation.from_matrix(_fixed(fixture)[:3, :3].T @ pose[:3, :3]).as_rotvec()
        assert roll == pytest.approx([0.2, 0, 0], abs=1e-6)
        geometry = end_twist(grip, _fixed(fixture), LENGTH, N)
        assert end_twist(grip, pose, LENGTH, N) == pytest.approx(geometry - 0.2, abs=1e-6)

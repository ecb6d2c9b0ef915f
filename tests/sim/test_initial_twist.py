"""The fixture's roll leaves the initial cable untwisted, whatever the scene's heading.

Before session 12 ``untwisted_fixture_pose`` measured the twist on a stub into which
``initial_frames`` had already spread it, so the roll came out ~0 and each episode started
with a twist set by its geometry (up to ~105 degrees on the quick data set).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from cablefx.sim.episode import untwisted_fixture_pose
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
        pose = untwisted_fixture_pose(_scene(grip), fixture, twist)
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
        a = untwisted_fixture_pose(_scene(grip), fixture, 0.1)
        b = untwisted_fixture_pose(_scene(turned), R @ fixture, 0.1)
        np.testing.assert_allclose(b[:3, :3], R @ a[:3, :3], atol=1e-9)
        na, ra, _ = initial_frames(grip, a, LENGTH, N)
        nb, rb, _ = initial_frames(turned, b, LENGTH, N)
        np.testing.assert_allclose(nb, na @ R.T, atol=1e-9)
        np.testing.assert_allclose(rb, R @ ra, atol=1e-9)


def test_data_sets_written_before_load_with_the_legacy_rule():
    from cablefx.config.errors import ConfigError
    from cablefx.sim.config import FixtureConfig, SimConfig

    new = SimConfig()
    assert new.fixture.initial_twist == "untwisted"
    d = new.to_dict()
    del d["fixture"]["initial_twist"]
    assert SimConfig.from_dict(d).fixture.initial_twist == "legacy"
    assert SimConfig.from_dict(new.to_dict()) == new
    with pytest.raises(ConfigError, match="initial_twist"):
        FixtureConfig(initial_twist="none")
    grip, fixture = next(_grips(1))
    with pytest.raises(ConfigError, match="initial twist rule"):
        untwisted_fixture_pose(_scene(grip), fixture, 0.0, "none")


def test_the_legacy_rule_leaves_the_geometry_twist_in():
    """What data sets written before session 12 did: the fixture rolled by the intended twist
    only (the measured residual was ~0), so the cable kept the transported twist."""
    for grip, fixture in _grips(6, seed=2):
        old = untwisted_fixture_pose(_scene(grip), fixture, 0.2, "legacy")
        roll = Rotation.from_matrix(_fixed(fixture)[:3, :3].T @ old[:3, :3]).as_rotvec()
        assert roll == pytest.approx([0.2, 0, 0], abs=1e-6)
        geometry = end_twist(grip, _fixed(fixture), LENGTH, N)
        assert end_twist(grip, old, LENGTH, N) == pytest.approx(geometry - 0.2, abs=1e-6)

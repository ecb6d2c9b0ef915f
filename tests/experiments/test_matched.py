"""Matched in-distribution references and their episode-bootstrap intervals."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.data.coverage import clamp_motion
from cablefx.experiments.matched import Frames, bootstrap_interval, matched_reference
from cablefx.models.metrics import error_ratio


def _episode(rng, n, speed, accel, err):
    y = rng.normal(5.0, 1.0, (n, 6))
    return Frames(y, y + rng.normal(0.0, err, (n, 6)), np.full(n, speed), np.full(n, accel))


def test_clamp_motion_gives_speed_and_acceleration():
    t = np.arange(50) * 0.05
    v = np.zeros((50, 6))
    v[:, 0] = 2.0 * t  # 2 m/s² along x
    v[:, 1] = 0.3
    speed, accel = clamp_motion(t, v)
    assert np.allclose(speed, np.hypot(2.0 * t, 0.3))
    assert np.allclose(accel, 2.0)
    s1, a1 = clamp_motion(t[:1], v[:1])
    assert a1.tolist() == [0.0] and s1[0] == pytest.approx(0.3)


def test_acceleration_matching_separates_what_speed_matching_mixes():
    """Two reference frame kinds at one speed, calm (small error) and accelerating (large
    error): a family that only accelerates is matched against the accelerating frames alone
    when the acceleration counts, against the mix when only the speed does."""
    rng = np.random.default_rng(1)
    calm, hard = _episode(rng, 300, 0.3, 0.2, 0.05), _episode(rng, 300, 0.3, 8.0, 0.5)
    ref = Frames.concat([calm, hard])
    fam = _episode(rng, 200, 0.3, 8.0, 0.5)
    by_speed = matched_reference(ref.y, ref.p, ref.speed, fam.speed)
    by_both = matched_reference(ref.y, ref.p, ref.speed, fam.speed, ref.accel, fam.accel)
    hard_only = error_ratio(hard.y, hard.p)
    assert by_both[:2] == pytest.approx(hard_only)
    assert by_speed[0] < 0.7 * by_both[0]
    assert by_both[2] == 1.0


def test_bootstrap_of_single_episodes_is_the_point_figure():
    """With one episode per set every resample draws the same frames, so the interval
    collapses onto the × of matched_reference: the per-frame terms are floored as the full
    sets floor them."""
    rng = np.random.default_rng(2)
    ref = Frames.concat([_episode(rng, 100, s, 1.0, 0.3) for s in (0.05, 0.25, 0.5)])
    fam = Frames.concat([_episode(rng, 60, s, 1.0, 0.4) for s in (0.05, 0.5)])
    ci = bootstrap_interval([fam], [ref], n=20, seed=0)
    rf, rt = error_ratio(fam.y, fam.p)
    mf, mt, _ = matched_reference(ref.y, ref.p, ref.speed, fam.speed)
    assert ci[0] == pytest.approx([rf / mf, rf / mf], rel=1e-12)
    assert ci[1] == pytest.approx([rt / mt, rt / mt], rel=1e-12)


def test_bootstrap_interval_widens_with_heterogeneous_episodes_and_is_seeded():
    rng = np.random.default_rng(3)
    ref = [_episode(rng, 80, 0.3, 1.0, 0.3) for _ in range(6)]
    even = [_episode(rng, 80, 0.3, 1.0, 0.45) for _ in range(6)]
    mixed = [_episode(rng, 80, 0.3, 1.0, e) for e in (0.1, 0.2, 0.4, 0.6, 0.9, 1.2)]
    narrow = np.diff(bootstrap_interval(even, ref, n=300, seed=0), axis=1)
    wide = np.diff(bootstrap_interval(mixed, ref, n=300, seed=0), axis=1)
    assert np.all(wide > 2 * narrow)
    a, b = (bootstrap_interval(mixed, ref, n=50, seed=7) for _ in range(2))
    assert np.array_equal(a, b)
    held, base = Frames.concat(mixed), Frames.concat(ref)
    x = error_ratio(held.y, held.p)[0] / error_ratio(base.y, base.p)[0]  # one speed bin
    assert a[0, 0] < x < a[0, 1]


@pytest.mark.parametrize(
    "kwargs, match",
    [({"n": 0}, "resamples"), ({"level": 1.0}, "level"), ({"family": []}, "one episode")],
)
def test_bootstrap_refuses_bad_settings(kwargs, match):
    from cablefx.config.errors import ConfigError

    rng = np.random.default_rng(4)
    args = {
        "family": [_episode(rng, 30, 0.3, 1.0, 0.3)],
        "reference": [_episode(rng, 30, 0.3, 1.0, 0.3)],
    }
    with pytest.raises(ConfigError, match=match):
        bootstrap_interval(**{**args, **kwargs})

"""The generalization stage end to end on a tiny budget (real physics, fake training set)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cablefx.config.errors import ConfigError
from cablefx.experiments import generalization as g
from cablefx.experiments._stages import default_stages, experiment_config

from .stage_fixtures import make_ctx, tiny_budget


def test_generalization_stage_runs_end_to_end(results):
    b = tiny_budget()
    config = {**experiment_config("generalization", b), "episodes": 1, "seconds": 1.0}
    ctx = make_ctx(results, "generalization", b, config)
    res = g.run(ctx)
    on_disk = json.loads((ctx.out_dir / "result.json").read_text())
    assert res["experiment"] == "generalization"
    cols = on_disk["columns"]
    runs = {r[0] for r in on_disk["rows"]}
    assert runs == set(b.runs) - {"rigid"}  # the rigid baseline is no feature-point estimator
    assert {r[1] for r in on_disk["rows"]} == set(g.FAMILIES)
    assert set(on_disk["figures"]) == {"coverage.png", "generalization.png"}
    for row in on_disk["rows"]:
        assert row[cols.index("frames")] == 20  # 1 s at 20 Hz
        assert row[cols.index("force error ratio")] > 0
    assert "rcen_edge_tilt_force_vs_indist" in on_disk["metrics"]
    # the held-out data sets record their motion and a seed disjoint from the training set's
    info = json.loads((ctx.out_dir / "heldout/edge_tilt/meta/info.json").read_text())
    assert info["seed"] == g.HELDOUT_SEED and info["config"]["trajectory"]["tilt_floor"] == 0.8
    assert info["motion"]["weights"] == {"chaotic": 0.5, "lissajous": 0.5}


def test_unknown_family_is_refused(results):
    b = tiny_budget()
    ctx = make_ctx(results, "generalization_bad", b, {"families": ["spiral"]})
    with pytest.raises(ConfigError, match="valid: "):
        g.run(ctx)


def test_matched_reference_weights_speed_bins():
    rng = np.random.default_rng(0)
    y = rng.normal(5.0, 1.0, (400, 6))
    slow, fast = np.full(200, 0.05), np.full(200, 0.8)
    v = np.concatenate([slow, fast])
    p = y.copy()
    p[200:] += 1.0  # errors only at speed
    f_slow, *_ = g.matched_reference(y, p, v, slow)
    f_fast, _, cov = g.matched_reference(y, p, v, fast)
    assert f_slow == 0.0 and f_fast > 0.1 and cov == 1.0
    f_none, _, cov_none = g.matched_reference(y, p, v, np.full(10, 0.35))
    assert np.isnan(f_none) and cov_none == 0.0


def test_stage_is_in_the_reproduce_graph():
    from cablefx.report.stage import report_stage

    stages = {s.name: s for s in default_stages(tiny_budget(), finish=(report_stage,))}
    assert stages["generalization"].deps == ("simulate", "configure", "train")
    assert "generalization" in stages["report"].deps


def test_heldout_families_do_not_follow_the_training_distribution():
    """The held-out motions are fixed definitions: a training set drawn with sub-regions,
    edge-held tilts, another box or fixture box still gets the same held-out configuration."""
    from dataclasses import replace

    from cablefx.sim.config import FixtureConfig, SimConfig, TrajectoryConfig

    base = SimConfig(episode_duration=3.0)
    other = base.replace(
        trajectory=TrajectoryConfig(center=(0.4, 0.1, 0.3), region_scale=(0.3, 0.7), tilt_edge=1),
        fixture=FixtureConfig(center=(0.35, 0.0, -0.2), half_size=(0.1, 0.1, 0.05)),
    )
    for fam in g.FAMILIES:
        a, b = (g.heldout_config(c, fam, 2, 3.0, 0) for c in (base, other))
        assert a.trajectory == b.trajectory and a.fixture == b.fixture
        assert a.trajectory.region_scale == (1.0, 1.0) and a.trajectory.tilt_edge == 0.0
        assert replace(a.fixture, twist_range=0.3) == FixtureConfig(**g.HELDOUT_FIXTURE)
    shifted = g.heldout_config(other, "shifted_region", 2, 3.0, 0).trajectory
    assert shifted.center == g.FAMILIES["shifted_region"]["center"]

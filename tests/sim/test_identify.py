"""Cable identification: recovery from simulated poses, the input checks, the poses files."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from cablefx.config import CableSpec, ConfigError, SimulationError
from cablefx.config.errors import DataError
from cablefx.sim.identify import identify
from cablefx.sim.identify_poses import (
    StaticPoses,
    design_poses,
    load_poses,
    save_poses,
    simulate_poses,
)
from cablefx.sim.static import clamp_frame, static_wrench

# Ten segments keep every static solve a few milliseconds; the poses are the same design.
SMALL = CableSpec(n_segments=10)
SMALL_TRUE = replace(SMALL, mass=1.2, bend_stiffness=0.6, twist_stiffness=0.3)


@pytest.fixture(scope="module")
def noiseless():
    return simulate_poses(SMALL_TRUE, sigma_force=0.0, sigma_torque=0.0,
                          marker_arc_length=np.array([0.3, 0.6, 0.9]))  # fmt: skip


def test_noiseless_two_parameters_are_recovered(noiseless):
    # GJ held at its true value, mass and EI from the default guess (1.5 kg, 0.3 N·m²).
    start = replace(SMALL, twist_stiffness=SMALL_TRUE.twist_stiffness)
    res = identify(noiseless, start, params=("mass", "bend_stiffness"))
    assert res.names == ("mass", "bend_stiffness")
    np.testing.assert_allclose(res.values, [1.2, 0.6], rtol=2e-3)
    assert res.spec.twist_stiffness == SMALL_TRUE.twist_stiffness
    assert np.max(np.abs(res.residuals[:, :3])) < 0.01  # N
    # markers are fitted too: the model's shape goes through them
    assert np.nanmax(np.abs(res.marker_residuals)) < 1e-3  # m
    report = res.report()
    assert set(report["estimate"]) == {"mass", "bend_stiffness"}
    assert report["n_static_solves"] == res.n_solves > 0
    json.dumps(report)  # JSON-ready


def test_a_bistable_pose_is_refitted_from_cold_starts():
    # Straight-down exits make a loop that sags to either side: warm starts from the default
    # cable's shapes settle on the other equilibrium than the cold-started measurement.
    fixes, grips = design_poses()
    for k, az in ((6, 90.0), (7, 270.0)):
        u = np.array([np.cos(np.radians(az)), np.sin(np.radians(az)), 0.0])
        grips[k] = clamp_frame(fixes[k][:3, 3] + 0.4 * u + [0, 0, 0.75], (0, 0, -1))
    sols = [static_wrench(SMALL_TRUE, f, g, tol=1e-7) for f, g in zip(fixes, grips, strict=True)]
    poses = StaticPoses(np.array(grips), np.array(fixes),
                        np.array([s.gripper_wrench for s in sols]))  # fmt: skip
    res = identify(poses, replace(SMALL, twist_stiffness=0.3), params=("mass", "bend_stiffness"))
    jumps = res.status["branch_jump_sigma"]
    assert jumps[0] > 1.0 and "restart 1" in res.status and jumps[-1] < 0.5
    np.testing.assert_allclose(res.values, [1.2, 0.6], rtol=2e-3)


def test_uncertainty_does_not_depend_on_the_stated_noise_but_s_does():
    # covariance = s² (JᵀJ)⁻¹ of the weighted residuals: doubling the stated σ halves s and
    # J, so the estimate and its uncertainty stay and only the noise scale s halves.
    noisy = simulate_poses(SMALL_TRUE, sigma_force=0.3, sigma_torque=0.03, seed=1)
    start = replace(SMALL_TRUE, mass=1.5)
    a = identify(noisy, start, params=("mass",), sigma_force=0.3, sigma_torque=0.03)
    b = identify(noisy, start, params=("mass",), sigma_force=0.6, sigma_torque=0.06)
    assert b.values[0] == pytest.approx(a.values[0], rel=1e-4)
    assert b.std[0] == pytest.approx(a.std[0], rel=0.02)
    assert b.noise_scale == pytest.approx(a.noise_scale / 2, rel=0.02)
    # and the error is of the size the uncertainty says
    assert abs(a.values[0] - 1.2) < 4 * a.std[0]
    assert 0.5 < a.noise_scale < 1.6


def test_design_is_eight_poses_with_rolled_grippers():
    fixes, grips = design_poses()
    assert len(fixes) == len(grips) == 8
    chord = [np.linalg.norm(g[:3, 3] - f[:3, 3]) for f, g in zip(fixes, grips, strict=True)]
    assert max(chord) < 0.97 * CableSpec().length
    # six of the eight are rolled about the exit axis (what makes GJ observable)
    base_y = [g[:3, 1] for g in grips]
    assert sum(abs(y[2]) > 0.5 for y in base_y) >= 4


@pytest.mark.parametrize(
    "change, match",
    [
        ({"wrench": np.zeros((8, 5))}, "wrench must have shape"),
        ({"gripper_pose": np.zeros((8, 3, 3))}, "gripper_pose must have shape"),
        ({"fixture_pose": np.zeros((7, 4, 4))}, "fixture_pose must have shape"),
        ({"wrench": np.full((8, 6), np.nan)}, "wrench of pose 0 contains NaN"),
        ({"markers": np.zeros((8, 2, 3))}, "markers and marker_arc_length"),
    ],
)
def test_bad_arrays_are_refused_naming_the_key(noiseless, change, match):
    fields = {"gripper_pose": noiseless.gripper_pose, "fixture_pose": noiseless.fixture_pose,
              "wrench": noiseless.wrench}  # fmt: skip
    with pytest.raises(DataError, match=match):
        StaticPoses(**{**fields, **change})


def test_a_skewed_rotation_and_a_partly_unseen_marker_are_refused(noiseless):
    g = noiseless.gripper_pose.copy()
    g[2, :3, :3] *= 2.0
    with pytest.raises(DataError, match=r"gripper_pose\[2\] rotation"):
        StaticPoses(g, noiseless.fixture_pose, noiseless.wrench)
    m = noiseless.markers.copy()
    m[1, 0, 2] = np.nan
    with pytest.raises(DataError, match="marker 0 of pose 1 is NaN in some coordinates"):
        replace(noiseless, markers=m)


def test_fewer_poses_than_parameters(noiseless):
    two = StaticPoses(noiseless.gripper_pose[:2], noiseless.fixture_pose[:2],
                      noiseless.wrench[:2])  # fmt: skip
    with pytest.raises(DataError, match="2 poses cannot determine 3 parameters"):
        identify(two, SMALL)
    with pytest.raises(DataError, match="cannot determine 6"):
        identify(replace(noiseless, markers=None, marker_arc_length=None).__class__(
            noiseless.gripper_pose[:5], noiseless.fixture_pose[:5], noiseless.wrench[:5]),
            SMALL, fit_fixture_offset=True)  # fmt: skip


def test_bad_options_and_a_pose_that_cannot_settle(noiseless):
    with pytest.raises(ConfigError, match="params must be distinct names"):
        identify(noiseless, SMALL, params=("mass", "colour"))
    with pytest.raises(ConfigError, match="sigma_force must be a finite number > 0"):
        identify(noiseless, SMALL, sigma_force=0.0)
    with pytest.raises(DataError, match="exceeds the cable length"):
        identify(noiseless, replace(SMALL, length=0.8))
    with pytest.raises(SimulationError, match="pose 0: the static solver could not settle"):
        identify(noiseless, SMALL, max_steps=20)


def test_far_apart_clamps_are_refused_before_any_solve(noiseless):
    g = noiseless.gripper_pose.copy()
    g[3, :3, 3] += [0.0, 0.0, 2.0]
    with pytest.raises(DataError, match="pose 3: the clamps are"):
        identify(StaticPoses(g, noiseless.fixture_pose, noiseless.wrench), SMALL)


@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_poses_files_round_trip_with_unseen_markers(tmp_path, noiseless, suffix):
    m = noiseless.markers.copy()
    m[2, 1] = np.nan
    poses = replace(noiseless, markers=m)
    path = save_poses(tmp_path / f"poses{suffix}", poses)
    back = load_poses(path)
    np.testing.assert_array_equal(back.wrench, poses.wrench)
    np.testing.assert_array_equal(back.gripper_pose, poses.gripper_pose)
    np.testing.assert_array_equal(np.isnan(back.markers), np.isnan(m))
    np.testing.assert_allclose(back.markers[~np.isnan(m)], m[~np.isnan(m)])


def test_bad_poses_files(tmp_path, noiseless):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(DataError, match="is not valid JSON"):
        load_poses(bad)
    bad.write_text(json.dumps({"wrench": [[0] * 6], "colour": 1}))
    with pytest.raises(DataError, match=r"missing keys \['gripper_pose', 'fixture_pose'\]"):
        load_poses(bad)
    with pytest.raises(DataError, match="does not exist"):
        load_poses(tmp_path / "none.npz")
    (tmp_path / "p.npz").write_text("not a zip")
    with pytest.raises(DataError, match=r"cannot read .*p\.npz as an \.npz file"):
        load_poses(tmp_path / "p.npz")
    np.savez(tmp_path / "o.npz", wrench=np.array([{"a": 1}], dtype=object))
    with pytest.raises(DataError, match=r"cannot read .*o\.npz as an \.npz file"):
        load_poses(tmp_path / "o.npz")  # object arrays would need unpickling: refused
    (tmp_path / "p.csv").write_text("1,2\n")
    with pytest.raises(DataError, match=r"must end in \.json or \.npz"):
        load_poses(tmp_path / "p.csv")
    doc = {"gripper_pose": noiseless.gripper_pose.tolist(),
           "fixture_pose": noiseless.fixture_pose.tolist(), "wrench": [[1.0] * 6] * 7}  # fmt: skip
    bad.write_text(json.dumps(doc))
    with pytest.raises(DataError, match=r"bad.json: wrench must have shape \(8, 6\)"):
        load_poses(bad)


@pytest.mark.slow
def test_eight_noisy_poses_meet_the_issue_targets():
    """Issue 14: 8 poses, σ = 0.3 N / 0.03 N·m; mass 2 %, EI 10 %, GJ 25 % (default 50
    segments, a cable that differs from the default guess in all three)."""
    truth = CableSpec(mass=1.2, bend_stiffness=0.6, twist_stiffness=0.3)
    poses = simulate_poses(truth, sigma_force=0.3, sigma_torque=0.03, seed=0)
    res = identify(poses, CableSpec())
    err = res.values / np.array([1.2, 0.6, 0.3]) - 1
    assert abs(err[0]) < 0.02 and abs(err[1]) < 0.10 and abs(err[2]) < 0.25, err
    # the stated uncertainty is honest: every error within 4σ, and s near 1
    assert np.all(np.abs(err) < 4 * res.std / res.values), (err, res.std)
    assert 0.5 < res.noise_scale < 1.6
    # the cost: solves are machine-independent (wall time is in benchmarks/bench_identify.py)
    assert res.n_solves < 600

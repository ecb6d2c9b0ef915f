"""The coverage summary in meta/stats.json, its plot and table; the motion record in info.json."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cablefx.config.errors import ConfigError, DataError
from cablefx.data.coverage import CoverageStats, coverage_result, plot_coverage
from cablefx.data.fake import FakeEpisode
from cablefx.data.generate import generate
from cablefx.sim.orientation import tool_rotation


def test_stats_json_holds_the_coverage_histograms(dataset_dir, config):
    stats = json.loads((dataset_dir / "meta/stats.json").read_text())
    cov = stats["coverage"]
    frames = config.n_episodes * config.frames_per_episode
    for key in (
        "speed_m_s",
        "clamp_acc_m_s2",
        "tilt_x_deg",
        "tilt_y_deg",
        "clamp_x_m",
        "clamp_z_m",
    ):
        h = cov["histograms"][key]
        assert sum(h["counts"]) + h["outside"] == frames
        assert len(h["edges"]) == len(h["counts"]) + 1
    assert sum(cov["histograms"]["fixture_x_m"]["counts"]) == config.n_episodes
    assert sum(cov["families"].values()) == config.n_episodes


def test_tilt_histograms_read_the_clamp_orientation():
    acc = CoverageStats()
    tx = np.radians(np.linspace(-20, 20, 50))
    rot = tool_rotation(tx, -0.5 * tx, np.zeros(50))
    quat = np.empty((50, 4))
    import mujoco

    for k in range(50):
        mujoco.mju_mat2Quat(quat[k], rot[k].ravel())
    n = 50
    acc.update(
        {"clamp_twist": np.zeros((n, 6)), "clamp_quat": quat, "clamp_pos": np.zeros((n, 3))},
        {"fixture_position": [0.4, 0.0, -0.3], "motion": {"family": "lissajous"}},
    )
    d = acc.to_dict()
    assert d["families"] == {"lissajous": 1}
    assert d["tilt_xy_correlation"] == pytest.approx(-1.0)
    h = d["histograms"]["tilt_x_deg"]
    centres = 0.5 * (np.array(h["edges"][1:]) + np.array(h["edges"][:-1]))
    mean = np.average(centres, weights=h["counts"])
    assert abs(mean) < 1.0 and h["counts"][0] == 0 and sum(h["counts"]) == n


def test_plot_and_table_of_the_coverage(dataset_dir, tmp_path):
    png = plot_coverage(dataset_dir, tmp_path / "coverage.png")
    assert png.stat().st_size > 10_000
    res = coverage_result(dataset_dir)
    keys = [r[0] for r in res["rows"]]
    assert "speed_m_s" in keys and "fixture_y_m" in keys
    assert all(r[1] <= r[2] <= r[3] for r in res["rows"])
    with pytest.raises(DataError, match="no coverage summary"):
        coverage_result({"n_episodes": 3})


def _fake_generate(config, out, **kwargs):
    """``generate`` on one worker with the fake physics (the motion checks need no MuJoCo)."""
    return generate(config, out, workers=1, progress=False, episode_fn=FakeEpisode(), **kwargs)


class _Named:
    def __init__(self, name):
        self.name = name

    def __call__(self, *args, **kwargs):  # never called: the fake physics ignores it
        raise AssertionError


def test_info_records_the_motion_and_refuses_another_generator(tmp_path, config):
    out = tmp_path / "ds"
    _fake_generate(config, out)
    info = json.loads((out / "meta/info.json").read_text())
    assert info["motion"] == {
        "generator": "families",
        "weights": dict(config.trajectory.motions),
    }
    with pytest.raises(ConfigError, match="motion"):
        _fake_generate(config, out, trajectory=_Named("mine"))
    custom = tmp_path / "custom"
    _fake_generate(config, custom, trajectory=_Named("mine"))
    info = json.loads((custom / "meta/info.json").read_text())
    assert info["motion"]["generator"] == "custom" and info["motion"]["name"] == "mine"
    with pytest.raises(ConfigError, match="motion.name"):
        _fake_generate(config, custom, trajectory=_Named("other"))


def test_a_trajectory_without_a_name_is_refused_before_anything_is_written(tmp_path, config):
    with pytest.raises(ConfigError, match="trajectory must have a name"):
        generate(config, tmp_path / "x", workers=1, progress=False, trajectory=lambda *a: None)
    assert not (tmp_path / "x").exists()


def test_acceleration_histogram_differentiates_the_clamp_velocity_over_time():
    acc = CoverageStats()
    t = np.linspace(0.0, 2.0, 41)
    twist = np.zeros((41, 6))
    twist[:, 0] = 3.2 * t  # 3.2 m/s² along x (inside a bin, not on an edge)
    quat = np.tile([0.0, 0.0, 1.0, 0.0], (41, 1))
    acc.update(
        {"time": t, "clamp_twist": twist, "clamp_quat": quat, "clamp_pos": np.zeros((41, 3))}, {}
    )
    h = acc.to_dict()["histograms"]["clamp_acc_m_s2"]
    k = int(np.argmax(h["counts"]))
    assert h["counts"][k] == 41 and h["edges"][k] < 3.2 < h["edges"][k + 1]
    acc.update({"clamp_twist": twist, "clamp_quat": quat, "clamp_pos": np.zeros((41, 3))}, {})
    assert sum(acc.to_dict()["histograms"]["clamp_acc_m_s2"]["counts"]) == 41  # no time: left out

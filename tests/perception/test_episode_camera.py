"""``run_episode(camera=...)``: the camera columns of a short rendered episode (slow: renders)."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.sim.camera import CameraConfig
from cablefx.sim.config import SimConfig, TrajectoryConfig
from cablefx.sim.episode import run_episode

pytestmark = pytest.mark.slow


def _config():
    return SimConfig(
        n_episodes=1, episode_duration=0.4, trajectory=TrajectoryConfig(speed_range=(0.1, 0.1))
    )


def test_short_camera_episode_is_timestamped_and_accurate():
    cfg = _config()
    cam = CameraConfig(fps=30.0, exposure=0.01, subframes=2)  # the defaults before issue 13
    res = run_episode(cfg, 0, camera=cam)
    res.validate(cfg.cable.n_nodes)
    a = res.arrays
    # Frame k (30 Hz) ends its exposure at k/30 s; records (20 Hz) report the latest one:
    # frames 1, 3, 4, 6, 7, 9 ..., timestamped at mid-exposure.
    ends = np.array([1, 3, 4, 6, 7, 9, 10, 12])[: len(a["time"])] / 30
    np.testing.assert_allclose(a["camera_time"], ends - cam.exposure / 2, atol=1.5e-3)
    assert np.all(a["camera_time"] <= a["time"])
    err_mm = 1e3 * np.linalg.norm(a["camera_pos"] - a["camera_true_pos"], axis=2)
    seen = np.isfinite(err_mm)
    assert seen.mean() > 0.8
    assert np.median(err_mm[seen]) < 3.0, err_mm
    assert res.meta["camera_frames"] == len(a["time"])
    assert res.meta["camera_renders"] == 2 * len(a["time"])


def test_default_60_hz_camera_reports_the_frame_ending_at_each_record():
    cfg = _config()
    cam = CameraConfig()  # 60 Hz, 3 ms, 3 sub-frames
    res = run_episode(cfg, 0, camera=cam)
    a = res.arrays
    # Frame 3r ends exactly at record r (20 Hz); its three sub-frames are three distinct
    # physics steps (1, 2, 3 ms before the frame's end), so the mid-exposure time is 2 ms old.
    np.testing.assert_allclose(a["camera_time"], a["time"] - 0.002, atol=1e-9)
    assert res.meta["camera_renders"] == 3 * len(a["time"])
    err_mm = 1e3 * np.linalg.norm(a["camera_pos"] - a["camera_true_pos"], axis=2)
    seen = np.isfinite(err_mm)
    assert seen.mean() > 0.8
    assert np.mean(err_mm[seen]) < 1.0, err_mm

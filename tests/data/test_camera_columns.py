"""Optional camera columns: written, validated, loaded; data sets without them unchanged."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cablefx.config.cable import CableSpec
from cablefx.config.errors import DataError
from cablefx.data.fake import FakeCameraEpisode
from cablefx.data.generate import generate
from cablefx.data.load import load_dataset
from cablefx.sim.camera import CameraConfig
from cablefx.sim.config import SimConfig


def tiny_config(n_episodes: int) -> SimConfig:
    """5 nodes, 20 frames per episode (as tests/data/conftest.py)."""
    return SimConfig(
        cable=CableSpec(n_segments=4), n_episodes=n_episodes, episode_duration=1.0, seed=3
    )


@pytest.fixture
def camera_dir(tmp_path):
    out = tmp_path / "cam"
    cam = CameraConfig(nodes=(1, 2, 3))
    generate(
        tiny_config(3), out, workers=1, progress=False, episode_fn=FakeCameraEpisode(), camera=cam
    )
    return out


def test_camera_columns_round_trip(camera_dir):
    info = json.loads((camera_dir / "meta/info.json").read_text())
    assert info["camera"]["nodes"] == [1, 2, 3]
    assert info["features"]["camera_pos"]["shape"] == [3, 3]
    ds = load_dataset(camera_dir, velocity_filter="simulator")
    assert ds.camera_nodes == (1, 2, 3)
    ep = ds.episodes[0]
    want = FakeCameraEpisode()(tiny_config(3), ds.episode_index[0]).arrays
    for k in ("camera_time", "camera_pos", "camera_true_pos"):
        np.testing.assert_array_equal(ep[k], want[k])  # NaN where not detected survives
    assert np.isnan(ep["camera_pos"]).any()


def test_camera_measurement_replaces_the_node_states(camera_dir):
    truth = load_dataset(camera_dir, velocity_filter="simulator").episodes[0]
    cam = load_dataset(camera_dir, measurement="camera").episodes[0]
    np.testing.assert_array_equal(cam["node_pos"][:, [1, 2, 3]], truth["camera_pos"])
    np.testing.assert_array_equal(cam["node_pos"][:, [0, 4]], truth["node_pos"][:, [0, 4]])
    # Velocities over the camera timestamps (here 0.05 s apart), NaN next to a missing point.
    p, tc = truth["camera_pos"], truth["camera_time"]
    v = (p[2] - p[1]) / (tc[2] - tc[1])
    np.testing.assert_allclose(cam["node_vel"][2, [1, 2, 3]], v)
    assert np.isnan(cam["node_vel"][:, [1, 2, 3]]).any()


def test_data_set_without_camera_is_unchanged(dataset_dir):
    ds = load_dataset(dataset_dir)
    assert ds.camera_nodes is None and "camera_pos" not in ds.episodes[0]
    with pytest.raises(DataError, match="no camera measurements"):
        load_dataset(dataset_dir, measurement="camera")
    with pytest.raises(DataError, match="simulate --camera"):
        load_dataset(dataset_dir, features=["camera_pos"])


def test_camera_measurement_refuses_extra_noise(camera_dir):
    with pytest.raises(DataError, match="noise_mm"):
        load_dataset(camera_dir, measurement="camera", noise_mm=1.0)
    with pytest.raises(DataError, match="measurement must be"):
        load_dataset(camera_dir, measurement="stereo")


def test_resume_with_other_camera_settings_is_refused(camera_dir):
    from cablefx.config.errors import ConfigError

    with pytest.raises(ConfigError, match="different settings"):
        generate(
            tiny_config(3),
            camera_dir,
            workers=1,
            progress=False,
            episode_fn=FakeCameraEpisode(),
            camera=CameraConfig(nodes=(1, 2, 3), exposure=0.005),
        )

"""The camera experiment's measures and its place in the reproduce graph (no rendering)."""

from __future__ import annotations

import numpy as np
import pytest

from cablefx.experiments.budget import STAGE_ORDER, get_budget
from cablefx.experiments.camera import perception_metrics


def _episode(t_len: int = 10, n_nodes: int = 6, nodes=(2, 3)) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(t_len, n_nodes, 3))
    truth = pos[:, list(nodes)].copy()
    meas = truth + np.array([0.002, 0.0, 0.0])  # 2 mm off everywhere
    meas[3, 0] = np.nan
    ctime = np.arange(t_len) * 0.05 + 0.04
    ctime[0] = np.nan  # no frame yet at the first record
    meas[0], truth[0] = np.nan, np.nan
    return {
        "time": np.arange(t_len) * 0.05 + 0.05,
        "node_pos": pos,
        "node_vel": np.ones((t_len, n_nodes, 3)),
        "camera_time": ctime,
        "camera_pos": meas,
        "camera_true_pos": truth,
    }


def test_perception_metrics_on_known_errors():
    p = perception_metrics(_episode(), [2, 3])
    assert p["frames"] == 9
    assert p["missing_rate"] == pytest.approx(1 / 18)  # one of 9 frames x 2 points
    assert p["error_mean_mm"] == pytest.approx(2.0)
    assert p["error_p95_mm"] == pytest.approx(2.0)
    assert p["frame_age_ms"] == pytest.approx(10.0)
    assert p["point_speed"] == pytest.approx(np.sqrt(3))
    assert len(p["_errors"]) == 17


def test_camera_stage_in_the_graph():
    from cablefx.experiments._stages import default_stages
    from cablefx.report.stage import report_stage

    stages = {s.name: s for s in default_stages(get_budget("quick"), (report_stage,))}
    assert "camera" in STAGE_ORDER and STAGE_ORDER[-1] == "report"
    cam = stages["camera"]
    assert set(cam.deps) == {"simulate", "configure", "train"}
    assert cam.config["speeds"] == [0.1, 0.25, 0.5, 1.0]
    assert cam.config["seconds"] == get_budget("quick").camera_seconds
    assert "nodes" not in cam.config["camera"]  # the cubes follow the configured points
    assert "camera" in stages["report"].deps


def test_camera_budget_is_validated():
    from cablefx.config.errors import ConfigError

    with pytest.raises(ConfigError, match="camera_seconds"):
        get_budget("quick").replace(camera_seconds=0)


def test_tracked_camera_run_and_camera_model_check(results, tmp_path):
    """On a fake camera data set: the tracked inputs differ from the raw ones, a given
    camera run is evaluated with its own settings, and the camera-model check writes its
    files and per-bin metrics (no rendering)."""
    from types import SimpleNamespace

    from cablefx.config.cable import CableSpec
    from cablefx.data.fake import FakeCameraEpisode
    from cablefx.data.generate import generate
    from cablefx.experiments.camera import camera_model_check, rcen_metrics
    from cablefx.perception.camera_model import CameraModel
    from cablefx.representation import FeatureConfig
    from cablefx.sim.camera import CameraConfig
    from cablefx.sim.config import SimConfig

    fc = FeatureConfig.load(results / "configure" / "feature_config.json")
    nodes = tuple(i for i in fc.node_indices if 0 < i < fc.n_nodes - 1)
    config = SimConfig(cable=CableSpec(n_segments=10), n_episodes=2, episode_duration=2.0, seed=5)
    cam = tmp_path / "cam"
    generate(config, cam, workers=1, progress=False, episode_fn=FakeCameraEpisode(nodes=nodes),
             camera=CameraConfig(nodes=nodes))  # fmt: skip
    run = results / "train" / "rcen"
    r = rcen_metrics(run, cam, {"sigma": 0.002}, camera_run=run)
    assert set(r) == {"truth", "camera", "tracked", "camera_run"}
    assert r["camera_run"]["force_mae_N"] == r["camera"]["force_mae_N"]  # its own settings
    assert r["tracked"]["force_mae_N"] != r["camera"]["force_mae_N"]
    out = tmp_path / "stage"
    out.mkdir()
    metrics = camera_model_check(SimpleNamespace(out_dir=out), [cam], list(nodes))
    model = CameraModel.load(out / "camera_model.json")
    assert model.nodes == nodes and model.period == pytest.approx(0.05, rel=1e-6)
    assert "| point speed" in (out / "camera_model.md").read_text()
    assert any(k.startswith("camera_model_model_mean_mm_") for k in metrics)
    # The fake camera errs by exactly 1 mm: so do the fitted quantiles it saw.
    seen = [v for k, v in metrics.items() if k.startswith("camera_model_rendered_mean_mm_")]
    assert seen and all(v == pytest.approx(1.0, abs=1e-6) for v in seen)

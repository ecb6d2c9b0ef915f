"""Feature sources of the positioning benchmark: the blur camera model's statistics, frames at
the camera's rate with their capture time, a plug-in camera model, the rendered chain."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cablefx.config.errors import ConfigError
from cablefx.experiments.control_estimators import ConstantEstimator
from cablefx.experiments.feature_sources import (
    BlurCameraModel,
    ModelledCamera,
    RenderedCamera,
    make_feature_source,
)
from cablefx.experiments.positioning import PositioningBench, PositioningTask

SHORT = PositioningTask(targets=((0.45, -0.15, 0.35),), hold=0.3, initial_hold=0.1, settle_time=0.3)
NODES = (0, 12, 25, 38, 50)


class RecordingModel:
    """A plug-in camera model: exact points, a fixed capture offset, records its inputs."""

    def __init__(self, rate=20.0, latency=0.01, offset=0.002, shape=None):
        self.rate, self.latency, self.offset, self.shape = rate, latency, offset, shape
        self.seen = []

    def measure(self, t, nodes, speed):
        self.seen.append((t, np.array(nodes), np.array(speed)))
        out = np.array(nodes) if self.shape is None else np.zeros(self.shape)
        return out, t - self.offset


@pytest.fixture(scope="module")
def bench():
    # A 30 Hz / 10 ms camera (not the 60 Hz default): frames that do not fall on every
    # few ticks, and a latency of several ticks, are what these tests look at.
    params = {"rate": 30.0, "exposure": 0.01}
    return PositioningBench(SHORT, cable=True, source="model", source_params=params)


def test_blur_model_error_and_dropout_follow_the_tables():
    cam = BlurCameraModel(rate=30.0, exposure=0.01)
    n = 20000
    for speed, mean_mm, miss in ((0.0, 0.65, 0.07), (1.0, 14.0, 0.465), (0.375, 2.675, 0.089)):
        pts, tc = cam.measure(1.0, np.zeros((n, 3)), np.full(n, speed))
        assert tc == 1.0
        lost = np.isnan(pts[:, 0])
        assert lost.mean() == pytest.approx(miss, abs=0.012)
        # sigma per axis is chosen so that the mean error norm is the table's mean error
        norm_mm = np.linalg.norm(pts[~lost], axis=1) * 1e3
        assert norm_mm.mean() == pytest.approx(mean_mm, rel=0.03)
    # the tables are in blur length: a 3x shorter exposure is the same camera 3x slower
    short = BlurCameraModel(rate=60.0, exposure=0.01 / 3)
    np.testing.assert_allclose(short.sigma_m(np.array([0.9])), cam.sigma_m(np.array([0.3])))
    assert cam.latency == pytest.approx(0.005) and short.latency == pytest.approx(0.01 / 6)


@pytest.mark.parametrize(
    "kw",
    [
        {"rate": 0.0},
        {"rate": 30.0, "exposure": 0.05},  # longer than a frame
        {"processing": -1.0},
        {"error_mm": ((0.0, 1.0),)},  # one point is no table
        {"missing": ((1.0, 0.1), (2.0, 0.2))},  # does not start at blur 0
        {"error_mm": ((0.0, 1.0), (2.0, math.nan))},
    ],
)
def test_blur_model_refuses_bad_settings(kw):
    with pytest.raises(ConfigError):
        BlurCameraModel(**kw)


def test_unknown_source_lists_the_valid_ones():
    with pytest.raises(ConfigError, match="model, rendered, white"):
        make_feature_source("kinect")
    with pytest.raises(ConfigError, match="feature source 'white'"):
        make_feature_source("white", fps=3)


def test_modelled_camera_frames_at_30_hz_with_their_capture_time(bench):
    est = ConstantEstimator(node_indices=NODES)
    run = bench.run("drsmc", estimator=est, seed=2, record_measurements=True)
    arrive = np.array([m[0] for m in run.measurements])
    capture = np.array([m[1] for m in run.measurements])
    np.testing.assert_allclose(np.diff(capture), 1 / 30, atol=1e-3 + 1e-9)  # tick rounding
    assert len(capture) == run.frames == len(est.calls) == math.floor(run.t[-1] * 30) + 1
    # delivered on the first tick after the 5 ms latency (half the 10 ms exposure)
    assert ((arrive - capture >= 0.005 - 1e-9) & (arrive - capture < 0.006 + 1e-9)).all()
    np.testing.assert_allclose(est.frame_times, capture)  # the estimator gets the capture time
    pts = np.array([m[2] for m in run.measurements])
    # the clamped ends come from the kinematics: never missing, the same as the clamp path
    assert np.isfinite(pts[:, [0, -1]]).all()
    ticks = np.round(capture / 0.001).astype(int)
    np.testing.assert_allclose(pts[:, 0], run.pos[ticks], atol=1e-12)  # node 0: the clamp
    assert np.abs(pts[:, -1] - pts[0, -1]).max() < 1e-4  # the fixture end stays
    # the interior points are noisy (fresh noise each frame) and some are missing
    assert np.isnan(pts[:, 1:-1, 0]).any()
    assert not np.allclose(pts[0, 1], pts[1, 1])


def test_a_camera_model_plugs_in_and_sees_the_true_points_and_speeds(bench):
    model = RecordingModel(rate=20.0, latency=0.01, offset=0.002)
    bench_src, bench.source = bench.source, ModelledCamera(model)
    try:
        est = ConstantEstimator(node_indices=NODES)
        run = bench.run("drsmc", estimator=est, record_measurements=True)
    finally:
        bench.source = bench_src
    t_seen = np.array([s[0] for s in model.seen])
    np.testing.assert_allclose(np.diff(t_seen), 0.05, atol=1e-9)
    speeds = np.array([s[2] for s in model.seen])
    assert speeds.shape == (len(t_seen), 3) and speeds.max() > 0.3  # the move is in there
    arrive = np.array([m[0] for m in run.measurements])
    n = len(arrive)  # a frame captured in the last 10 ms is never delivered
    assert len(t_seen) - 1 <= n <= len(t_seen)
    np.testing.assert_allclose(est.frame_times, t_seen[:n] - 0.002)
    np.testing.assert_allclose(arrive - np.array(est.frame_times), 0.01, atol=1e-9)
    # exact model: the estimator's interior points are what the model was shown
    pts = np.array([m[2] for m in run.measurements])
    np.testing.assert_allclose(pts[:, 1:-1], np.array([s[1] for s in model.seen])[: len(pts)])


@pytest.mark.parametrize(
    "model, match",
    [
        (RecordingModel(shape=(2, 3)), "must return"),
        (RecordingModel(offset=-0.01), "capture time <= t"),
    ],
)
def test_a_camera_model_with_bad_output_is_refused(bench, model, match):
    bench_src, bench.source = bench.source, ModelledCamera(model)
    try:
        with pytest.raises(ConfigError, match=match):
            bench.run("drsmc", estimator=ConstantEstimator(node_indices=NODES))
    finally:
        bench.source = bench_src


def test_a_camera_model_without_rate_or_measure_is_refused():
    class NoRate:
        latency = 0.0

        def measure(self, t, nodes, speed):
            return nodes, t

    with pytest.raises(ConfigError, match="rate"):
        ModelledCamera(NoRate())
    with pytest.raises(ConfigError, match="measure"):
        ModelledCamera(object())
    with pytest.raises(ConfigError, match="not both"):
        ModelledCamera(RecordingModel(), rate=10.0)


def test_rendered_source_needs_the_feature_nodes():
    with pytest.raises(ConfigError, match="feature nodes"):
        PositioningBench(SHORT, cable=True, source="rendered")
    with pytest.raises(ConfigError, match="interior"):
        RenderedCamera().camera_config((0, 50), 51)


@pytest.mark.slow
def test_rendered_camera_measures_the_cubes_at_the_camera_rate():
    from cablefx.sim.camera import CameraConfig

    nodes = (0, 8, 15, 23, 30, 40, 50)
    src = RenderedCamera(CameraConfig(subframes=1))
    b = PositioningBench(SHORT, cable=True, source=src, feature_nodes=nodes)
    assert sorted(b.scene.markers.nodes) == [8, 15, 23, 30, 40]
    est = ConstantEstimator(node_indices=nodes)
    truth = []
    step = est.step

    def logged(t, positions, frame_time=None):
        truth.append(b.scene.node_positions()[list(nodes)])
        return step(t, positions, frame_time=frame_time)

    est.step = logged
    run = b.run("drsmc", estimator=est, record_measurements=True)
    arrive = np.array([m[0] for m in run.measurements])
    np.testing.assert_allclose(np.diff(arrive), 1 / 30, atol=1e-3 + 1e-9)
    # one sub-frame in the middle of the 10 ms exposure, available at its end
    np.testing.assert_allclose(arrive - np.array(est.frame_times), 0.005, atol=1e-9)
    pts = np.array([c[1] for c in est.calls])
    err = np.linalg.norm(pts - np.array(truth), axis=-1)[:, 1:-1]
    assert np.isnan(err).mean() < 0.5
    # truth is read at the frame's arrival, 5 ms after the capture: up to ~8 mm of motion
    assert np.nanmedian(err) < 0.01
    assert src.describe()["detect_ms"] > 0


def test_the_modelled_camera_defaults_to_the_project_camera():
    """The positioning benchmark's modelled camera runs at the rate and exposure the camera
    stage renders with (CameraConfig's defaults), not at a camera of its own."""
    from cablefx.sim.camera import CameraConfig

    cam, real = BlurCameraModel(), CameraConfig()
    assert (cam.rate, cam.exposure) == (real.fps, real.exposure)

"""``CameraConfig`` validation: frame rate, exposure and sub-frames within their documented
ranges (config/ranges.py, docs/ranges.md), refused with a ConfigError naming the setting."""

import pytest

from cablefx.config.errors import ConfigError
from cablefx.sim.camera import CameraConfig


def test_industrial_camera_settings_are_valid_and_round_trip():
    # 60 Hz at 3 ms, as industrial cameras run (issue 13).
    cam = CameraConfig(fps=60.0, exposure=0.003, subframes=3)
    assert (cam.fps, cam.exposure, cam.subframes) == (60.0, 0.003, 3)
    assert CameraConfig.from_dict(cam.to_dict()) == cam


def test_defaults_and_stored_settings():
    # 60 Hz / 3 ms since issue 13 (docs/perception.md, "Exposure and blur"); a data set
    # recorded with the former defaults stores them and loads them back unchanged.
    cam = CameraConfig()
    assert (cam.fps, cam.exposure, cam.subframes) == (60.0, 0.003, 3)
    old = {**cam.to_dict(), "fps": 30.0, "exposure": 0.01, "subframes": 4}
    old["nodes"] = list(old["nodes"])  # as JSON stores it
    back = CameraConfig.from_dict(old)
    assert (back.fps, back.exposure, back.subframes) == (30.0, 0.01, 4)


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("fps", 0.0, "camera fps"),
        ("fps", -30.0, "camera fps"),
        ("fps", 1001.0, "camera fps"),
        ("fps", float("nan"), "camera fps"),
        ("fps", True, "camera fps"),
        ("exposure", 0.0, "camera exposure"),
        ("exposure", float("inf"), "camera exposure"),
        ("exposure", "0.01", "camera exposure"),
        ("subframes", 0, "camera subframes"),
        ("subframes", 257, "camera subframes"),
        ("subframes", 2.0, "camera subframes"),
        ("subframes", True, "camera subframes"),
    ],
)
def test_out_of_range_settings_are_refused_by_name(field, value, needle):
    with pytest.raises(ConfigError, match=needle):
        CameraConfig(**{field: value})


def test_exposure_longer_than_the_frame_period_is_refused():
    with pytest.raises(ConfigError, match="exposure"):
        CameraConfig(fps=60.0, exposure=0.02)
    CameraConfig(fps=60.0, exposure=1 / 60)  # the whole period is allowed

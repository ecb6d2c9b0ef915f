"""The one JSON writer and the documented ranges."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError
from cablefx.config.jsonio import dumps, to_jsonable, write_json


def test_to_jsonable_turns_numpy_and_non_finite_into_json():
    obj = {1: (np.float64(1.5), np.int32(2)), "a": np.array([[np.nan, 1.0]]), "b": math.inf}
    assert to_jsonable(obj) == {"1": [1.5, 2], "a": [[None, 1.0]], "b": None}
    assert json.loads(dumps({"x": np.float32(np.inf)})) == {"x": None}


def test_write_json_is_atomic_and_strict(tmp_path):
    p = write_json(tmp_path / "sub" / "x.json", {"b": 1, "a": [np.nan]})
    assert p.read_text() == '{\n  "a": [\n    null\n  ],\n  "b": 1\n}\n'
    assert not list((tmp_path / "sub").glob(".*"))  # no temporary left behind
    (tmp_path / "file").write_text("")
    with pytest.raises(OSError):
        write_json(tmp_path / "file" / "x.json", {})


@pytest.mark.parametrize(
    "rng, good, bad",
    [
        (R.EPISODE_DURATION, [1e-3, 600.0], [0.0, -1.0, 600.1, math.nan, math.inf, True, "1"]),
        (R.SPEED, [0.1, 2.0], [0.0, 2.01, 1e9]),
        (R.SEED, [0, 2**32 - 1], [-1, 2**32, 1.0]),
        (R.N_EPISODES, [1, 10**6], [0, 10**6 + 1]),
    ],
)
def test_range_check(rng, good, bad):
    for v in good:
        assert rng.check("x", v) == v
    for v in bad:
        with pytest.raises(ConfigError, match=r"x must be"):
            rng.check("x", v)


def test_sim_config_enforces_the_ranges():
    from cablefx.sim.config import SimConfig, TrajectoryConfig

    with pytest.raises(ConfigError, match="episode_duration"):
        SimConfig(episode_duration=1e300)
    with pytest.raises(ConfigError, match="at least 2"):
        SimConfig(episode_duration=0.05)  # one frame at 20 Hz
    with pytest.raises(ConfigError, match="speed_range"):
        TrajectoryConfig(speed_range=(0.1, 1e9))
    assert SimConfig(episode_duration=0.1).frames_per_episode == 2

"""The requested mean clamp speed is honoured across the paper's range, deterministically."""

import numpy as np
import pytest

from cablefx.config import ConfigError
from cablefx.config.errors import SimulationError
from cablefx.sim.config import TrajectoryConfig
from cablefx.sim.trajectory import joint_trajectory


@pytest.mark.parametrize("speed, tol", [(0.1, 0.03), (0.3, 0.05), (0.6, 0.1), (1.0, 0.15)])
def test_mean_speed_tracks_request(speed, tol):
    # uniform tilt knots: an edge-held tilt may take a path out of the reach, which the episode
    # redraws (sim.episode.ATTEMPTS); here the speed profile is under test, not the reach
    cfg = TrajectoryConfig(tilt_edge=0.0)
    for seed in range(2):
        tr = joint_trajectory(cfg, 10.0, speed, np.random.default_rng([7, seed]))
        # clamp_speed: path length of the reference's forward kinematics / duration
        assert abs(tr.clamp_speed - speed) <= tol * speed, (seed, tr.clamp_speed)
        assert tr.cruise_speed <= cfg.max_cruise_ratio * speed * (1 + 1e-9)


def test_trajectory_is_deterministic_given_the_seed():
    cfg = TrajectoryConfig()
    a = joint_trajectory(cfg, 5.0, 0.5, np.random.default_rng([1, 2]))
    b = joint_trajectory(cfg, 5.0, 0.5, np.random.default_rng([1, 2]))
    c = joint_trajectory(cfg, 5.0, 0.5, np.random.default_rng([1, 3]))
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.qd, b.qd)
    assert np.abs(a.q - c.q).max() > 0.05


def test_bad_arguments_are_rejected():
    cfg = TrajectoryConfig()
    for kwargs in ({"duration": 0.0}, {"speed": -1.0}, {"speed": float("nan")}):
        args = {"duration": 2.0, "speed": 0.3, **kwargs}
        with pytest.raises(SimulationError, match="must be a finite number > 0"):
            joint_trajectory(cfg, args["duration"], args["speed"], np.random.default_rng(0))
    with pytest.raises(ConfigError, match="max_cruise_ratio"):
        TrajectoryConfig(max_cruise_ratio=0.5)
    with pytest.raises(ConfigError, match="max_clamp_acceleration"):
        TrajectoryConfig(max_clamp_acceleration=0.0)

import pytest

from cablefx.config import CableSpec, ConfigError
from cablefx.sim.config import SimConfig, SimSettings, TrajectoryConfig, get_preset


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"mass": -1.0}, "mass"),
        ({"n_segments": 0}, "n_segments"),
        ({"length": float("nan")}, "length"),
        ({"bend_stiffness": 0.0}, "bend_stiffness"),
        ({"n_segments": 2.5}, "integer"),
    ],
)
def test_cable_spec_rejects_bad_values(kwargs, match):
    with pytest.raises(ConfigError, match=match):
        CableSpec(**kwargs)


def test_sim_settings_validation():
    with pytest.raises(ConfigError, match="1 kHz"):
        SimSettings(timestep=0.002)
    with pytest.raises(ConfigError, match="divide"):
        SimSettings(record_hz=33.0)
    with pytest.raises(ConfigError, match="valid"):
        SimSettings(solver="magic")
    with pytest.raises(ConfigError, match="valid"):
        TrajectoryConfig(system="rossler")


def test_presets_and_round_trip():
    with pytest.raises(ConfigError, match="quick"):
        get_preset("huge")
    q = get_preset("quick")
    assert q.n_episodes * q.frames_per_episode >= 20000
    assert SimConfig.from_dict(q.to_dict()) == q
    with pytest.raises(ConfigError, match="unknown"):
        SimConfig.from_dict({**q.to_dict(), "bogus": 1})


def test_scaled_cable_keeps_cross_section():
    c = CableSpec().scaled(1.4)
    assert c.length == pytest.approx(1.54) and c.mass == pytest.approx(2.1)
    assert c.linear_density == pytest.approx(CableSpec().linear_density)

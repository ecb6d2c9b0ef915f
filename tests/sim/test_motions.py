"""Motion families, independent orientation, the trajectory registry and the episode draw."""

import numpy as np
import pytest

from cablefx.config.errors import ConfigError, SimulationError
from cablefx.robot.kinematics import fk_batch, flange_to_clamp
from cablefx.sim.config import SimConfig, TrajectoryConfig
from cablefx.sim.episode import episode_trajectory
from cablefx.sim.motions import (
    Trajectory,
    check_names,
    episode_region,
    get_trajectory,
    register_trajectory,
    timed_reference,
    trajectory_names,
)
from cablefx.sim.orientation import orientation_along, tool_angles, tool_rotation

FAMILIES = ["chaotic", "lissajous", "point_to_point"]


def _clamp(tr, every=50):
    pose = fk_batch(tr.q[::every]) @ flange_to_clamp()
    return pose[:, :3, 3], pose[:, :3, :3]


def test_tool_angles_invert_tool_rotation():
    rng = np.random.default_rng(0)
    ang = rng.uniform(-0.6, 0.6, (100, 3))
    back = tool_angles(tool_rotation(ang[:, 0], ang[:, 1], ang[:, 2]))
    np.testing.assert_allclose(back, ang, atol=1e-12)


def test_orientation_is_independent_and_within_its_ranges():
    cfg = TrajectoryConfig(tilt=0.4, yaw=0.3)
    s = np.linspace(0.0, 300.0, 30001)
    ang = tool_angles(orientation_along(cfg, s, np.random.default_rng(1)))
    assert np.all(np.abs(ang[:, :2]) <= 0.4 + 1e-9) and np.all(np.abs(ang[:, 2]) <= 0.3 + 1e-9)
    assert np.abs(ang[:, :2]).max() > 0.3  # reaches towards the edge of the range
    r = np.corrcoef(ang[:, 0], ang[:, 1])[0, 1]
    assert abs(r) < 0.1


def test_tilt_floor_keeps_away_from_the_middle():
    cfg = TrajectoryConfig(tilt=0.4, tilt_floor=0.75)
    ang = tool_angles(orientation_along(cfg, np.linspace(0, 20, 2001), np.random.default_rng(2)))
    assert np.abs(ang[:, :2]).min() >= 0.3 - 1e-9


@pytest.mark.parametrize("family", FAMILIES)
def test_families_respect_the_limits_start_at_rest_and_are_deterministic(family):
    cfg = TrajectoryConfig()
    gen = get_trajectory(family)
    a = gen(cfg, 8.0, 0.4, np.random.default_rng([5, 1]))
    b = gen(cfg, 8.0, 0.4, np.random.default_rng([5, 1]))
    np.testing.assert_array_equal(a.q, b.q)
    assert a.motion["family"] == family
    assert np.abs(a.qd).max() <= 1.005 * cfg.max_joint_velocity
    acc = np.abs(np.diff(a.qd, axis=0)).max(axis=0) / 0.001
    limit = np.array([cfg.max_joint_acceleration] * 3 + [cfg.max_wrist_acceleration] * 3)
    assert np.all(acc <= 1.05 * limit)
    np.testing.assert_allclose(a.qd[0], 0.0, atol=1e-6)
    np.testing.assert_allclose(np.gradient(a.q, 0.001, axis=0)[1:-1], a.qd[1:-1], atol=5e-3)
    assert 0.1 < a.clamp_speed < 0.8 and len(a.t) == 8001


def test_point_to_point_stops_and_reverses():
    tr = get_trajectory("point_to_point")(TrajectoryConfig(), 20.0, 0.5, np.random.default_rng(3))
    pos, _ = _clamp(tr, every=20)
    vel = np.diff(pos, axis=0) / 0.02
    speed = np.linalg.norm(vel, axis=1)
    assert (speed < 0.005).mean() > 0.1  # rests
    assert tr.motion["n_reversals"] >= 1
    # a reversal: the direction of travel turns by more than 170 degrees across a rest
    moving = vel[speed > 0.05]
    unit = moving / np.linalg.norm(moving, axis=1, keepdims=True)
    assert (np.einsum("ij,ij->i", unit[1:], unit[:-1]) < -0.98).any()


def test_lissajous_reverses_along_each_axis():
    tr = get_trajectory("lissajous")(TrajectoryConfig(), 20.0, 0.5, np.random.default_rng(4))
    pos, _ = _clamp(tr, every=20)
    vel = np.diff(pos, axis=0)
    assert all(np.sum(np.diff(np.sign(vel[:, k])) != 0) >= 2 for k in range(3))


def test_registry_refuses_unknown_and_duplicate_names():
    with pytest.raises(ConfigError, match="valid: .*lissajous"):
        check_names(["spiral"])
    with pytest.raises(ConfigError, match="unknown motion family"):
        TrajectoryConfig(motions=(("spiral", 1.0),))
    with pytest.raises(ConfigError, match="already registered"):
        register_trajectory("chaotic", get_trajectory("lissajous"))
    for bad in ((), (("chaotic", 0.0),), (("chaotic", 1.0), ("chaotic", 1.0)), ("chaotic",)):
        with pytest.raises(ConfigError):
            TrajectoryConfig(motions=bad)


class _Circle:
    name = "test_circle"

    def __call__(self, cfg, duration, speed, rng, dt=0.001, robot=None, q_start=None):
        centre = np.asarray(cfg.center)
        w = speed / 0.15

        def position(t):
            return centre + 0.15 * np.stack([np.cos(w * t), np.sin(w * t), 0 * t], axis=1)

        return timed_reference(cfg, position, duration, rng, {"radius_m": 0.15}, dt)


def test_a_registered_custom_generator_is_used_by_name():
    gen = _Circle()
    assert isinstance(gen, Trajectory)
    register_trajectory(gen.name, gen, overwrite=True)
    assert gen.name in trajectory_names()
    config = SimConfig(
        n_episodes=1,
        episode_duration=4.0,
        trajectory=TrajectoryConfig(motions=((gen.name, 1.0),)),
    )
    tr, speed, _, attempts = episode_trajectory(config, 0)
    assert tr.motion == {"family": gen.name, "radius_m": 0.15} and attempts == 1
    pos, _ = _clamp(tr)
    r = np.linalg.norm(pos[:, :2] - np.asarray(config.trajectory.center)[:2], axis=1)
    np.testing.assert_allclose(r, 0.15, atol=1e-6)


def test_episode_family_draw_follows_the_weights():
    config = SimConfig(episode_duration=2.0)
    drawn = [episode_trajectory(config, i)[0].motion["family"] for i in range(40)]
    assert set(drawn) == set(FAMILIES)
    assert 10 <= drawn.count("chaotic") <= 30


def test_legacy_config_draws_as_before_and_fails_once():
    legacy = SimConfig.from_dict({"trajectory": {}}).trajectory
    assert legacy.orientation == "orbit" and legacy.motions == (("chaotic", 1.0),)
    with pytest.raises(ConfigError, match="orbit"):
        TrajectoryConfig(orientation="orbit")  # the default mix has other families


def test_a_failing_generator_is_retried_then_raises():
    class Fails:
        name = "test_fails"
        calls = 0

        def __call__(self, *a, **k):
            Fails.calls += 1
            raise SimulationError("out of reach")

    with pytest.raises(SimulationError):
        episode_trajectory(SimConfig(episode_duration=2.0), 0, trajectory=Fails())
    assert Fails.calls == 3


def test_legacy_episode_draws_exactly_what_the_old_episode_did():
    """A data set made before the motion families: speed, then the chaotic reference, from the
    episode's generator, with no family draw in between (so it regenerates bit for bit)."""
    from cablefx.sim.trajectory import joint_trajectory

    config = SimConfig.from_dict({**SimConfig(episode_duration=3.0).to_dict(), "trajectory": {}})
    tr, speed, _, _ = episode_trajectory(config, 2)
    rng = np.random.default_rng([config.seed, 2])
    lo, hi = config.trajectory.speed_range
    assert speed == float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    old = joint_trajectory(config.trajectory, 3.0, speed, rng, dt=config.sim.timestep)
    np.testing.assert_array_equal(tr.q, old.q)


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"orientation": "random"}, "unknown orientation"),
        ({"tilt": 1.7}, r"tilt \(rad\) must be in"),
        ({"yaw": -0.1}, "yaw"),
        ({"tilt_floor": 1.0}, "tilt_floor"),
        ({"orientation_spacing": 0.0}, "orientation_spacing"),
        ({"tilt_edge": 1.5}, "tilt_edge"),
        ({"tilt_edge": float("nan")}, "tilt_edge"),
        ({"region_scale": (0.0, 1.0)}, "region_scale"),
        ({"region_scale": (0.8, 0.5)}, "region_scale"),
        ({"region_scale": (0.5, 1.2)}, "region_scale"),
        ({"region_scale": 0.5}, "region_scale"),
    ],
)
def test_orientation_settings_are_validated(bad, match):
    with pytest.raises(ConfigError, match=match):
        TrajectoryConfig(**bad)


def test_motions_from_json_lists_compare_equal():
    cfg = TrajectoryConfig(motions=[["chaotic", 1], ["lissajous", 2]])
    assert cfg.motions == (("chaotic", 1), ("lissajous", 2))
    assert SimConfig.from_dict(SimConfig(trajectory=cfg).to_dict()).trajectory == cfg


def test_tilt_edge_holds_an_axis_at_the_edge_of_its_range():
    from cablefx.sim.orientation import EDGE_BAND

    cfg = TrajectoryConfig(tilt=0.4, tilt_edge=1.0)
    for seed in range(4):
        rng = np.random.default_rng(seed)
        ang = tool_angles(orientation_along(cfg, np.linspace(0, 20, 2001), rng))
        assert np.abs(ang[:, :2]).min() >= EDGE_BAND * 0.4 - 1e-9
        assert np.abs(ang[:, :2]).max() <= 0.4 + 1e-9
        assert np.all(np.abs(np.sign(ang[:, :2]).sum(axis=0)) == len(ang))  # one side each


def test_tilt_edge_puts_more_frames_near_the_edge_than_uniform_knots():
    s = np.linspace(0, 10, 1001)

    def beyond(edge):
        cfg = TrajectoryConfig(tilt=0.4, tilt_edge=edge)
        ang = [tool_angles(orientation_along(cfg, s, np.random.default_rng(k))) for k in range(60)]
        return float((np.abs(np.vstack(ang)[:, :2]) > 0.8 * 0.4).mean())

    uniform, edged = beyond(0.0), beyond(0.4)
    assert uniform < 0.05 and edged > 2 * uniform


def test_episode_region_is_a_sub_box_and_draws_nothing_when_whole():
    cfg = TrajectoryConfig(region_scale=(0.5, 0.8))
    c, h = np.asarray(cfg.center), np.asarray(cfg.half_size)
    for seed in range(20):
        sub = episode_region(cfg, np.random.default_rng(seed))
        scale = np.asarray(sub.half_size) / h
        assert np.allclose(scale, scale[0]) and 0.5 <= scale[0] <= 0.8
        lo, hi = np.asarray(sub.center) - sub.half_size, np.asarray(sub.center) + sub.half_size
        assert np.all(lo >= c - h - 1e-12) and np.all(hi <= c + h + 1e-12)
        assert sub.region_scale == (1.0, 1.0) and episode_region(sub, None) is sub
    whole = TrajectoryConfig(region_scale=(1.0, 1.0))
    rng = np.random.default_rng(3)
    before = rng.bit_generator.state
    assert episode_region(whole, rng) is whole and rng.bit_generator.state == before


def test_episode_records_its_region_and_the_clamp_stays_inside_it():
    config = SimConfig(episode_duration=4.0, trajectory=TrajectoryConfig(region_scale=(0.5, 0.6)))
    for i in range(3):
        tr, _, _, _ = episode_trajectory(config, i)
        reg = tr.motion["region"]
        pos, _ = _clamp(tr)
        # the chaotic orbit may reach 1.3 x the box (docs/trajectories.md, section 1)
        out = np.abs(pos - reg["center"]) / np.asarray(reg["half_size"])
        assert out.max() <= 1.3 + 1e-6, (tr.motion["family"], out.max())


def test_data_sets_without_the_new_fields_draw_as_before():
    """An info.json written before region_scale / tilt_edge: the whole box, uniform knots."""
    d = SimConfig(episode_duration=3.0).to_dict()
    for key in ("region_scale", "tilt_edge"):
        del d["trajectory"][key]
    old = SimConfig.from_dict(d).trajectory
    assert old.region_scale == (1.0, 1.0) and old.tilt_edge == 0.0
    assert old.orientation == "independent" and len(old.motions) == 3

"""Missing points, Eq. (4): accuracy on smooth cables, the blend with the last measurement,
online == offline, and a clear error instead of an invented cable."""

import numpy as np
import pytest

from cablefx.config.errors import ConfigError, DataError
from cablefx.representation import MissingPointFiller, fill_missing, interpolation_weights
from cablefx.representation.synthetic import bent_cable

N = 51
L = 1.1


def catenary(length=L, n=N, a=0.4):
    # Arc-length parametrised catenary hanging from the gripper: nodes exactly length/(n-1) apart.
    s = np.linspace(-0.3, length - 0.3, n)
    x, z = a * np.arcsinh(s / a), np.sqrt(a**2 + s**2) - a
    return np.stack([0.8 * x, 0.6 * x, z], axis=-1)  # in a vertical plane at 37 deg


def worst_error(cable, k, arc=None):
    errs = []
    for start in range(1, len(cable) - k):
        mask = np.ones(len(cable), bool)
        mask[start : start + k] = False
        filled = interpolation_weights(mask, arc) @ np.where(mask[:, None], cable, 0.0)
        errs.append(np.linalg.norm(filled - cable, axis=1).max())
    return max(errs)


@pytest.mark.parametrize("cable", [bent_cable(), catenary()], ids=["sine-bent", "catenary"])
def test_one_missing_point_within_1mm_and_error_grows_with_the_gap(cable):
    assert np.allclose(np.linalg.norm(np.diff(cable, axis=0), axis=1), L / (N - 1), rtol=1e-3)
    errors = [worst_error(cable, k) for k in (1, 2, 3, 5)]
    assert errors[0] < 1e-3
    assert errors == sorted(errors)
    assert errors[3] < 5e-3


def test_end_points_use_the_one_sided_tangent():
    cable = bent_cable()
    for missing in ([0], [N - 1], [0, 1]):
        mask = np.ones(N, bool)
        mask[missing] = False
        filled = interpolation_weights(mask) @ np.where(mask[:, None], cable, 0.0)
        err = np.linalg.norm(filled - cable, axis=1).max()
        assert err < (1e-3 if len(missing) == 1 else 2e-3), (missing, err)


def test_exact_for_a_quadratic_curve_and_straight_with_two_points():
    s = np.linspace(0, 1, 8)
    curve = np.stack([s, s**2, 0.5 * s - s**2], axis=-1)
    mask = np.array([1, 0, 0, 1, 1, 0, 1, 1], bool)
    filled = interpolation_weights(mask) @ np.where(mask[:, None], curve, 0.0)
    np.testing.assert_allclose(filled, curve, atol=1e-12)
    mask = np.zeros(8, bool)
    mask[[2, 6]] = True
    filled = interpolation_weights(mask) @ np.where(mask[:, None], curve, 0.0)
    line = curve[2] + (s[:, None] - s[2]) / (s[6] - s[2]) * (curve[6] - curve[2])
    np.testing.assert_allclose(filled, line, atol=1e-12)


def test_uneven_feature_points_need_their_arc_positions():
    nodes = np.array([0, 3, 6, 10, 16, 22, 28, 35, 42, 50])
    cable = catenary()[nodes]
    mask = np.ones(len(nodes), bool)
    mask[4] = False
    zeroed = np.where(mask[:, None], cable, 0.0)
    right = np.linalg.norm(interpolation_weights(mask, nodes) @ zeroed - cable, axis=1).max()
    wrong = np.linalg.norm(interpolation_weights(mask) @ zeroed - cable, axis=1).max()
    assert right < 2e-3 < wrong


def _episode(n_t=40, dt=0.01):
    t = np.arange(n_t) * dt
    frames = np.stack([bent_cable(n_nodes=11, phase=0.5 * np.sin(3 * ti)) for ti in t])
    return t, frames


def test_blend_weight_decays_from_the_last_measurement():
    t, truth = _episode()
    meas = truth.copy()
    meas[10:, 4] = np.nan  # point 4 occluded from frame 10 on
    tau = 0.03
    out = fill_missing(meas, dt=0.01, tau=tau)
    bezier = fill_missing(meas, dt=0.01, tau=0.0).positions
    for k in (10, 12, 20):
        mu = np.exp(-(t[k] - t[9]) / tau)
        np.testing.assert_allclose(out.positions[k, 4], (1 - mu) * bezier[k, 4] + mu * truth[9, 4])
    np.testing.assert_array_equal(out.positions[:, [0, 5]], truth[:, [0, 5]])
    assert out.measured[10:, 4].sum() == 0 and out.measured.sum() == truth[..., 0].size - 30
    assert np.abs(out.velocities[5:-5] - np.gradient(out.positions, 0.01, axis=0)[5:-5]).max() == 0


def test_never_measured_point_is_pure_bezier_and_online_matches_offline():
    t, truth = _episode()
    meas = truth.copy()
    rng = np.random.default_rng(0)
    gone = rng.random(meas.shape[:2]) < 0.25
    gone[:, [0, 10]] &= rng.random((len(t), 2)) < 0.5
    gone[:, 7] = True  # never measured
    meas[gone] = np.nan
    off = fill_missing(meas, dt=0.01, tau=0.02, scheme="backward", cutoff_hz=10.0)
    filler = MissingPointFiller(11, dt=0.01, tau=0.02, cutoff_hz=10.0)
    on = [filler.update(frame) for frame in meas]
    np.testing.assert_allclose(np.array([p for p, _ in on]), off.positions, atol=1e-12)
    np.testing.assert_allclose(np.array([v for _, v in on]), off.velocities, atol=1e-9)
    bezier = fill_missing(meas, dt=0.01, tau=0.0).positions
    np.testing.assert_allclose(off.positions[:, 7], bezier[:, 7])
    # Only 11 points, 0.11 m apart, a quarter of them missing: centimetres, not decimetres.
    assert np.linalg.norm(off.positions - truth, axis=-1).max() < 0.05


def test_fewer_than_two_measured_points_is_an_error_not_a_made_up_cable():
    _, truth = _episode()
    meas = truth.copy()
    meas[7] = np.nan
    meas[9, 1:] = np.nan
    with pytest.raises(DataError, match=r"frame 7 has only 0 of 11.*2 frames"):
        fill_missing(meas, dt=0.01)
    filler = MissingPointFiller(11, dt=0.01)
    filler.update(truth[0])
    with pytest.raises(DataError, match="only 1 of 11"):
        filler.update(meas[9])
    with pytest.raises(DataError, match="only 0 of 11"):
        interpolation_weights(np.zeros(11, bool))


def test_bad_inputs_name_the_problem():
    _, truth = _episode()
    with pytest.raises(DataError, match=r"\(T, m, 3\)"):
        fill_missing(truth[0], dt=0.01)
    with pytest.raises(ConfigError, match="dt"):
        fill_missing(truth)
    with pytest.raises(ConfigError, match="tau"):
        fill_missing(truth, dt=0.01, tau=-1.0)
    with pytest.raises(DataError, match="increasing"):
        fill_missing(truth, times=np.zeros(len(truth)))
    with pytest.raises(ConfigError, match="strictly increasing"):
        interpolation_weights(np.ones(11, bool), arc=np.zeros(11))
    filler = MissingPointFiller(11, dt=0.01)
    with pytest.raises(DataError, match=r"\(11, 3\)"):
        filler.update(truth[0, :5])
    filler.update(truth[0], t=1.0)
    with pytest.raises(DataError, match="not after"):
        filler.update(truth[1], t=1.0)


def test_complete_frames_skip_the_fill_with_the_same_result():
    # A complete frame takes the shortcut (no weights, nothing held); the general path with
    # the unit matrix must give the same positions, velocities and memory.
    t, truth = _episode()
    meas = truth.copy()
    meas[10:14, 4] = np.nan  # a gap, then complete frames again
    fast = MissingPointFiller(11, dt=0.01, tau=0.02)
    out = [fast.update(frame, t=k * 0.01) for k, frame in enumerate(meas)]
    off = fill_missing(meas, dt=0.01, tau=0.02, scheme="backward")
    np.testing.assert_allclose(np.array([p for p, _ in out]), off.positions, atol=1e-12)
    np.testing.assert_allclose(np.array([v for _, v in out]), off.velocities, atol=1e-9)
    np.testing.assert_array_equal(fast._last_p, meas[-1])
    with pytest.raises(DataError, match="not after"):
        fast.update(meas[0], t=0.0)
    with pytest.raises(ConfigError, match="dt"):
        fast.update(meas[0], t=np.inf)  # an infinite step is still refused by the velocity

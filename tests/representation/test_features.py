"""OF, RF, FM and EFM: values, layouts and shapes as documented in docs/representations.md."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cablefx.config.errors import ConfigError, DataError
from cablefx.representation import features as F

finite = st.floats(-2.0, 2.0, allow_nan=False, width=64)


@st.composite
def cable_states(draw, m_min=2, m_max=51, batch=True):
    m = draw(st.integers(m_min, m_max))
    lead = (draw(st.integers(1, 3)),) if batch and draw(st.booleans()) else ()
    p = draw(arrays(float, (*lead, m, 3), elements=finite))
    v = draw(arrays(float, (*lead, m, 3), elements=finite))
    return p, v


def distinct_state(m, lead=(), seed=0):
    # Distinct values everywhere, so "each value exactly once" is checkable by value.
    rng = np.random.default_rng(seed)
    return rng.normal(size=(*lead, m, 3)), rng.normal(size=(*lead, m, 3))


def test_of_and_rf_values_follow_eqs_1_and_2():
    p = np.arange(9.0).reshape(3, 3)
    v = -np.arange(9.0).reshape(3, 3)
    np.testing.assert_array_equal(F.original_features(p, v), np.concatenate([p, v], 1).ravel())
    rf = F.relative_features(p, v)
    np.testing.assert_array_equal(rf[:6], [3, 3, 3, -3, -3, -3])
    assert F.relative_sequence(p, v).shape == (2, 6)
    np.testing.assert_array_equal(rf, F.relative_sequence(p, v).ravel())


@given(cable_states(), arrays(float, 3, elements=finite), arrays(float, 3, elements=finite))
def test_rf_invariant_to_translating_the_whole_cable(state, dp, dv):
    p, v = state
    base = F.relative_features(p, v)
    # Translation changes positions only; a uniform velocity offset (moving frame) cancels too.
    np.testing.assert_allclose(F.relative_features(p + dp, v), base, atol=1e-12)
    np.testing.assert_allclose(F.relative_features(p + dp, v + dv), base, atol=1e-12)
    np.testing.assert_allclose(F.feature_map(p + dp, v + dv), F.feature_map(p, v), atol=1e-12)


@pytest.mark.parametrize("m", range(6, 52))
@pytest.mark.parametrize("pad_at", ["outer", "centre"])
def test_fm_holds_every_rf_value_exactly_once(m, pad_at):
    p, v = distinct_state(m, seed=m)
    seq = F.relative_sequence(p, v)
    fm = F.feature_map(p, v, pad_at=pad_at)
    h, w = fm.shape[1:]
    assert fm.shape == F.map_shape(m) == (6, h, w)
    assert h * w == F.helix_cells(m - 1) >= m - 1 and h <= w <= h + 1
    cells = fm.reshape(6, -1).T
    used = np.any(cells != 0, axis=1)
    assert used.sum() == m - 1
    np.testing.assert_array_equal(np.sort(cells[used], axis=0), np.sort(seq, axis=0))
    assert len(np.unique(cells[used].ravel())) == seq.size  # every value once, no repeats
    _, _, rows, cols = F.helix_layout(m - 1, pad_at)
    np.testing.assert_array_equal(fm[:, rows, cols].T, seq)


@given(cable_states(m_min=6))
@settings(max_examples=30)
def test_fm_cells_match_rf_rows_for_random_states(state):
    p, v = state
    seq = F.relative_sequence(p, v)
    fm = F.feature_map(p, v)
    _, _, rows, cols = F.helix_layout(seq.shape[-2])
    np.testing.assert_array_equal(np.moveaxis(fm[..., rows, cols], -2, -1), seq)
    pad = np.ones(fm.shape[-2:], bool)
    pad[rows, cols] = False
    assert np.all(fm[..., pad] == 0)


def test_helix_puts_the_gripper_segment_at_the_centre_and_spirals_out():
    h, w, rows, cols = F.helix_layout(9)
    grid = np.full((h, w), -1)
    grid[rows, cols] = np.arange(9)
    np.testing.assert_array_equal(grid, [[6, 7, 8], [5, 0, 1], [4, 3, 2]])
    h, w, rows, cols = F.helix_layout(10)  # m = 11: 3 x 4 grid, two outer cells padded
    grid = np.full((h, w), -1)
    grid[rows, cols] = np.arange(10)
    np.testing.assert_array_equal(grid, [[6, 7, 8, 9], [5, 0, 1, -1], [4, 3, 2, -1]])
    _, _, rows_c, cols_c = F.helix_layout(10, "centre")
    assert (rows_c[0], cols_c[0]) == (2, 2)  # two zeros first: feature 0 in spiral cell 2
    # Successive features are grid neighbours: the spiral never jumps.
    for n in (5, 20, 50):
        _, _, r, c = F.helix_layout(n)
        assert np.all(np.abs(np.diff(r)) + np.abs(np.diff(c)) == 1)


@pytest.mark.parametrize("m", [6, 10, 17, 51])
@pytest.mark.parametrize("tiles", [1, 3, 5])
def test_efm_repeat_is_the_fm_tiled_with_the_original_in_the_centre(m, tiles):
    p, v = distinct_state(m, lead=(2,))
    fm = F.feature_map(p, v)
    efm = F.extended_feature_map(p, v, tiles=tiles)
    _, h, w = F.map_shape(m)
    assert efm.shape == (2, 6, tiles * h, tiles * w)
    c = tiles // 2
    np.testing.assert_array_equal(efm[..., c * h : (c + 1) * h, c * w : (c + 1) * w], fm)
    for i in range(tiles):
        for j in range(tiles):
            np.testing.assert_array_equal(efm[..., i * h : (i + 1) * h, j * w : (j + 1) * w], fm)


@pytest.mark.parametrize("m", [6, 10, 51])
@pytest.mark.parametrize("history", [1, 2, 4, 9, 10])
def test_efm_sequence_holds_each_frame_once_newest_at_centre(m, history):
    p, v = distinct_state(m, lead=(3, history), seed=history)
    fm = F.feature_map(p, v)  # (3, T, 6, H, W)
    _, h, w = F.map_shape(m)
    efm = F.sequential_feature_map(p, v)
    ht, wt, rows, cols = F.helix_layout(history)
    assert efm.shape == (3, 6, ht * h, wt * w)
    for k in range(history):  # k-th newest frame sits on tile k of the helix
        r, c = rows[k], cols[k]
        tile = efm[..., r * h : (r + 1) * h, c * w : (c + 1) * w]
        np.testing.assert_array_equal(tile, fm[:, history - 1 - k])
    nonzero = efm[efm != 0]
    assert nonzero.size == fm[fm != 0].size == 3 * history * (m - 1) * 6
    stacked = F.sequential_feature_map(p, v, stacking="channels")
    assert stacked.shape == (3, 6 * history, h, w)
    np.testing.assert_array_equal(
        stacked[:, 6:12] if history > 1 else stacked, fm[:, 1] if history > 1 else fm[:, 0]
    )


@pytest.mark.parametrize("m", [6, 11, 51])
@pytest.mark.parametrize("history", [1, 2, 4])
def test_efm_stack_holds_every_frame_s_whole_efm_newest_first(m, history):
    p, v = distinct_state(m, lead=(3, history), seed=history)
    efm = F.extended_feature_map(p, v)  # (3, T, 6, tH, tW)
    got = F.stacked_feature_map(p, v)
    assert got.shape == (3, 6 * history, *efm.shape[-2:])
    for k in range(history):  # channels 6k .. 6k + 5: the frame k steps back
        np.testing.assert_array_equal(got[:, 6 * k : 6 * k + 6], efm[:, history - 1 - k])
    if history == 1:
        np.testing.assert_array_equal(got, efm[:, 0])  # one frame: the EFM itself
    with pytest.raises(ConfigError, match="history axis"):
        F.stacked_feature_map(p[0, 0], v[0, 0])


def test_wrong_shapes_and_nan_are_rejected_with_a_message():
    p, v = distinct_state(10)
    with pytest.raises(DataError, match=r"\(\.\.\., m, 3\)"):
        F.feature_map(p[:, :2], v[:, :2])
    with pytest.raises(DataError, match="same shape"):
        F.relative_features(p, v[:-1])
    with pytest.raises(DataError, match="at least 2 feature points"):
        F.relative_features(p[:1], v[:1])
    bad = p.copy()
    bad[4, 1] = np.nan
    with pytest.raises(DataError, match=r"NaN.*index \(4, 1\).*missing"):
        F.feature_map(bad, v)
    with pytest.raises(ConfigError, match="odd"):
        F.extended_feature_map(p, v, tiles=2)
    with pytest.raises(ConfigError, match="history axis"):
        F.sequential_feature_map(p, v)
    with pytest.raises(ConfigError, match="stacking"):
        F.sequential_feature_map(p[None], v[None], stacking="diagonal")
    with pytest.raises(ConfigError, match="pad_at"):
        F.feature_map(p, v, pad_at="middle")


@pytest.mark.parametrize(
    ("name", "state"),
    [("of", (7, 3)), ("rf", (7, 3)), ("rf_seq", (7, 3)), ("fm", (10, 3)), ("efm", (10, 3)),
     ("efm", (13, 3)), ("efm_seq", (3, 10, 3)), ("efm_seq", (5, 7, 3)),
     ("efm_stack", (2, 11, 3))],
)  # fmt: skip
def test_difference_gather_reproduces_each_representation_bit_for_bit(name, state):
    from cablefx.representation import get
    from cablefx.representation.features import difference_gather

    rep = get(name)
    plus, minus, shape = difference_gather(rep.transform, state)
    rng = np.random.default_rng(5)
    p, v = rng.normal(size=(2, 3, *state)) * 10.0 ** rng.integers(-3, 3, size=(2, 3, *state))
    s = np.concatenate([p.reshape(3, -1), v.reshape(3, -1), np.zeros((3, 1))], axis=1)
    got = (s[:, plus] - s[:, minus]).reshape(3, *shape)
    np.testing.assert_array_equal(got, rep.transform(p, v))


def test_difference_gather_refuses_other_maps():
    from cablefx.representation.features import difference_gather

    assert difference_gather(lambda p, v: 2.0 * p, (4, 3)) is None  # not a copy or difference
    assert difference_gather(lambda p, v: p + v, (4, 3)) is None  # two plus terms
    assert difference_gather(lambda p, v: np.abs(p - v), (4, 3)) is None  # not linear


def test_gather_encoder_batch_and_in_place_batch_1_agree_bit_for_bit():
    from cablefx.representation import get
    from cablefx.representation.features import GatherEncoder

    rep = get("efm_seq")
    enc = GatherEncoder.build(rep.transform, (3, 10, 3))
    p, v = np.random.default_rng(2).normal(size=(2, 4, 3, 10, 3))
    want = rep.transform(p, v).astype(np.float32)
    np.testing.assert_array_equal(enc.encode(p, v), want)
    x1 = enc.x1
    for k in range(4):
        assert enc.encode1(p[k], v[k]) is x1  # the same buffer every call
        np.testing.assert_array_equal(x1[0], want[k])
    assert GatherEncoder.build(lambda p, v: p * v, (4, 3)) is None

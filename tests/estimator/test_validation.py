"""Issue 17 classes 1-3 at the estimator's public boundary, and a hypothesis fuzz run.

Every case ends as a finite result, a cablefx error naming the problem, or the
``on_insufficient="nan"`` result (NaN rows, ``last_valid`` False): never a traceback, a hang or a
non-finite number returned as valid.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cablefx.config.errors import CablefxError, DataError
from cablefx.data.load import load_dataset
from cablefx.estimator import CableEffectEstimator, EstimatorInputError


@pytest.fixture(scope="module")
def frames(data_dir, plsr_run):
    est = CableEffectEstimator.load(plsr_run)
    return load_dataset(data_dir).episodes[1]["node_pos"][:, list(est.node_indices)]


def _state(est):
    s = est._stream
    return (s.filler.snapshot(), s.hist, s.frame_time, est._cached, est._t_last, est.last_valid)


def _same_state(a, b):
    fa, fb = a[0], b[0]
    assert all(x is y for x, y in zip(fa, fb, strict=True))
    assert a[1] is b[1] and a[2:5] == b[2:5] or (a[1] is b[1] and a[2] == b[2])
    assert a[5] == b[5]


@pytest.mark.parametrize("value", [1e30, 1e39, -1e300, 1e3])
def test_absurd_finite_coordinates_are_refused(plsr_run, frames, value):
    est = CableEffectEstimator.load(plsr_run)
    q = frames.copy()
    q[5, 0, 0] = value  # class 1: one absurd coordinate in a sequence
    with pytest.raises(EstimatorInputError, match="not a measurement of this cable"):
        est.predict(q)
    lenient = CableEffectEstimator.load(plsr_run, on_insufficient="nan")
    w = lenient.predict(q)
    assert np.isnan(w[5]).all() and np.isfinite(np.delete(w, 5, axis=0)).all()
    assert not lenient.last_valid and not lenient.last_valid_mask[5]


def test_collapsed_cable_is_refused(plsr_run, frames):
    est = CableEffectEstimator.load(plsr_run)
    flat = np.repeat(frames[0, :1], est.n_points, axis=0)
    with pytest.raises(EstimatorInputError, match="collapsed"):
        est.predict(flat)
    with pytest.raises(EstimatorInputError, match="collapsed"):
        est.step(0.0, flat)


def test_absurd_frame_does_not_poison_the_stream(plsr_run, frames):
    """Class 1, streaming: before, one 1e30 frame poisoned the next 1-4 outputs (Eq. 4 hold)."""
    clean = CableEffectEstimator.load(plsr_run, on_insufficient="nan")
    ref = [clean.step(k * 0.05, f) for k, f in enumerate(frames[:8])]
    est = CableEffectEstimator.load(plsr_run, on_insufficient="nan")
    out = []
    for k, f in enumerate(frames[:8]):
        if k == 3:
            bad = f.copy()
            bad[2] = np.nan
            bad[1, 1] = 1e30
            assert np.isnan(est.step(k * 0.05 - 0.01, bad)).all()
        out.append(est.step(k * 0.05, f))
    np.testing.assert_allclose(out, ref, rtol=1e-9, atol=1e-9)


def test_refused_step_leaves_no_trace(plsr_run, frames):
    """Class 2: step(0, P0); step(.05, P1); step(.10, bad) raises; the next valid step works
    and equals the stream that never saw the bad frame."""
    est = CableEffectEstimator.load(plsr_run)
    ref = CableEffectEstimator.load(plsr_run)
    for k in range(2):
        est.step(k * 0.05, frames[k])
        ref.step(k * 0.05, frames[k])
    before = _state(est)
    bad = frames[2].copy()
    bad[1:-1] = np.nan  # too few points
    for b, err in ((bad, EstimatorInputError), (np.full((6, 3), 1e39), EstimatorInputError),
                   (frames[2].astype(complex), DataError)):  # fmt: skip
        with pytest.raises(err):
            est.step(0.10, b)
        _same_state(before, _state(est))
    np.testing.assert_array_equal(est.step(0.10, frames[2]), ref.step(0.10, frames[2]))


BAD_DTYPES = [
    lambda a: a.astype(complex),
    lambda a: a.astype("timedelta64[ns]"),
    lambda a: a.astype("datetime64[ns]"),
    lambda a: a > 0,
    lambda a: a.astype(object),
    lambda a: a.astype(str),
]


@pytest.mark.parametrize("make", BAD_DTYPES)
def test_only_real_arrays(plsr_run, frames, make):
    """Class 3: complex lost its imaginary part; timedelta/datetime became ~10,448 N."""
    est = CableEffectEstimator.load(plsr_run)
    seq = frames[:4]
    with pytest.raises(DataError, match="dtype"):
        est.predict(make(seq))
    with pytest.raises(DataError, match="dtype"):
        est.step(0.0, make(seq[0]))
    w = np.zeros((4, 6))
    with pytest.raises(DataError, match="dtype"):
        est.decouple(make(w), seq)
    with pytest.raises(DataError, match="dtype"):
        est.predict(seq, twist=make(np.zeros((4, 6))))
    assert np.isfinite(est.predict(seq.astype(np.float32))).all()
    assert np.isfinite(est.decouple(np.zeros((4, 6), dtype=np.int64), seq)).all()


def test_twist_out_of_range(plsr_run, frames):
    est = CableEffectEstimator.load(plsr_run)
    tw = np.zeros(6)
    tw[0] = 1e6
    with pytest.raises(DataError, match="not a gripper motion"):
        est.step(0.0, frames[0], twist=tw)


# Fuzz ---------------------------------------------------------------------------------------
SPECIAL = [np.nan, np.inf, -np.inf, 1e30, 1e39, -1e300, 0.0, 1e3, 5e-324, 3.4e38]


def _case(draw, frames):
    kind = draw(st.sampled_from(["predict", "step", "decouple"]))
    n = draw(st.integers(1, 6))
    k0 = draw(st.integers(0, len(frames) - n))
    p = frames[k0 : k0 + n].copy()
    for _ in range(draw(st.integers(0, 4))):
        i, j, c = (
            draw(st.integers(0, n - 1)),
            draw(st.integers(0, p.shape[1] - 1)),
            draw(st.integers(0, 2)),
        )
        p[i, j, c] = draw(st.sampled_from(SPECIAL) | st.floats(-1e40, 1e40))
    if draw(st.booleans()):
        p = p + draw(st.floats(-2.0, 2.0))  # move the whole cable (may leave the bound)
    scale = draw(st.sampled_from([1.0, 1.0, 1e-6, 1e3]))  # shrink (collapse) or blow up
    with np.errstate(all="ignore"):
        p = p[0] + (p - p[0]) * scale if scale != 1.0 else p
    dtype = draw(st.sampled_from(["float64", "float32", "float16", "int64", "complex", "bool"]))
    with np.errstate(all="ignore"):
        p = p.astype(dtype) if dtype not in ("complex", "bool") else p.astype(dtype)
    mode = draw(st.sampled_from(["raise", "nan"]))
    gap = draw(st.sampled_from([0.05, 1e-9, 0.0, -0.05, 1e-300]))
    return kind, p, mode, gap


def _check(est, kind, p, mode, gap):
    try:
        if kind == "predict":
            out = np.atleast_2d(est.predict(p))
        elif kind == "decouple":
            out = np.atleast_2d(est.decouple(np.ones((len(p), 6)), p))
        else:
            out = []
            for k, f in enumerate(p):
                out.append(est.step(0.3 + k * gap, f))
                assert np.isfinite(out[-1]).all() == est.last_valid
            out = np.array(out)
    except CablefxError as exc:
        assert str(exc)  # a message naming the problem
        return "error"
    finite = np.isfinite(out).all(axis=1)
    if mode == "raise":
        assert finite.all(), "a non-finite wrench returned in raise mode"
    else:
        assert (finite | np.isnan(out).all(axis=1)).all()
        if not finite.all() and kind != "step":
            assert not est.last_valid
    assert (np.abs(out[finite]) < 1e6).all(), "an out-of-range wrench returned as valid"
    return "result"


def _fuzz(plsr_run, frames, n):
    ests = {m: CableEffectEstimator.load(plsr_run, on_insufficient=m) for m in ("raise", "nan")}

    @settings(max_examples=n, deadline=5000, derandomize=True,
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(st.data())
    def run(data):
        kind, p, mode, gap = data.draw(st.composite(lambda d: _case(d, frames))())
        est = ests[mode]
        est.reset()
        _check(est, kind, p, mode, gap)

    run()


def test_fuzz_fast(plsr_run, frames):
    _fuzz(plsr_run, frames, 150)


@pytest.mark.slow
def test_fuzz_slow(plsr_run, frames):
    _fuzz(plsr_run, frames, 3500)

"""History frames chosen by time (cablefx.estimator.history): offline and streaming."""

import numpy as np
import pytest

from cablefx.estimator.history import complete_rows, lag_error, lag_indices


def test_at_the_training_rate_the_history_is_the_last_frames():
    t = np.arange(7) * 0.05
    idx = lag_indices(t, 0.05, 3)
    want = np.clip(np.arange(7)[:, None] - 2 + np.arange(3), 0, None)  # padded with frame 0
    np.testing.assert_array_equal(idx, want)
    np.testing.assert_array_equal(complete_rows(t, 0.05, 3), np.arange(7) >= 2)
    assert lag_error(t, idx, 0.05).max() < 1e-9  # padding does not count as unmatched


@pytest.mark.parametrize("factor", [2, 3, 6])
def test_a_faster_camera_gets_the_frames_dt_apart(factor):
    dt = 0.05
    t = np.arange(40) * dt / factor + 0.1 * np.sin(np.arange(40)) * 1e-4  # with jitter
    idx = lag_indices(t, dt, 3)
    for k in range(2 * factor, 40):
        np.testing.assert_array_equal(idx[k], [k - 2 * factor, k - factor, k])
    assert lag_error(t, idx, dt)[2 * factor :].max() < 0.01


def test_lags_take_the_nearest_older_frame_newer_on_ties_and_never_the_frame_itself():
    t = np.array([0.0, 0.01, 0.07, 0.10])
    idx = lag_indices(t, 0.05, 2)
    # 0.10 - 0.05 = 0.05: 0.07 (0.02 off) beats 0.01 (0.04 off); 0.07 - 0.05 = 0.02: 0.01.
    np.testing.assert_array_equal(idx[:, 0], [0, 0, 1, 2])
    tie = lag_indices(np.array([0.0, 0.04, 0.06, 0.10]), 0.05, 2)
    assert tie[3, 0] == 2  # 0.04 and 0.06 both 0.01 from 0.05: the newer
    sparse = lag_indices(np.array([0.0, 0.2]), 0.05, 2)
    assert sparse[1, 0] == 0  # never frame 1 itself, however far frame 0 is
    assert lag_error(np.array([0.0, 0.2]), sparse, 0.05)[1] == pytest.approx(3.0)


def test_stream_and_offline_windows_take_the_same_frames_at_60_hz(seq_run):
    from cablefx.estimator import CableEffectEstimator

    est = CableEffectEstimator.load(seq_run)
    path = est.path
    rng = np.random.default_rng(4)
    n = 20
    t = np.arange(n) * est.dt / 3
    p = rng.normal(size=(n, path.m, 3)) * 0.01 + np.linspace(0, 1, path.m)[:, None]
    pf, vf = path.states(p, t)
    off_p, _ = path.windows(pf, vf, pad=True, times=t)
    stream = path.stream()
    for k in range(n):
        hp, _ = stream.push(p[k], float(t[k]), True, None)
        stream.commit()
        np.testing.assert_array_equal(hp[0], off_p[k])
        want = [max(k - 3 * j, 0) for j in range(path.history - 1, -1, -1)]
        np.testing.assert_array_equal(hp[0], p[want])  # positions dt, 2 dt ... before
    assert len(stream.hist) <= 3 * (path.history - 1) + 1  # the stream keeps only what it needs


def test_the_stream_s_plain_float_rule_equals_lag_indices_on_its_trimmed_buffer():
    """``last_row`` on the frames a stream keeps = ``lag_indices`` over the whole episode."""
    from cablefx.estimator.history import last_row

    rng = np.random.default_rng(1)
    dt = 0.05
    for _ in range(400):
        n, h = int(rng.integers(1, 30)), int(rng.integers(2, 5))
        gaps = rng.choice([dt / 3, dt / 2, dt, 2 * dt, 0.7 * dt, 1.3 * dt], size=n)
        t = np.cumsum(gaps * (1 + 0.05 * rng.normal(size=n)) + 1e-6)
        if rng.random() < 0.3:  # exact ties
            t = np.unique(np.round(t / (dt / 2)) * (dt / 2))
        full = lag_indices(t, dt, h)
        errs = lag_error(t, full, dt)
        buf, off = [], 0
        for k in range(len(t)):
            buf.append(float(t[k]))
            row, err = last_row(buf, dt, h, float(t[0]))
            assert [r + off for r in row] == list(full[k])
            assert err == pytest.approx(errs[k], abs=1e-12)
            off, buf = off + row[0], buf[row[0] :]

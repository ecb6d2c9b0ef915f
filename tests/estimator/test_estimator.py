"""CableEffectEstimator: shapes, missing points, error paths, streaming, decoupling, scaling."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from cablefx import CableEffectEstimator
from cablefx.config.errors import ConfigError, DataError
from cablefx.data.load import load_dataset
from cablefx.estimator import EstimatorInputError
from cablefx.representation import wrench_from_reference


@pytest.fixture(scope="module")
def episode(data_dir):
    return load_dataset(data_dir).episodes[1]


@pytest.fixture(scope="module")
def est(plsr_run):
    return CableEffectEstimator.load(plsr_run)


def _pv(est, ep):
    nodes = list(est.node_indices)
    return ep["node_pos"][:, nodes], ep["node_vel"][:, nodes]


def test_attributes(est, plsr_run):
    cfg = json.loads((plsr_run / "config.json").read_text())
    assert est.node_indices == tuple(cfg["node_indices"]) and est.n_points == 6
    assert est.representation == "rf" and est.history == 1
    assert est.dt == pytest.approx(0.05) and est.cable_length == pytest.approx(1.1)


def test_single_and_batch_shapes(est, episode):
    p, v = _pv(est, episode)
    batch = est.predict(p, v)
    assert batch.shape == (len(p), 6) and np.all(np.isfinite(batch))
    single = est.predict(p[7], v[7])
    assert single.shape == (6,)
    np.testing.assert_allclose(single, batch[7], rtol=1e-12, atol=1e-12)
    # A lone frame without velocities is taken at rest.
    np.testing.assert_allclose(est.predict(p[7]), est.predict(p[7], np.zeros_like(p[7])))


def test_missing_point_is_filled(est, episode):
    p, v = _pv(est, episode)
    holed = p.copy()
    holed[:, 2] = np.nan
    w_full, w_holed = est.predict(p, v), est.predict(holed, v)
    assert np.all(np.isfinite(w_holed)) and est.last_valid
    assert np.abs(w_holed - w_full).max() < 0.05 * np.abs(w_full).max()


def test_too_many_missing(plsr_run, episode):
    est = CableEffectEstimator.load(plsr_run)
    p, _ = _pv(est, episode)
    few = p[0].copy()
    few[1:4] = np.nan  # 3 of 6 left: still usable
    assert np.all(np.isfinite(est.predict(few)))
    few[4] = np.nan  # 2 left
    with pytest.raises(EstimatorInputError, match="fewer than 3"):
        est.predict(few)
    ends = p[0].copy()
    ends[[0, -1]] = np.nan
    with pytest.raises(EstimatorInputError):
        est.predict(ends)
    with pytest.raises(EstimatorInputError):
        est.step(0.0, few)
    lenient = CableEffectEstimator.load(plsr_run, on_insufficient="nan")
    batch = np.stack([p[0], few, p[2]])
    w = lenient.predict(batch, np.zeros_like(batch))
    assert np.isnan(w[1]).all() and np.isfinite(w[[0, 2]]).all() and not lenient.last_valid
    assert lenient.last_valid_mask.tolist() == [True, False, True]
    assert np.isnan(lenient.step(0.0, few)).all() and not lenient.last_valid
    assert np.isfinite(lenient.step(0.05, p[1])).all() and lenient.last_valid


def test_bad_input(est, episode):
    p, _ = _pv(est, episode)
    bad = p[0].copy()
    bad[3, 1] = np.inf
    with pytest.raises(DataError, match="infinite"):
        est.predict(bad)
    with pytest.raises(DataError, match=r"m = 6, got shape \(5, 3\)"):
        est.predict(p[0, :5])
    with pytest.raises(DataError, match=r"\(2, 3, 6, 3\)"):
        est.predict(np.zeros((2, 3, 6, 3)))
    with pytest.raises(DataError, match="real floating or integer"):
        est.predict([["a", "b", "c"]] * 6)
    with pytest.raises(DataError):
        est.step(0.0, p[:2])
    with pytest.raises(ConfigError):
        CableEffectEstimator.load(est.run_dir, on_insufficient="guess")


@pytest.mark.parametrize("run", ["plsr_run", "seq_run"])
def test_step_equals_batch_on_a_clean_sequence(run, request, episode):
    est = CableEffectEstimator.load(request.getfixturevalue(run))
    p, _ = _pv(est, episode)
    batch = est.predict(p)  # a batch without velocities is a time series at dt
    est.reset()
    streamed = np.array([est.step(k * est.dt, frame) for k, frame in enumerate(p)])
    np.testing.assert_allclose(streamed, batch, rtol=1e-9, atol=1e-9)


def test_step_with_missing_points_equals_batch(plsr_run, episode):
    est = CableEffectEstimator.load(plsr_run)
    p, _ = _pv(est, episode)
    holed = p.copy()
    holed[5:9, 3] = np.nan
    batch = est.predict(holed)
    est.reset()
    streamed = np.array([est.step(k * est.dt, frame) for k, frame in enumerate(holed)])
    np.testing.assert_allclose(streamed, batch, rtol=1e-9, atol=1e-9)


def test_stacked_history_run_reads_the_previous_frame(stack_run, episode):
    est = CableEffectEstimator.load(stack_run)
    assert est.history == 2 and est.representation == "efm_stack"
    p = episode["node_pos"][:, list(est.node_indices)]
    tw = episode["clamp_twist"]
    two = est.predict(p[:2], twist=tw[:2])[-1]
    est.reset()
    # The same current frame after a different previous one: another estimate.
    moved = est.predict(np.stack([p[1] + 0.01, p[1]]), twist=tw[:2])[-1]
    assert np.abs(two - moved).max() > 1e-6


def test_history_run_warns_once_when_frames_are_too_sparse(stack_run, plsr_run, episode):
    import warnings

    est = CableEffectEstimator.load(stack_run)
    p = episode["node_pos"][:, list(est.node_indices)]
    tw = episode["clamp_twist"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the training rate and a faster camera: silent
        for spacing in (est.dt, est.dt / 3):
            est.predict(p[:9], twist=tw[:9], times=np.arange(9) * spacing)
            est.reset()
            for k in range(9):
                est.step(k * spacing, p[k], twist=tw[k])
            est.reset()
    slow = 2 * est.dt  # a 10 Hz camera for a 20 Hz run: no frame near dt before
    with pytest.warns(RuntimeWarning, match="stacks 2 frames .* nearest frame lies") as rec:
        for k in range(6):
            est.step(k * slow, p[k], twist=tw[k])
    assert len(rec) == 1  # once per stream, not per frame
    with pytest.warns(RuntimeWarning, match="predict: this run stacks"):
        est.predict(p[:6], twist=tw[:6], times=np.arange(6) * slow)
    plain = CableEffectEstimator.load(plsr_run)  # no history: any rate, no warning
    pp = episode["node_pos"][:, list(plain.node_indices)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plain.predict(pp[:6], times=np.arange(6) * slow)


def test_history_model_uses_previous_frames(seq_run, episode):
    est = CableEffectEstimator.load(seq_run)
    assert est.history == 3 and est.representation == "efm_seq"
    p, _ = _pv(est, episode)
    assert est.predict(p[:3])[-1] != pytest.approx(est.predict(p[2]))


def test_decouple(est, episode):
    p, v = _pv(est, episode)
    measured = episode["wrench"] + np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    np.testing.assert_allclose(est.decouple(measured, p, v), measured - est.predict(p, v))
    np.testing.assert_allclose(
        est.decouple(measured[0], p[0], v[0]), measured[0] - est.predict(p[0], v[0])
    )
    with pytest.raises(DataError, match="match"):
        est.decouple(measured[:3], p, v)


def test_length_scaling(plsr_run, episode):
    base = CableEffectEstimator.load(plsr_run)
    p, v = _pv(base, episode)
    same = CableEffectEstimator.load(plsr_run, length=base.cable_length)
    np.testing.assert_array_equal(same.predict(p, v), base.predict(p, v))
    lam = 1.3
    longer = base.with_length(lam * base.cable_length)
    assert longer.length == pytest.approx(1.43) and base.length == pytest.approx(1.1)
    c = p[:, -1:, :]
    p1, v1 = c + lam * (p - c), v * lam**0.5  # the L0 pose scaled about the fixed clamp
    np.testing.assert_allclose(
        longer.predict(p1, v1), wrench_from_reference(base.predict(p, v), lam), atol=1e-9
    )
    with pytest.raises(ConfigError):
        base.with_length(-1.0)


def test_crafted_run_directory_cannot_execute_code(plsr_run, tmp_path):
    import shutil

    marker = tmp_path / "pwned"

    class Boom:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    run = tmp_path / "run"
    shutil.copytree(plsr_run, run)
    (run / "model.pkl").write_bytes(pickle.dumps(Boom()))
    (run / "model" / "model.pkl").write_bytes(pickle.dumps(Boom()))
    CableEffectEstimator.load(run)  # the pickles are never opened
    assert not marker.exists()
    (run / "model" / "weights.safetensors").write_bytes(pickle.dumps(Boom()))
    with pytest.raises(ConfigError):
        CableEffectEstimator.load(run)
    assert not marker.exists()
    cfg = json.loads((plsr_run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps(cfg).replace('"dt": 0.05', '"dt": NaN'))
    with pytest.raises(ConfigError, match="NaN"):
        CableEffectEstimator.load(run)
    (run / "config.json").write_text(json.dumps({**cfg, "node_indices": [3, 1]}))
    with pytest.raises(ConfigError, match="node_indices"):
        CableEffectEstimator.load(run)
    (run / "config.json").write_bytes(pickle.dumps(Boom()))
    with pytest.raises(ConfigError):
        CableEffectEstimator.load(run)
    assert not marker.exists()


# The fast path (docs/estimator.md): index-map encoding, preallocated buffers, IOBinding,
# no Eq. 4 work on complete frames. Each is compared with the plain computation it replaces.
def _reference_stream(est, frames):
    """step's result computed the slow way: filler, representation, model.predict."""
    from cablefx.representation import MissingPointFiller, get

    filler = MissingPointFiller(est.n_points, est.dt, tau=est.tau, arc=np.asarray(est._arc))
    rep, hist, out = get(est.representation), [], []
    for k, frame in enumerate(frames):
        hist.append(filler.update(frame, t=k * est.dt))
        window = ([hist[0]] * est.history + hist)[-est.history :]
        p, v = np.stack([h[0] for h in window]), np.stack([h[1] for h in window])
        if est.history == 1:
            p, v = p[0], v[0]
        X = rep.transform(p[None], v[None]).astype(np.float32)
        out.append(est.model.predict(X)[0])
    return np.array(out)


@pytest.mark.parametrize("run", ["plsr_run", "seq_run", "rcen_run"])
@pytest.mark.parametrize("holes", [False, True])
def test_fast_step_and_predict_match_the_reference(run, holes, request, episode):
    est = CableEffectEstimator.load(request.getfixturevalue(run))
    p, v = _pv(est, episode)
    if holes:
        p = p.copy()
        p[5:9, 3] = np.nan
        p[12, [1, 4]] = np.nan
    ref = _reference_stream(est, p)
    streamed = np.array([est.step(k * est.dt, frame) for k, frame in enumerate(p)])
    np.testing.assert_allclose(streamed, ref, rtol=1e-6, atol=1e-9)
    if est.history == 1 and not holes:
        from cablefx.representation import get

        rep = get(est.representation)
        for k in (0, 7, 20):
            # Batch 1 against batch 1: a network's float32 sums depend on the batch size.
            X = rep.transform(p[k : k + 1], v[k : k + 1]).astype(np.float32)
            np.testing.assert_allclose(
                est.predict(p[k], v[k]), est.model.predict(X)[0], rtol=1e-6, atol=1e-9
            )


@pytest.mark.parametrize("run", ["plsr_run", "seq_run", "rcen_run"])
def test_index_map_encoding_is_bit_identical_to_the_representation(run, request):
    from cablefx.representation import get

    est = CableEffectEstimator.load(request.getfixturevalue(run))
    assert est.runner.enc is not None
    shape = (4, est.history, est.n_points, 3) if est.history > 1 else (4, est.n_points, 3)
    p, v = np.random.default_rng(1).normal(size=(2, *shape))
    want = get(est.representation).transform(p, v).astype(np.float32)
    np.testing.assert_array_equal(est.runner.encode(p, v), want)
    est.runner.infer1(p[2:3], v[2:3])  # fills the preallocated batch-1 input
    np.testing.assert_array_equal(est.runner.enc.x1, want[2:3])


def test_onnx_fast_path_matches_session_run(rcen_run, episode, tmp_path):
    import shutil

    from cablefx.estimator.export import export_run_onnx

    run = tmp_path / "run"
    shutil.copytree(rcen_run, run)
    export_run_onnx(run)
    ort_est = CableEffectEstimator.load(run, onnx=True)
    torch_est = CableEffectEstimator.load(run)
    p, v = _pv(ort_est, episode)
    X = ort_est.runner.encode(p, v)
    ref = ort_est.runner.session.run(None, {"features": X})[0].astype(np.float64)
    single = np.array([ort_est.predict(p[k], v[k]) for k in range(len(p))])
    np.testing.assert_allclose(single, ref, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(ort_est.predict(p, v), ref, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(single, torch_est.predict(p, v), rtol=1e-4, atol=1e-4)
    streamed = np.array([ort_est.step(k * ort_est.dt, f) for k, f in enumerate(p)])
    torch_streamed = np.array([torch_est.step(k * torch_est.dt, f) for k, f in enumerate(p)])
    np.testing.assert_allclose(streamed, torch_streamed, rtol=1e-4, atol=1e-4)
    # Results are fresh arrays, not views of the reused output buffer.
    a = ort_est.predict(p[0], v[0])
    ort_est.predict(p[5], v[5])
    np.testing.assert_array_equal(a, single[0])


def test_fast_path_keeps_every_error(plsr_run, episode):
    est = CableEffectEstimator.load(plsr_run)
    p, _ = _pv(est, episode)
    first = est.step(0.0, p[0])
    # The same frame time again is "no new frame": the cached estimate (docs/estimator.md).
    np.testing.assert_array_equal(est.step(0.0, p[1]), first)
    with pytest.raises(DataError, match="before the previous"):
        est.step(-0.01, p[1])  # the clock must not go back on the all-measured path either
    bad = p[1].copy()
    bad[2, 0] = -np.inf
    with pytest.raises(DataError, match="infinite"):
        est.step(0.1, bad)
    with pytest.raises(DataError, match=r"m = 6, got shape \(6, 2\)"):
        est.step(0.1, p[1][:, :2])
    with pytest.raises(DataError, match="real floating or integer"):
        est.step(0.1, [["a", "b", "c"]] * 6)
    with pytest.raises(DataError, match="finite time"):
        est.step(float("nan"), p[1])
    assert np.all(np.isfinite(est.step(0.1, p[1].tolist())))  # lists are still accepted
    assert np.all(np.isfinite(est.step(0.15, p[2].astype(np.float32))))
    assert est.last_valid and est.last_valid_mask.tolist() == [True]

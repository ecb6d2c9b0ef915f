"""The experiment stages (Tables 1–3, Figs. 8, 9, timing) on a tiny fake data set.

Each stage runs through a real ``StageContext`` on the outputs of the real configure and train
stages, with a minimal budget, and must write a ``result.json`` with rows (and its figure).
"""

from __future__ import annotations

import importlib
import json

import pytest

from cablefx.experiments._stages import experiment_config
from cablefx.experiments.budget import ReproduceBudget

from .stage_fixtures import make_ctx, tiny_budget


@pytest.mark.parametrize("name", ["table1", "table2", "table3", "fig8", "fig9", "timing"])
def test_experiment_writes_result_with_rows(results, name):
    b = tiny_budget()
    config = experiment_config(name, b)
    if name == "timing":
        config["repeats"] = 5
    ctx = make_ctx(results, name, b, config)
    res = importlib.import_module(f"cablefx.experiments.{name}").run(ctx)
    on_disk = json.loads((ctx.out_dir / "result.json").read_text())
    assert on_disk["rows"] and on_disk["columns"] and res["experiment"] == name
    assert all(len(r) == len(on_disk["columns"]) for r in on_disk["rows"])
    assert on_disk["figures"] and all((ctx.out_dir / f).is_file() for f in on_disk["figures"])
    assert (ctx.out_dir / "table.md").is_file() and (ctx.out_dir / "table.csv").is_file()
    assert isinstance(on_disk["budget"], dict)
    cols = on_disk["columns"]
    if name in ("table1", "table2", "table3"):
        assert "test" in cols and "train" in cols
    if name == "table2":
        assert cols[0] == "noise" and [r[0] for r in on_disk["rows"]] == [0.0, 5.0]
        assert on_disk["rows"][0][1] is None and on_disk["rows"][1][1] > 0  # SNR
    if name == "table3":
        assert {r[1] for r in on_disk["rows"]} == {0.0, 2.0}
        assert "rcen_vs_plsr1_force_error_reduction_clean" in on_disk["metrics"]
    if name == "fig8":
        assert "error_ratio_force" in on_disk["metrics"]
    if name == "timing":
        assert "p50" in cols and on_disk["metrics"]["single_core_peak_gflops"] > 0
        rcen = next(r for r in on_disk["rows"] if r[0] == "rcen")
        assert rcen[cols.index("flops")] > 0


def test_count_flops_matches_hand_count():
    import numpy as np

    import cablefx.models as models
    from cablefx.experiments.latency import count_flops

    X = np.random.default_rng(0).standard_normal((64, 12))
    y = np.random.default_rng(1).standard_normal((64, 6))
    mlp = models.make("mlp", hidden=[8], max_epochs=1, progress=False, device="cpu")
    mlp.fit(X, y)
    assert count_flops(mlp, X[:1]) == 2 * (12 * 8 + 8 * 6)


def test_table1_can_take_the_headline_budget():
    from cablefx.config.errors import ConfigError
    from cablefx.experiments.budget import get_budget

    quick = get_budget("quick")
    cfg = experiment_config("table1", quick)
    assert quick.table1_headline_budget
    assert cfg["max_epochs"] == quick.headline_max_epochs
    assert cfg["max_samples"] == 0
    assert cfg["model_params"]["rcen"] == quick.run_params["rcen"]
    assert cfg["mirror"] is quick.headline_mirror is True  # as the headline it may reuse
    assert cfg["yaw_augment_deg"] == quick.headline_yaw_deg == 180.0
    # Table 2 keeps the cheaper sweep budget.
    t2 = experiment_config("table2", quick)
    assert t2["max_epochs"] == quick.sweep_max_epochs
    assert t2["max_samples"] == quick.sweep_max_samples
    plain = ReproduceBudget(preset="x", sweep_max_epochs=3)
    assert experiment_config("table1", plain)["max_epochs"] == 3
    with pytest.raises(ConfigError, match="table1_headline_budget"):
        ReproduceBudget(preset="x", table1_headline_budget="yes")


def _table1_ctx(results, name, **changes):
    b = tiny_budget().replace(table1_headline_budget=True)
    cfg = {**experiment_config("table1", b), "rows": [["efm", "configured"]], **changes}
    return make_ctx(results, name, b, cfg)


def test_table1_reuses_the_headline_run_with_the_same_predictions(results):
    """The EFM-configured row under the headline budget is the train stage's RCEN: reusing
    it gives the very predictions a fresh training gives (same code, data, seed, threads)."""
    import numpy as np

    from cablefx.experiments import _common as c
    from cablefx.experiments import table1

    reused = table1.run(_table1_ctx(results, "t1_reused"))
    assert reused["budget"]["trainings"] == {"efm configured": "train/rcen"}
    fresh = table1.run(_table1_ctx(results, "t1_fresh", reuse_run=None))
    assert fresh["budget"]["trainings"]["efm configured"].startswith("trained here")
    fit_col = table1.COLUMNS.index("fit_s")
    strip = [[v for i, v in enumerate(r) if i != fit_col] for r in reused["rows"]]
    assert strip == [[v for i, v in enumerate(r) if i != fit_col] for r in fresh["rows"]]
    assert reused["metrics"] == fresh["metrics"]
    # Per frame, bit for bit: the reused run's model and a new fit of the same row.
    ctx = _table1_ctx(results, "t1_direct")
    c.set_threads(ctx)
    ds = c.load_split(ctx.data_dir, 0.0, 0)
    nodes = c.node_indices(ctx)
    Xtr, ytr, _ = c.encode(ds, "train", nodes, "efm", 0.1, 0)
    Xv, yv, _ = c.encode(ds, "val", nodes, "efm")
    params = c.sweep_params(ctx, "rcen")
    run = table1._same_run(ctx, ds, "rcen", "efm", nodes, params, 0.1, len(ytr))
    assert run == results / "train" / "rcen"
    old = c.eval_run(run, (Xtr, ytr), (Xv, yv))["model"]
    new = c.fit_eval("rcen", params, (Xtr, ytr), (Xv, yv))["model"]
    assert np.array_equal(old.predict(Xv), new.predict(Xv))
    assert np.array_equal(old.predict(Xtr), new.predict(Xtr))


def test_table1_trains_itself_when_the_headline_run_differs(results):
    from cablefx.experiments import _common as c
    from cablefx.experiments import table1

    ctx = _table1_ctx(results, "t1_differs")
    ds = c.load_split(ctx.data_dir, 0.0, 0)
    nodes = c.node_indices(ctx)
    params = {**c.sweep_params(ctx, "rcen"), "patience": 7}
    why = table1._same_run(ctx, ds, "rcen", "efm", nodes, params, 0.1, 10**6)
    assert isinstance(why, str)
    assert "model_params" in why and "n_train_samples" in why
    assert "augment" in table1._same_run(ctx, ds, "rcen", "efm", nodes, params, 0.5, 1)
    why = table1._same_run(ctx, ds, "rcen", "efm", nodes, c.sweep_params(ctx, "rcen"), 0.1,
                           10**6, yaw_deg=30.0)  # fmt: skip
    assert "yaw_augment_deg" in why
    # The flat rows never match a train-stage run (their layout is Table 1's own).
    assert isinstance(table1._same_run(ctx, ds, "rcen", "rf", nodes, params, 0.1, 1), str)


def test_table1_rows_train_with_the_yaw_augmentation(results):
    """A yaw row does not reuse a run trained without it, and its rows (the flat OF/RF maps
    too) train with the per-batch rotations."""
    from cablefx.experiments import table1

    rows = [["rf", "configured"], ["efm", "configured"]]
    ctx = _table1_ctx(results, "t1_yaw", yaw_augment_deg=30.0, rows=rows)
    res = table1.run(ctx)
    assert "yaw_augment_deg" in res["budget"]["trainings"]["efm configured"]
    assert "±30°" in res["budget"]["augmentation"]
    plain = table1.run(_table1_ctx(results, "t1_plain", rows=[["rf", "configured"]]))
    assert plain["rows"][0][3] != res["rows"][0][3]  # the augmentation changed the RF row's fit


def test_table1_rows_take_the_tool_axis_and_reuse_a_run_trained_with_it(results, tmp_path):
    """With ``tool_axis`` every row gets the clamp-axis point (one more point, here in a helix
    cell that was padding), encoded as ``train(..., tool_axis=True)`` encodes it, and a run
    trained without the axis is not reused."""
    import numpy as np

    from cablefx.estimator.features import build_run_xy
    from cablefx.estimator.training import train
    from cablefx.experiments import _common as c
    from cablefx.experiments import table1

    ctx = _table1_ctx(results, "t1_axis", tool_axis=True)
    ds = c.load_split(ctx.data_dir, 0.0, 0)
    nodes = c.node_indices(ctx)
    Xv, yv, _ = c.encode(ds, "val", nodes, "efm", tool_axis=True)
    plain, _, _ = c.encode(ds, "val", nodes, "efm")
    assert Xv.shape == plain.shape and not np.array_equal(Xv, plain)
    run = train(ctx.data_dir, tmp_path / "axis_run", model="rcen", representation="efm",
                m=len(nodes), nodes=nodes, tool_axis=True,
                threads=1, **c.sweep_params(ctx, "rcen"))  # fmt: skip
    cfg = json.loads((run / "config.json").read_text())
    X_run, y_run, _ = build_run_xy(cfg, ds.val)
    assert np.array_equal(X_run, Xv) and np.array_equal(y_run, yv)
    res = table1.run(ctx)
    assert res["budget"]["tool_axis"] is True
    assert "tool_axis" in res["budget"]["trainings"]["efm configured"]  # train/rcen has none


def test_encode_with_the_clean_episodes_given_equals_its_own_reload(results):
    """Table 2 loads the clean data once for every level's augmentation: the same arrays."""
    import numpy as np

    from cablefx.experiments import _common as c

    ctx = make_ctx(results, "t2_clean", tiny_budget(), {})
    nodes = c.node_indices(ctx)
    clean = c.load_split(ctx.data_dir, 0.0, 0)
    noisy = c.load_split(ctx.data_dir, 5.0, 0)
    Xa, ya, _ = c.encode(noisy, "train", nodes, "efm", 0.1, 0, clean=clean.train)
    Xb, yb, _ = c.encode(noisy, "train", nodes, "efm", 0.1, 0)
    assert len(ya) > len(noisy.frames("train", ["wrench"])["wrench"])  # augmented
    assert np.array_equal(Xa, Xb) and np.array_equal(ya, yb)


def _control_ctx(results, name, noise_mm):
    b = tiny_budget()
    ctx = make_ctx(results, name, b, {"run": "rcen", "noise_mm": noise_mm})
    ctx.inputs["train_noisy"] = results / "train_noisy"
    return ctx


@pytest.fixture(scope="module")
def noisy_done(results):
    from cablefx.experiments import train_noisy

    b = tiny_budget()
    res = train_noisy.run(make_ctx(results, "train_noisy", b, experiment_config("train_noisy", b)))
    return results, res


def test_train_noisy_trains_every_run_at_table3s_noise(noisy_done):
    results, res = noisy_done
    b = tiny_budget()
    assert res["experiment"] == "train_noisy" and len(res["rows"]) == len(b.runs)
    for name in b.runs:
        run = results / "train_noisy" / "runs" / f"{name}_sigma{b.noisy_mm:g}mm"
        cfg = json.loads((run / "config.json").read_text())
        assert cfg["noise_mm"] == b.noisy_mm, name
        assert res["metrics"][f"{name}_mean_force_error"] > 0


def test_train_noisy_needs_no_clean_run_and_table3_control_wait_for_it():
    from cablefx.experiments._stages import default_stages

    deps = {s.name: s.deps for s in default_stages(tiny_budget())}
    assert deps["train_noisy"] == ("simulate", "configure")  # beside train, not after it
    assert "train_noisy" in deps["table3"] and "train_noisy" in deps["control"]


def test_train_noisy_refuses_a_noise_that_is_none(results):
    from cablefx.experiments import train_noisy

    b = tiny_budget()
    config = {**experiment_config("train_noisy", b), "noisy_mm": 0.0}
    with pytest.raises(ValueError, match="noisy_mm must be > 0"):
        train_noisy.run(make_ctx(results, "train_noisy_bad", b, config))


def test_table3_reads_the_noisy_half_from_train_noisy(noisy_done):
    from cablefx.experiments import table3

    results, noisy = noisy_done
    b = tiny_budget()
    ctx = make_ctx(results, "table3_reuse", b, experiment_config("table3", b))
    ctx.inputs["train_noisy"] = results / "train_noisy"
    res = table3.run(ctx)
    assert not (ctx.out_dir / "runs").exists()  # nothing trained here
    cols = res["columns"]
    rows = {(r[0], r[1]): r for r in res["rows"]}
    rcen = rows[("RCEN", b.noisy_mm)]
    assert rcen[cols.index("source")] == f"train_noisy/runs/rcen_sigma{b.noisy_mm:g}mm"
    assert rows[("RCEN", 0.0)][cols.index("source")] == "train/rcen"
    want = noisy["metrics"]["rcen_mean_force_error"]
    assert res["metrics"]["rcen_noisy_mean_force_error"] == want


def test_control_reuses_table3s_noisy_headline_which_is_its_own_training(noisy_done):
    """At Table 3's σ the control benchmark's cable model is Table 3's noisy RCEN, and that
    run is the very one the control stage would train: the same predictions, bit for bit."""
    import numpy as np

    from cablefx.estimator import CableEffectEstimator
    from cablefx.experiments._stages import _control_run, _train

    results, _ = noisy_done
    ctx = _control_ctx(results, "control_reuse", 2.0)
    run, source = _control_run(ctx)
    assert run == results / "train_noisy" / "runs" / "rcen_sigma2mm"
    assert source.startswith("train_noisy/runs/rcen_sigma2mm")
    fresh, _ = _train(
        ctx, "rcen", ctx.out_dir / "fresh", model="rcen", representation="efm", m=6,
        noise_mm=2.0, headline=True, feature_config=ctx.inputs["configure"] / "feature_config.json",
    )  # fmt: skip
    shape = json.loads((run / "config.json").read_text())["input_shape"]
    x = np.random.default_rng(0).normal(size=(5, *shape)).astype(np.float32)
    a, b = (CableEffectEstimator.load(r).model.predict(x) for r in (run, fresh))
    assert np.array_equal(a, b)


def test_control_trains_its_own_model_at_another_noise(noisy_done):
    from cablefx.experiments._stages import _control_run

    table3_done, _ = noisy_done
    ctx = _control_ctx(table3_done, "control_own", 5.0)
    run, source = _control_run(ctx)
    assert run == ctx.out_dir / "rcen_5mm" and (run / "config.json").is_file()
    assert source.startswith("control/rcen_5mm")
    ctx2 = _control_ctx(table3_done, "control_clean", 0.0)
    assert _control_run(ctx2) == (table3_done / "train" / "rcen", "train/rcen")

"""Stages side by side: two at a time in processes of their own, lone stages alone."""

from __future__ import annotations

import io
import json
import os

import pytest

from cablefx.experiments._schedule import critical_path_order, makespan, pick_next
from cablefx.experiments.budget import ReproduceBudget
from cablefx.experiments.pipeline import Pipeline, stage_slots

from .parallel_standins import record, stages

BUDGET = ReproduceBudget(preset="test", n_episodes=2, episode_duration=1.0)


def ran(root, name):
    return json.loads((root / name / "ran.json").read_text())


def test_independent_stages_run_side_by_side_with_one_worker_each(tmp_path):
    out = io.StringIO()
    recs = Pipeline(stages(), tmp_path, BUDGET, workers=2, stream=out).run()
    assert {r["status"] for r in recs.values()} == {"done"}
    a, b = ran(tmp_path, "a"), ran(tmp_path, "b")
    assert a["pid"] != b["pid"] and os.getpid() not in (a["pid"], b["pid"])
    assert a["t0"] < b["t1"] and b["t0"] < a["t1"]  # they overlapped
    assert a["workers"] == b["workers"] == 1
    # Alone: in this process, with every worker; the only stage that can run: in this
    # process too, but with its share, as beside another (its numbers never depend on that).
    for name in ("simulate", "timing"):
        assert ran(tmp_path, name)["pid"] == os.getpid() and ran(tmp_path, name)["workers"] == 2
    assert ran(tmp_path, "configure")["pid"] == os.getpid()
    assert ran(tmp_path, "configure")["workers"] == 1
    timing = ran(tmp_path, "timing")
    assert all(timing["t0"] >= ran(tmp_path, n)["t1"] for n in ("a", "b", "c"))
    assert ran(tmp_path, "c")["t0"] >= max(a["t1"], b["t1"])
    rec = json.loads((tmp_path / "c" / "stage.json").read_text())
    assert rec["status"] == "done" and rec["workers"] == 1
    assert json.loads((tmp_path / "timing" / "stage.json").read_text())["workers"] == 2
    text = out.getvalue()
    assert "[3/6] a" in text and "[4/6] b" in text and "[6/6] timing: done" in text
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]
    again = Pipeline(stages(), tmp_path, BUDGET, workers=2, stream=None).run()
    assert {r["status"] for r in again.values()} == {"reused"}


def test_one_worker_runs_everything_in_turn_in_this_process(tmp_path):
    assert stage_slots(1) == 1 and stage_slots(2) == 2 and stage_slots(16) == 2
    Pipeline(stages(sleep=0.0), tmp_path, BUDGET, workers=1, stream=None).run()
    assert {ran(tmp_path, n)["pid"] for n in ("a", "b", "c")} == {os.getpid()}
    assert ran(tmp_path, "b")["t0"] >= ran(tmp_path, "a")["t1"]


@pytest.mark.parametrize("kind, reason", [("broken", "RuntimeError: a broke"),
                                          ("dies", "exit code 3")])  # fmt: skip
def test_a_failing_side_stage_is_reported_and_the_other_finishes(tmp_path, capsys, kind, reason):
    recs = Pipeline(stages({"a": kind}), tmp_path, BUDGET, workers=2, stream=None).run()
    assert recs["a"]["status"] == "failed" and reason in recs["a"]["reason"]
    assert recs["b"]["status"] == "done" and recs["c"]["status"] == "blocked"
    assert recs["timing"]["status"] == "done"
    assert not (tmp_path / "a").exists() and not (tmp_path / "c").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]
    assert "stage a failed" in capsys.readouterr().err
    # fixed: the next run redoes only what is missing
    recs = Pipeline(stages(), tmp_path, BUDGET, workers=2, stream=None).run()
    assert {n for n, r in recs.items() if r["status"] == "done"} == {"a", "c"}


def test_ctrl_c_in_a_side_stage_keeps_the_finished_ones(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        Pipeline(stages({"b": "interrupted"}), tmp_path, BUDGET, workers=2, stream=None).run()
    assert json.loads((tmp_path / "pipeline.json").read_text())["interrupted"] is True
    assert json.loads((tmp_path / "configure" / "stage.json").read_text())["status"] == "done"
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]
    recs = Pipeline(stages(), tmp_path, BUDGET, workers=2, stream=None).run()
    assert recs["configure"]["status"] == "reused" and recs["b"]["status"] == "done"


def test_pick_next_and_makespan_follow_one_rule():
    deps = {"t": ("s",), "x": ("s",), "y": ("t",), "z": ("t",), "lone": ("s",)}
    alone = {"lone"}
    # Two ready stages: the first goes to a process of its own ...
    assert pick_next(["t", "x", "y", "lone"], [], deps, alone, 2) == ("t", False)
    assert pick_next(["x", "y", "lone"], ["t"], deps, alone, 2) == ("x", False)
    assert pick_next(["y", "lone"], ["t", "x"], deps, alone, 2) is None  # slots full
    # ... a lone stage waits for an empty machine, the only ready stage runs here.
    assert pick_next(["y", "lone"], ["x"], deps, alone, 2) == ("y", False)  # t done
    assert pick_next(["lone"], ["x"], deps, alone, 2) is None
    assert pick_next(["lone"], [], deps, alone, 2) == ("lone", True)
    assert pick_next(["y"], [], deps, alone, 2) == ("y", True)
    secs = {"t": 10.0, "x": 4.0, "y": 3.0, "z": 3.0, "lone": 2.0}
    # t ‖ x; y ‖ z after t; lone after all: 10 + 3 + 2
    assert makespan(secs, ["t", "x", "y", "z", "lone"], deps, alone, 2) == 15.0
    assert makespan(secs, ["t", "x", "y", "z", "lone"], deps, alone, 1) == sum(secs.values())
    assert makespan(secs, ["y", "z"], deps, alone, 2, {"t": 1.0}) == 4.0


def test_time_left_before_the_first_run_is_the_schedule_not_the_sum():
    from cablefx.experiments._progress import StatusLine
    from cablefx.experiments._stages import default_stages
    from cablefx.experiments.budget import get_budget

    b = get_budget("quick")
    st = default_stages(b)
    pipe = Pipeline(st, "/nonexistent", b, workers=2, stream=None)
    plan = [(s.name, b.estimate(s.name)) for s in st]
    deps = {s.name: s.deps for s in st}
    line = StatusLine(None, plan, deps=deps, alone=pipe.alone(), slots=2)
    total = sum(e for _, e in plan)
    assert line.eta() == makespan(dict(plan), [n for n, _ in plan], deps, pipe.alone(), 2)
    assert 0.5 * total < line.eta() < 0.8 * total  # two at a time, but not all of them
    assert pipe.alone() == {"simulate", "timing"}
    assert StatusLine(None, plan).eta() == pytest.approx(total)  # one at a time: the sum


def test_a_forced_stage_is_estimated_at_its_last_time_not_at_zero(tmp_path):
    Pipeline(stages(sleep=0.0), tmp_path, BUDGET, workers=1, stream=None).run()
    pipe = Pipeline(stages(sleep=0.0), tmp_path, BUDGET, workers=1, stream=None)
    wall = json.loads((tmp_path / "a" / "stage.json").read_text())["wall_seconds"]
    assert pipe._estimate("a") == 0.0  # reused
    assert pipe._estimate("a", forced=True) == wall


def test_the_longest_chain_starts_first():
    # x, y, z: 4 s each; w (8 s) -> v (8 s). Declared order: 20 s on 2 slots, w first: 16 s.
    deps = {"x": ("s",), "y": ("s",), "z": ("s",), "w": ("s",), "v": ("w",)}
    secs = {"s": 1.0, "x": 4.0, "y": 4.0, "z": 4.0, "w": 8.0, "v": 8.0}
    declared = ["s", "x", "y", "z", "w", "v"]
    order = critical_path_order(declared, secs, deps)
    assert order == ["s", "w", "v", "x", "y", "z"]
    assert makespan(secs, declared, deps, set(), 2) == 21.0
    assert makespan(secs, order, deps, set(), 2) == 17.0
    # ties and zero-second stages keep the declared, topological order
    zero = {n: 0.0 for n in declared}
    assert critical_path_order(declared, zero, deps) == declared
    assert critical_path_order(declared, {}, deps) == declared


def test_the_quick_schedule_in_critical_path_order_is_no_longer_and_topological():
    from cablefx.experiments._stages import default_stages
    from cablefx.experiments.budget import get_budget

    b = get_budget("quick")
    st = default_stages(b)
    declared = [s.name for s in st]
    deps = {s.name: s.deps for s in st}
    secs = {n: b.estimate(n) for n in declared}
    alone = Pipeline(st, "/nonexistent", b, workers=2, stream=None).alone()
    order = critical_path_order(declared, secs, deps)
    assert sorted(order) == sorted(declared)
    assert all(order.index(d) < order.index(n) for n in order for d in deps[n])
    assert makespan(secs, order, deps, alone, 2) <= makespan(secs, declared, deps, alone, 2)
    # train_noisy -> control is as long a chain as train's: both start before the tables
    assert {order[2], order[3]} == {"train", "train_noisy"}
    assert order.index("train_noisy") < order.index("table1")


def test_the_pipeline_starts_the_longest_chain_first(tmp_path):
    """table1 and table2 are declared first, but table3 -> control is the longest chain."""
    from cablefx.experiments.pipeline import Stage

    budget = ReproduceBudget(
        preset="test", estimates={"table1": 1.0, "table2": 1.0, "table3": 50.0, "control": 50.0}
    )

    def st(name, deps):
        return Stage(name, deps, {"sleep": 0.0}, record)

    graph = [st("configure", ()), st("table1", ("configure",)), st("table2", ("configure",)),
             st("table3", ("configure",)), st("control", ("table3",))]  # fmt: skip
    out = io.StringIO()
    recs = Pipeline(graph, tmp_path, budget, workers=2, stream=out).run()
    assert list(recs) == ["configure", "table1", "table2", "table3", "control"]  # as declared
    # the order the pipeline started them in (its start lines; the children's own clocks race)
    text = out.getvalue()
    assert "[2/5] table3" in text
    assert text.index("table3") < text.index("table1") < text.index("table2")

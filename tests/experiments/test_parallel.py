"""Stages side by side: two at a time in processes of their own, lone stages alone."""

from __future__ import annotations

import io
import json
import os

import pytest

from cablefx.experiments._schedule import makespan, pick_next
from cablefx.experiments.budget import ReproduceBudget
from cablefx.experiments.pipeline import Pipeline, stage_slots

from .parallel_standins import stages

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
    assert pipe.alone() == {"simulate", "train", "timing"}
    assert StatusLine(None, plan).eta() == pytest.approx(total)  # one at a time: the sum


def test_a_forced_stage_is_estimated_at_its_last_time_not_at_zero(tmp_path):
    Pipeline(stages(sleep=0.0), tmp_path, BUDGET, workers=1, stream=None).run()
    pipe = Pipeline(stages(sleep=0.0), tmp_path, BUDGET, workers=1, stream=None)
    wall = json.loads((tmp_path / "a" / "stage.json").read_text())["wall_seconds"]
    assert pipe._estimate("a") == 0.0  # reused
    assert pipe._estimate("a", forced=True) == wall

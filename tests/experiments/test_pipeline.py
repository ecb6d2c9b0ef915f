"""The reproduce pipeline with stand-in stages: caching, --force, --only, failures, Ctrl-C."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parents[1] / "report"))
from standins import Calls, budget, standin_stages  # noqa: E402

from cablefx.config.errors import ConfigError  # noqa: E402
from cablefx.experiments.budget import (  # noqa: E402
    PRESETS,
    PROBE_REFERENCE_S,
    ReproduceBudget,
    get_budget,
)
from cablefx.experiments.host_speed import HostSpeed  # noqa: E402
from cablefx.experiments.pipeline import Pipeline, Stage  # noqa: E402

ALL = ["simulate", "configure", "train", "table1", "table3"]  # the stand-ins that run


def run(root: Path, calls: Calls, config=None, **kw):
    # the speed probe is tests/experiments/test_host_speed.py's; here it would cost ~0.6 s a run
    speed = HostSpeed(PROBE_REFERENCE_S)
    pipe = Pipeline(standin_stages(calls, config), root, budget(), stream=None, speed=speed)
    return pipe.run(**kw)


DEPS = {s.name: s.deps for s in standin_stages(Calls())}


def assert_ran(calls: Calls, expected: list[str]) -> None:
    """These stages ran, each once and after what it depends on.

    Independent stages (table1 beside train -> table3) run in critical-path order, which
    a rerun takes from the last run's measured wall times: their order is not fixed.
    """
    assert sorted(calls.names) == sorted(expected)
    for i, name in enumerate(calls.names):
        late = [d for d in DEPS[name] if d in calls.names[i:]]
        assert not late, f"{name} ran before its dependencies {late}: {calls.names}"


def stage_json(root: Path, name: str) -> dict:
    return json.loads((root / name / "stage.json").read_text())


def test_first_run_then_everything_reused(tmp_path):
    calls = Calls()
    recs = run(tmp_path, calls)
    assert calls.names == ALL
    assert {n: r["status"] for n, r in recs.items()} == {
        **dict.fromkeys(ALL, "done"),
        "control": "unavailable",
        "report": "done",
    }
    rec = stage_json(tmp_path, "table1")
    for key in ("config", "hash", "versions", "seed", "wall_seconds", "status", "outputs_hash"):
        assert key in rec
    assert rec["versions"]["numpy"] and rec["versions"]["cablefx"]
    assert (tmp_path / "report.html").is_file() and (tmp_path / "report.md").is_file()
    assert json.loads((tmp_path / "budget.json").read_text())["preset"] == "test"
    first_report = stage_json(tmp_path, "report")["hash"]

    calls2 = Calls()
    recs2 = run(tmp_path, calls2)
    assert calls2.names == []
    assert all(recs2[n]["status"] == "reused" for n in [*ALL, "report"])
    assert stage_json(tmp_path, "report")["hash"] == first_report
    assert not list(tmp_path.glob(".tmp-*"))


def test_config_change_reruns_stage_and_dependents_only(tmp_path):
    run(tmp_path, Calls())
    calls = Calls()
    recs = run(tmp_path, calls, config={"train": {"v": 2}})
    assert calls.names == ["train", "table3"]
    assert recs["table1"]["status"] == "reused" and recs["report"]["status"] == "done"
    assert json.loads((tmp_path / "train" / "out.txt").read_text()) == {"v": 2}


def test_force_redoes_the_step_and_its_dependents(tmp_path):
    run(tmp_path, Calls())
    calls = Calls()
    run(tmp_path, calls, force=["configure"])
    assert_ran(calls, ["configure", "train", "table1", "table3"])
    calls = Calls()
    run(tmp_path, calls, force=["table1"])
    assert calls.names == ["table1"]


def test_missing_output_file_reruns(tmp_path):
    run(tmp_path, Calls())
    (tmp_path / "table1" / "figure.png").unlink()
    calls = Calls()
    run(tmp_path, calls)
    assert calls.names == ["table1"]


def test_only_and_targets(tmp_path):
    calls = Calls()
    with pytest.raises(ConfigError, match="not done"):
        run(tmp_path, calls, only=["table3"])
    run(tmp_path, calls, targets=["table1"])
    assert calls.names == ["simulate", "configure", "table1"]
    assert not (tmp_path / "train").exists() and not (tmp_path / "report").exists()
    calls = Calls()
    run(tmp_path, calls, only=["table1"], force=["table1"])
    assert calls.names == ["table1"]
    with pytest.raises(ConfigError, match="unknown stage"):
        run(tmp_path, calls, force=["nope"])


def test_failing_stage_leaves_earlier_stages_and_no_partial_folder(tmp_path):
    calls = Calls()
    calls.fail = {"train"}
    recs = run(tmp_path, calls)
    assert recs["train"]["status"] == "failed" and "train broke" in recs["train"]["reason"]
    assert recs["table3"]["status"] == "blocked" and recs["table1"]["status"] == "done"
    assert not (tmp_path / "train").exists() and not (tmp_path / "table3").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]
    for name in ("simulate", "configure"):
        assert stage_json(tmp_path, name)["status"] == "done"
    report = (tmp_path / "report.md").read_text()
    assert "failed" in report and "blocked" in report
    # fixed: the next run redoes only what is missing
    calls = Calls()
    run(tmp_path, calls)
    assert calls.names == ["train", "table3"]


def test_interrupt_keeps_finished_stages(tmp_path):
    calls = Calls()

    def interrupt(ctx):
        (ctx.out_dir / "half.txt").write_text("x")
        raise KeyboardInterrupt

    stages = standin_stages(calls)
    stages[2] = Stage("train", ("simulate", "configure"), {"v": 1}, interrupt)
    with pytest.raises(KeyboardInterrupt):
        Pipeline(stages, tmp_path, budget(), stream=None).run()
    assert calls.names == ["simulate", "configure"]
    assert stage_json(tmp_path, "configure")["status"] == "done"
    assert not (tmp_path / "train").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".tmp")]
    assert json.loads((tmp_path / "pipeline.json").read_text())["interrupted"] is True
    calls = Calls()
    run(tmp_path, calls)
    assert_ran(calls, ["train", "table1", "table3"])


def test_resumable_stage_keeps_its_partial_folder(tmp_path):
    seen = []

    def sim(ctx):
        seen.append(sorted(p.name for p in ctx.out_dir.iterdir()))
        (ctx.out_dir / "episode0").write_text("done")
        if len(seen) == 1:
            raise KeyboardInterrupt

    stages = [Stage("simulate", (), {}, sim, resumable=True)]
    with pytest.raises(KeyboardInterrupt):
        Pipeline(stages, tmp_path, budget(), stream=None).run()
    assert not (tmp_path / "simulate").exists()
    Pipeline(stages, tmp_path, budget(), stream=None).run()
    assert "episode0" in seen[1]  # resumed into what the interrupted run left
    assert (tmp_path / "simulate" / "episode0").is_file()
    assert not (tmp_path / ".partial-simulate").exists()


def test_unavailable_stage_is_reported_never_as_a_result(tmp_path):
    run(tmp_path, Calls())
    rec = stage_json(tmp_path, "control")
    assert rec["status"] == "unavailable" and "not_delivered_yet" in rec["reason"]
    assert sorted(p.name for p in (tmp_path / "control").iterdir()) == ["stage.json"]
    md = (tmp_path / "report.md").read_text()
    section = md.split("## Fig. 11")[1].split("\n## ")[0]
    assert "unavailable" in section and "No result" in section
    assert "| " not in section.split("**Paper")[0]  # no table of ours


def test_progress_line_says_stage_and_time_left(tmp_path):
    import io

    out = io.StringIO()
    Pipeline(standin_stages(Calls()), tmp_path, budget(), stream=out).run()
    text = out.getvalue()
    assert "[1/7] simulate" in text and "left ~" in text and "[7/7] report: done" in text


def test_budget_validation_and_json_roundtrip(tmp_path):
    for b in PRESETS.values():
        assert ReproduceBudget.from_dict(b.to_dict()) == b
    assert get_budget("quick").headline_max_epochs > get_budget("quick").sweep_max_epochs
    with pytest.raises(ConfigError):
        get_budget("huge")
    with pytest.raises(ConfigError, match="sweep_max_epochs"):
        ReproduceBudget(preset="x", sweep_max_epochs=0)
    with pytest.raises(ConfigError, match="rcen"):
        ReproduceBudget(preset="x", runs={"mlp": ("mlp", "rf", 10)})
    with pytest.raises(ConfigError, match="unknown budget"):
        ReproduceBudget.from_dict({"preset": "x", "epochs": 3})
    assert ReproduceBudget(preset="x").gripper_velocity == "twist"
    with pytest.raises(ConfigError, match="gripper_velocity"):
        ReproduceBudget(preset="x", gripper_velocity="simulator")


def test_default_graph_is_well_formed():
    from cablefx.experiments._stages import default_stages
    from cablefx.experiments.budget import STAGE_ORDER
    from cablefx.report.stage import report_stage

    assert "report" not in [s.name for s in default_stages(get_budget("quick"))]
    stages = default_stages(get_budget("quick"), (report_stage,))
    assert [s.name for s in stages] == list(STAGE_ORDER)
    pipe = Pipeline(stages, "/nonexistent", get_budget("quick"), stream=None)
    assert pipe.descendants(["train"]) >= {"table3", "fig8", "control", "report"}
    # Table 1 reads the train stage only to reuse its headline run (the headline budget).
    assert "train" in pipe.ancestors(["table1"]) and "train" not in pipe.ancestors(["table2"])
    plain = default_stages(ReproduceBudget(preset="x"))
    assert next(s for s in plain if s.name == "table1").deps == ("simulate", "configure")
    json.dumps([s.config for s in stages])  # configs are JSON (they are hashed)

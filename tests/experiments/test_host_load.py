"""The load guard of ``cablefx reproduce``: torch threads and the time-left estimate on a
machine that other processes keep busy (experiments._schedule.HostLoad)."""

from __future__ import annotations

import dataclasses
import importlib
import io
import json
import subprocess
import sys
import time

import pytest

from cablefx.experiments import _schedule
from cablefx.experiments._parallel import PRELOAD, preload_torch
from cablefx.experiments._schedule import HostLoad, available_cores
from cablefx.experiments.budget import PROBE_REFERENCE_S, ReproduceBudget
from cablefx.experiments.host_speed import HostSpeed
from cablefx.experiments.pipeline import Pipeline

from .parallel_standins import stages

BUDGET = ReproduceBudget(preset="test", n_episodes=2, episode_duration=1.0)
REFERENCE = HostSpeed(PROBE_REFERENCE_S)  # the estimates' own host: factor 1


@pytest.mark.parametrize(
    "cores, busy, share, slots, want",
    [
        (2, 0.0, 2, 1, 2),  # quiet: a lone stage keeps both cores
        (2, 0.7, 2, 1, 2),  # a core < 75 % busy is not taken
        (2, 1.0, 2, 1, 1),  # one busy process: the lone stage gets the free core
        (2, 2.0, 2, 1, 1),  # never below 1
        (2, 1.0, 1, 2, 1),  # side by side on 2 cores: 1 thread whatever the load
        (16, 4.0, 8, 2, 6),  # 12 free cores between 2 stages
        (16, 0.0, 8, 2, 8),  # never above the share
    ],
)
def test_threads_are_the_share_cut_to_the_free_cores(cores, busy, share, slots, want):
    assert HostLoad(cores, busy).threads(share, slots) == want


def test_slowdown_is_the_fair_share_of_the_cores():
    assert HostLoad(2, 0.0).slowdown() == 1.0
    assert HostLoad(2, 1.0).slowdown() == pytest.approx(1.5)
    assert HostLoad(4, 2.0).slowdown() == pytest.approx(1.5)


def test_measure_sees_a_busy_process_at_once():
    hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        time.sleep(0.3)
        load = HostLoad.measure(window=0.5)
    finally:
        hog.kill()
        hog.wait()
    assert load.cores == available_cores()
    assert 0.6 <= load.busy <= load.cores  # the hog alone keeps most of a core busy


def test_measure_falls_back_to_the_load_average(monkeypatch):
    monkeypatch.setattr(_schedule, "_busy_cores", lambda window: None)
    monkeypatch.setattr(_schedule.os, "getloadavg", lambda: (1.5, 0.0, 0.0))
    assert HostLoad.measure().busy == pytest.approx(min(1.5, available_cores()))
    monkeypatch.setattr(_schedule.os, "getloadavg", lambda: (99.0, 0.0, 0.0))
    assert HostLoad.measure().busy == available_cores()  # capped at the cores


def _pipe(tmp_path, load, workers=None):
    st = stages(sleep=0.0)
    st[-1] = dataclasses.replace(st[-1], pool=True)  # "timing" stands in for a pool stage
    return Pipeline(st, tmp_path, BUDGET, workers=workers, stream=None, slots=2, load=load)


def test_a_loaded_host_cuts_the_lone_torch_stage_not_the_pool(tmp_path, monkeypatch):
    monkeypatch.setattr(_schedule.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)
    pipe = _pipe(tmp_path, HostLoad(2, 1.0))
    by = pipe.stages
    assert pipe.stage_workers(by["simulate"]) == 1  # a lone torch stage: the free core
    assert pipe.stage_workers(by["a"]) == 1  # side by side: its share, 1
    assert pipe.stage_workers(by["timing"]) is None  # a pool: every core, as before
    quiet = _pipe(tmp_path, HostLoad(2, 0.0))
    assert quiet.stage_workers(by["simulate"]) == 2
    # --workers given: taken as it is, whatever the load
    assert _pipe(tmp_path, HostLoad(2, 2.0), workers=2).stage_workers(by["simulate"]) == 2


def test_the_run_records_the_load_and_scales_its_estimate(tmp_path):
    out = io.StringIO()
    pipe = Pipeline(stages(sleep=0.0), tmp_path, BUDGET, workers=2, stream=out,
                    load=HostLoad(2, 1.0), speed=REFERENCE)  # fmt: skip
    pipe.run()
    host = json.loads((tmp_path / "pipeline.json").read_text())["host"]
    assert host == {"cores": 2, "busy_cores": 1.0, "slots": 2, "slowdown": 1.5,
                    "probe_s": PROBE_REFERENCE_S, "speed_factor": 1.0}  # fmt: skip
    rec = json.loads((tmp_path / "simulate" / "stage.json").read_text())
    assert rec["workers"] == 2  # --workers 2: not cut


def test_the_time_left_shown_first_is_the_schedule_times_the_slowdown(tmp_path):
    from cablefx.experiments._schedule import makespan

    st = stages(sleep=0.0)
    deps = {s.name: s.deps for s in st}
    est = {s.name: BUDGET.estimate(s.name) for s in st}  # 60 s each: the test preset has none
    for busy, factor in ((0.0, 1.0), (1.0, 1.5)):
        out = io.StringIO()
        pipe = Pipeline(st, tmp_path / str(busy), BUDGET, workers=2, stream=out,
                        load=HostLoad(2, busy), speed=REFERENCE)  # fmt: skip
        pipe.run()
        first = next(line for line in out.getvalue().splitlines() if "left ~" in line)
        want = makespan(est, list(est), deps, pipe.alone(), 2) * factor
        m, s = first.split("left ~")[1].split()[0].split(":")
        assert int(m) * 60 + int(s) == pytest.approx(want, abs=1.0)


@pytest.mark.parametrize("name", PRELOAD[1:])
def test_every_preloaded_module_exists(name):
    # the forkserver skips a module it cannot import without a word: a typo would only
    # cost time, so it is checked here
    assert importlib.import_module(name)


def test_preload_is_asked_for_under_forkserver_only():
    from cablefx.data.executors import mp_context

    assert preload_torch() is (mp_context().get_start_method() == "forkserver")

"""The host-speed probe that scales the reproduce's time-left estimates
(experiments.host_speed)."""

from __future__ import annotations

import io
import json
import math

import pytest
import torch

from cablefx.experiments import host_speed
from cablefx.experiments._schedule import HostLoad, makespan
from cablefx.experiments.budget import PROBE_REFERENCE_S, ReproduceBudget
from cablefx.experiments.host_speed import FACTOR_RANGE, HostSpeed, probe_seconds
from cablefx.experiments.pipeline import Pipeline

from .parallel_standins import stages

BUDGET = ReproduceBudget(preset="test", n_episodes=2, episode_duration=1.0)


def test_probe_times_real_work_and_restores_the_thread_count():
    before = torch.get_num_threads()
    seconds = probe_seconds(repeats=1)
    assert 1e-4 < seconds < 30.0
    assert torch.get_num_threads() == before


def test_probe_refuses_no_repeats():
    with pytest.raises(ValueError, match="repeats must be >= 1"):
        probe_seconds(repeats=0)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "1"])
def test_host_speed_refuses_a_figure_that_is_no_time(bad):
    with pytest.raises(ValueError, match="probe_s"):
        HostSpeed(bad)


def test_factor_is_the_probe_ratio_within_its_range():
    speed = HostSpeed(0.3)
    assert speed.factor(0.1) == pytest.approx(3.0)
    assert speed.factor(0.6) == pytest.approx(0.5)
    assert speed.factor(0.01) == FACTOR_RANGE[1]  # one hiccup cannot make it absurd
    assert speed.factor(100.0) == FACTOR_RANGE[0]
    for unknown in (None, 0.0, -2.0, math.nan, True, "0.1"):
        assert speed.factor(unknown) == 1.0  # a record from before the probe


def test_measure_divides_out_the_share_of_a_core_the_load_left(monkeypatch):
    monkeypatch.setattr(host_speed, "probe_seconds", lambda repeats=3: 0.3)
    assert HostSpeed.measure(2, 0.0).probe_s == pytest.approx(0.3)
    assert HostSpeed.measure(2, 1.0).probe_s == pytest.approx(0.3)  # a core left for it
    # 2 busy cores and the probe: it got 2/3 of a core, so the host itself is 1.5x faster
    assert HostSpeed.measure(2, 2.0).probe_s == pytest.approx(0.2)


def _first_time_left(out: io.StringIO) -> float:
    first = next(line for line in out.getvalue().splitlines() if "left ~" in line)
    m, s = first.split("left ~")[1].split()[0].split(":")
    return int(m) * 60 + int(s)


def test_a_slower_host_scales_the_preset_estimates_and_records_its_probe(tmp_path):
    st = stages(sleep=0.0)
    deps = {s.name: s.deps for s in st}
    est = {s.name: BUDGET.estimate(s.name) for s in st}
    slow = HostSpeed(PROBE_REFERENCE_S * 2.0)
    out = io.StringIO()
    pipe = Pipeline(st, tmp_path, BUDGET, workers=2, stream=out, load=HostLoad(2, 0.0),
                    speed=slow)  # fmt: skip
    pipe.run()
    want = makespan(est, list(est), deps, pipe.alone(), 2)
    assert _first_time_left(out) == pytest.approx(2.0 * want, abs=1.0)
    host = json.loads((tmp_path / "pipeline.json").read_text())["host"]
    assert host["probe_s"] == slow.probe_s and host["speed_factor"] == 2.0
    rec = json.loads((tmp_path / "a" / "stage.json").read_text())
    assert rec["host_probe_s"] == slow.probe_s


def test_a_measured_stage_time_is_scaled_by_its_own_runs_probe(tmp_path):
    st = stages(sleep=0.0)
    Pipeline(st, tmp_path, BUDGET, workers=2, stream=None, load=HostLoad(2, 0.0),
             speed=HostSpeed(0.2)).run()  # fmt: skip
    wall = json.loads((tmp_path / "a" / "stage.json").read_text())["wall_seconds"]
    later = Pipeline(st, tmp_path, BUDGET, workers=2, stream=None, load=HostLoad(2, 0.0),
                     speed=HostSpeed(0.6))  # fmt: skip
    # the record's host was 3x faster than this one: its time, redone here, takes 3x
    assert later._estimate("a", forced=True) == pytest.approx(3.0 * wall)
    assert later._estimate("a") == 0.0  # reused: no time at all

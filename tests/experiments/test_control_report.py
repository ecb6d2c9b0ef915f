"""The control stage's headline metrics: means over the targets and the feedforward's gains."""

from __future__ import annotations

import math

import pytest

from cablefx.experiments.control_report import headline_metrics


def _row(name, cable, steady, over, rms, settle):
    return {
        "controller": name,
        "cable": cable,
        "steady_error_mm": steady,
        "overshoot_mm": over,
        "rms_move_mm": rms,
        "settling_time_s": settle,
    }


def test_means_per_controller_and_the_ratios_the_issue_asks_for():
    rows = [
        _row("pid", True, 0.4, 20.0, 10.0, float("nan")),
        _row("pid", True, 0.6, 10.0, 8.0, float("nan")),
        _row("drsmc", True, 0.002, 0.4, 0.6, 1.0),
        _row("drsmc", True, 0.004, 0.2, 0.4, float("nan")),
        _row("drsmc-nomodel", True, 0.003, 0.9, 0.8, 1.5),
        _row("drsmc-nomodel", True, 0.003, 0.3, 1.2, 0.5),
        _row("pid", False, 0.001, 5.0, 4.0, 1.0),
    ]
    m = headline_metrics(rows)
    assert m["pid_error_mm"] == pytest.approx(0.5)
    assert m["pid_nocable_error_mm"] == pytest.approx(0.001)
    assert m["drsmc_error_mm"] == pytest.approx(0.003)
    assert m["drsmc_nomodel_rms_move_mm"] == pytest.approx(1.0)
    assert m["drsmc_settling_s"] == pytest.approx(1.0)  # the target that settled
    assert math.isnan(m["pid_settling_s"])  # none settled
    assert m["feedforward_gain_overshoot"] == pytest.approx(0.6 / 0.3)
    assert m["feedforward_gain_rms_move"] == pytest.approx(1.0 / 0.5)
    assert m["pid_over_drsmc"] == pytest.approx(0.5 / 0.003)


def test_no_gain_without_both_controllers():
    m = headline_metrics([_row("drsmc", True, 0.002, 0.4, 0.6, 1.0)])
    assert "feedforward_gain_overshoot" not in m and "pid_over_drsmc" not in m

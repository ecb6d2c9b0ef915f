"""Cells as a reader sees them: units, rounding, no nan, no blank."""

from __future__ import annotations

import math

import pytest

from cablefx.report.fmt import MISSING, column_label, column_unit, fmt_value, pct


@pytest.mark.parametrize(
    ("x", "unit", "shown"),
    [
        (0.09657, None, "0.0966"),
        (2259.4, None, "2259"),
        (1.595e-12, None, "< 1e-9"),
        (-1.595e-12, None, "< 1e-9"),
        (0.0, None, "0"),
        (float("nan"), None, MISSING),
        (None, None, MISSING),
        ("nan", None, MISSING),
        (0.04696, "%", "4.70"),
        (40.0, "count", "40"),
        (True, None, "yes"),
        ("EFM configured", "text", "EFM configured"),
        (math.inf, None, "∞"),
    ],
)
def test_fmt_value(x, unit, shown):
    assert fmt_value(x, unit) == shown


def test_percent_inline_and_missing_text():
    assert pct(0.052) == "5.20 %"
    assert fmt_value(float("nan"), missing="not settled within 5 s") == "not settled within 5 s"


@pytest.mark.parametrize(
    ("name", "unit"),
    [
        ("test_force_mae_N", "N"),
        ("test_torque_mae_Nm", "N·m"),
        ("error_ratio_force", "%"),
        ("force_error_ratio", "%"),
        ("steady_error_mm", "mm"),
        ("settling_time_s", "s"),
        ("onnx_step_p99_us", "µs"),
        ("RCEN force error, camera (N)", "N"),
        ("n_finished", "count"),
        ("test", "–"),
    ],
)
def test_column_units(name, unit):
    assert column_unit(name) == unit


def test_labels_drop_the_unit_suffix():
    assert column_label("test_force_mae_N") == "test force MAE"
    assert column_label("error mean (mm)") == "error mean"

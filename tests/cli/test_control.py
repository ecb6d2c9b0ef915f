"""``cablefx control``: one-line errors, and a short end-to-end run writing table and plots."""

from __future__ import annotations

import json

import pytest
from tests.cli.cli_fixtures import fails_with

import cablefx.experiments.control_report as report
from cablefx.cli import main
from cablefx.experiments.positioning import PositioningTask


def test_drsmc_without_run_is_a_one_line_error(capsys):
    fails_with(capsys, ["control", "--controller", "drsmc"], "--run RUN")


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--controller", "lqr"], "unknown controller"),
        (["--seed", "x"], "--seed"),
        (["--run", "/nonexistent/run"], "no such run directory"),
        (["--estimator", "magic"], "--estimator"),
    ],
)
def test_bad_arguments(capsys, argv, needle):
    fails_with(capsys, ["control", *argv], needle)


def test_short_run_without_cable_writes_table_and_figures(tmp_path, monkeypatch, capsys):
    short = PositioningTask(targets=((0.45, -0.15, 0.35),), hold=0.5, initial_hold=0.1)
    monkeypatch.setattr(report, "PositioningTask", lambda: short)
    out = tmp_path / "ctl"
    assert main(["control", "--no-cable", "--controller", "all", "--out", str(out)]) == 0
    for name in (
        "positioning.md",
        "positioning.csv",
        "positioning.json",
        "positioning_error.png",
        "positioning_plug.png",
    ):
        assert (out / name).stat().st_size > 0
    data = json.loads((out / "positioning.json").read_text())
    assert {r["controller"] for r in data["rows"]} == {
        "pid",
        "drsmc",
        "drsmc-nomodel",
        "drsmc-oracle",
    }
    assert all(r["cable"] is False for r in data["rows"])
    assert "steady_error_mm" in capsys.readouterr().out

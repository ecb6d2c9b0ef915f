"""The claims table: verdicts follow the numbers, a missing metric is "not measured"."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from cablefx.report.claims import CLAIMS, MET, NOT_MEASURED, NOT_MET, evaluate

SNAPSHOT = Path(__file__).parents[2] / "docs" / "results_snapshot.json"


@pytest.fixture
def stages():
    return json.loads(SNAPSHOT.read_text())["stages"]


def _row(rows, prefix):
    return next(r for r in rows if r.claim.startswith(prefix))


def test_one_row_per_claim_with_unit_and_verdict(stages):
    rows = evaluate(stages)
    assert len(rows) == len(CLAIMS) and 8 <= len(rows) <= 15
    for r in rows:
        assert r.unit and r.paper and r.ours and r.verdict
        if r.verdict == NOT_MET:
            assert r.deviation, r


def test_verdict_is_computed_from_the_numbers(stages):
    # Both orders of the same two losses, whatever the snapshot's own order is.
    swapped = copy.deepcopy(stages)
    m = swapped["table1"]["metrics"]
    m["efm_configured_val_loss"], m["fm_configured_val_loss"] = 0.07, 0.09
    assert _row(evaluate(swapped), "Table 1").verdict == MET
    m["efm_configured_val_loss"], m["fm_configured_val_loss"] = 0.09, 0.07
    assert _row(evaluate(swapped), "Table 1").verdict == NOT_MET
    swapped["control"]["metrics"]["drsmc_error_mm"] = 0.02
    assert _row(evaluate(swapped), "Fig. 11: DRSMC").verdict == NOT_MET


def test_fraction_metrics_are_shown_as_percent(stages):
    r = _row(evaluate(stages), "Fig. 8: error ratio")
    f = stages["fig8"]["metrics"]["error_ratio_force"]
    assert r.ours.startswith(f"{100 * f:.2f} %")


def test_missing_metric_or_stage_is_not_measured_never_an_error(stages):
    part = copy.deepcopy(stages)
    del part["fig8"]
    part["timing"] = {"status": "unavailable"}
    part["table1"]["metrics"].pop("efm_configured_val_loss")
    part["table2"]["metrics"] = {"val_loss_sigma_0mm": "nan"}
    rows = evaluate(part)
    for prefix in ("Fig. 8", "RCEN step", "Table 1", "Table 2"):
        r = _row(rows, prefix)
        assert r.verdict == NOT_MEASURED and r.deviation, r
    assert "unavailable" in _row(rows, "RCEN step").deviation
    assert all(r.verdict == NOT_MEASURED for r in evaluate({}))

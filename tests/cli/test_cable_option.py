"""``--cable FILE`` of ``reproduce`` and ``experiment`` reaches the pipeline; bad files don't."""

from __future__ import annotations

import pytest
from tests.cli.cli_fixtures import one_line_error

import cablefx.experiments.pipeline as pipeline
import cablefx.report as report
from cablefx.cli import main
from cablefx.config import CableSpec

SPEC = CableSpec(mass=1.2, bend_stiffness=0.6, twist_stiffness=0.3)


@pytest.fixture
def captured(monkeypatch):
    seen: dict = {}

    def fake(results_dir, **options):
        seen.update(options)
        return {}

    monkeypatch.setattr(report, "reproduce", fake)
    monkeypatch.setattr(pipeline, "reproduce", fake)
    return seen


@pytest.mark.parametrize("command", [["reproduce"], ["experiment", "table3"]])
def test_cable_reaches_the_pipeline(tmp_path, capsys, captured, command):
    path = SPEC.save(tmp_path / "cable.json")
    out = str(tmp_path / "results")
    main([*command, "--out", out, "--quiet", "--cable", str(path)])
    assert captured["cable"] == SPEC
    captured.clear()
    main([*command, "--out", out, "--quiet"])
    assert captured["cable"] is None


def test_bad_cable_is_refused_before_the_pipeline_starts(tmp_path, capsys, captured):
    path = tmp_path / "cable.json"
    path.write_text('{"mass": 0}')
    line = one_line_error(capsys, main(["reproduce", "--out", str(tmp_path / "r"), "--cable",
                                        str(path)]), "reproduce")  # fmt: skip
    assert "lacks the fields" in line and not captured
    assert not (tmp_path / "r").exists()

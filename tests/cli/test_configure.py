"""``cablefx configure``: Algorithm 1 on a tiny fake data set, output file, one-line errors."""

from __future__ import annotations

import json

import pytest

from cablefx.cli import main


def test_configure_prints_and_writes(data, tmp_path, capsys):
    out = tmp_path / "fc.json"
    assert main(["configure", "--data", str(data), "--m", "5", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "feature nodes (5 of 11)" in text and "m0 =" in text and " s" in text
    fc = json.loads(out.read_text())
    assert len(fc["node_indices"]) == 5 and fc["node_indices"][0] == 0


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--m", "5"], "--data"),
        (["--data", "DATA", "--m", "x"], "--m must be an integer"),
        (["--data", "DATA", "--m", "1"], "--m must be in [2, 10000]"),
        (["--data", "/nonexistent/ds"], "not a cablefx data set"),
    ],
)
def test_one_line_errors(data, capsys, argv, needle):
    argv = [str(data) if a == "DATA" else a for a in argv]
    assert main(["configure", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cablefx configure: error: ") and needle in err[0]

"""The README: its set-up commands and its generated results block."""

from __future__ import annotations

import json
from pathlib import Path

from standins import fake_results

from cablefx.report.readme import BEGIN, END, readme_block, render_block, update_readme

ROOT = Path(__file__).parents[2]


def test_readme_starts_with_the_two_setup_commands():
    text = (ROOT / "README.md").read_text()
    block = text.split("```bash\n", 1)[1].split("```", 1)[0].splitlines()
    assert text.index("```bash") < text.index("\n## ")
    assert len(block) == 2
    assert "cablefx reproduce --preset quick --out results/" in block[0]
    ci_last = (ROOT / ".ci" / "run").read_text().rstrip("\n").splitlines()[-1]
    assert block[1] == ci_last


def test_results_block_is_generated_from_the_committed_snapshot():
    snap = json.loads((ROOT / "docs" / "results_snapshot.json").read_text())
    assert readme_block((ROOT / "README.md").read_text()) == render_block(snap)


def test_update_readme_from_a_results_tree(tmp_path):
    results = fake_results(tmp_path / "results")
    readme = tmp_path / "README.md"
    readme.write_text(f"# x\n\n{BEGIN}\nold\n{END}\n\ntail\n")
    block = update_readme(results, readme)
    text = readme.read_text()
    assert text.endswith("tail\n") and "\nold\n" not in text and block in text
    snap = json.loads((tmp_path / "docs" / "results_snapshot.json").read_text())
    assert snap["preset"] == "test" and snap["stages"]["table1"]["metrics"] == {"efm_test": 16.0}
    assert "| claim | paper | ours | unit | verdict |" in block
    assert "efm_test" not in block  # raw metric keys stay out of the README
    assert "the control stage is unavailable" in block  # a missing stage is named, not hidden
    assert readme_block(text) == render_block(snap)


def test_committed_block_is_a_short_claims_table_with_units_and_verdicts():
    block = readme_block((ROOT / "README.md").read_text())
    rows = [ln for ln in block.splitlines() if ln.startswith("| ") and "---" not in ln][1:]
    assert 8 <= len(rows) <= 15
    verdicts = {"met", "not met", "not comparable", "not measured"}
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert len(cells) == 5 and all(cells), row
        assert cells[4].strip("*") in verdicts, row
    assert "0.04696" not in block  # fractions are shown as percentages

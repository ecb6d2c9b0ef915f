"""The report built from a tiny fake results tree: tables have rows, images are embedded,
paper values are quoted as the paper's, unavailable stages are marked, discussion is computed."""

from __future__ import annotations

import base64
import re

import pytest
from standins import fake_results

from cablefx.report import build_report
from cablefx.report.collect import collect, parse_md_table


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return fake_results(tmp_path_factory.mktemp("results"))


def test_report_files_at_results_root(results):
    assert (results / "report.html").read_bytes() == (
        results / "report" / "report.html"
    ).read_bytes()
    assert (results / "report.md").is_file()


def test_html_is_self_contained_and_images_embedded(results):
    html = (results / "report.html").read_text()
    assert "http://" not in html and "https://" not in html
    assert "<link" not in html and "<script" not in html
    srcs = re.findall(r"<img [^>]*src='([^']+)'", html)
    assert len(srcs) >= 2  # table1's own PNG and the generated result chart of table3
    for src in srcs:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"


def test_every_table_has_rows(results):
    html = (results / "report.html").read_text()
    tables = re.findall(r"<table.*?</table>", html, flags=re.S)
    assert len(tables) >= 6  # claims, table1, table3, stages, budget, versions
    for t in tables:
        assert "<tbody><tr>" in t, t[:200]
    md = (results / "report.md").read_text()
    for block in re.findall(r"(?:^\|.*\|\n)+", md, flags=re.M):
        assert parse_md_table(block).rows


def test_paper_value_and_ratio_in_the_same_row(results):
    md = (results / "report.md").read_text()
    t1 = md.split("## Table 1")[1].split("\n## ")[0]
    head = next(ln for ln in t1.splitlines() if ln.startswith("| representation"))
    assert "paper test loss (Eq. 3) (–)" in head and "ours / paper (×)" in head
    efm = next(ln for ln in t1.splitlines() if ln.startswith("| EFM configured"))
    # ours 16.0 beside the paper's 16.1384 (as printed) and their ratio 16 / 16.1384
    assert "| 16.0 | 16.1384 | 0.991 |" in efm, efm
    assert "0.503" in md and "34 ms" in md and "0.3 mm" in md


def test_summary_first_provenance_and_budgets_last(results):
    md = (results / "report.md").read_text()
    heads = re.findall(r"^## (.+)$", md, flags=re.M)
    assert heads[0].startswith("Summary") and heads[1] == "What did not reproduce, and why"
    assert heads[-1] == "Provenance and budgets"
    prov = md.split("## Provenance and budgets")[1]
    assert re.search(r"\| control \| unavailable \|", prov)
    assert re.search(r"\| table1 \| done \| \d", prov)
    assert "| numpy |" in prov and "| python |" in prov and "epochs" in prov
    summary = md.split("## What did not reproduce")[0]
    assert "| claim | paper (as printed) | ours (see unit) | unit | verdict |" in summary
    assert "Table 3: RCEN's force error below PLSR1's" in summary


def test_generated_discussion_checks_orderings(results):
    md = (results / "report.md").read_text()
    disc = md.split("## Discussion")[1]
    assert "EFM ≤ FM ≤ RF (configured points): **holds**" in disc
    assert "RCEN has the lowest test loss: **holds**" in disc
    assert "every learned model beats PLSR1: **holds**" in disc
    assert "Table 2" in disc and "not checked" in disc  # no table2 in the fake tree
    assert "Hand-written" not in disc  # the template's HTML comment is not copied as text


def test_collect_reads_table_csv_and_md(tmp_path):
    import json

    for name, files in {
        "table2": {"table.csv": "noise,test\n0,6.4\n1,10.9\n"},
        "fig9": {"table.md": "| speed | error |\n|---|---|\n| 0.1 | 0.5 |\n| 1.0 | 1.2 |\n"},
    }.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "stage.json").write_text(json.dumps({"status": "done"}))
        for f, text in files.items():
            (tmp_path / name / f).write_text(text)
    views = {v.name: v for v in collect(tmp_path)}
    assert views["table2"].tables[0].rows == [["0", "6.4"], ["1", "10.9"]]
    assert views["fig9"].tables[0].columns == ["speed", "error"]
    assert views["train"].status == "missing"
    md, _ = build_report(tmp_path, tmp_path / "report")
    text = md.read_text()
    assert "test loss grows with the measurement noise: **holds**" in text
    assert "error grows with manipulation speed: **holds**" in text


def test_realistic_report_reads_cleanly(tmp_path):
    """The stand-in quick results: no nan, tiny errors as "< 1e-9", PID's settling in words,
    result charts instead of the configuration chart, an unknown stage shown generically."""
    import json

    from realistic import realistic_results

    root = realistic_results(tmp_path / "results")
    new = root / "other_cables"  # a stage this report has never heard of
    new.mkdir()
    (new / "stage.json").write_text(json.dumps({"status": "done"}))
    (new / "result.json").write_text(
        json.dumps(
            {
                "title": "Generalization to other cables",
                "columns": ["cable", "length_m", "force_mae_N"],
                "rows": [["A", 1.1, 0.44], ["B", 2.2, float("nan")]],
            }
        )
    )
    md, html = build_report(root, root / "report")
    text = md.read_text()
    assert not re.search(r"\bnan\b", text, flags=re.I) and "1.595e-12" not in text
    assert "< 1e-9" in text and "not settled within 5 s" in text
    assert (root / "report" / "figures" / "train.png").is_file()  # force/torque per model
    gen = text.split("## Generalization to other cables")[1].split("\n## ")[0]
    assert "force MAE (N)" in gen and "length (m)" in gen and "not measured" in gen

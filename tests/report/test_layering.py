"""The report sits above the experiments: experiments never import cablefx.report (statically
or through importlib), and the report uses only the experiments' public modules."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).parents[2] / "src" / "cablefx"


def _imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.append(node.module)
            names += [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "import_module":
            names += [a.value for a in node.args if isinstance(a, ast.Constant)]
    return names


def test_experiments_never_import_the_report():
    bad = {
        f"{p.name}: {n}"
        for p in (SRC / "experiments").glob("*.py")
        for n in _imports(p)
        if n == "cablefx.report" or n.startswith("cablefx.report.")
    }
    assert not bad, sorted(bad)


def test_report_uses_public_experiments_modules_only():
    bad = {
        f"{p.name}: {n}"
        for p in (SRC / "report").glob("*.py")
        for n in _imports(p)
        if n.startswith("cablefx.experiments.") and n.split(".")[2].startswith("_")
    }
    assert not bad, sorted(bad)


def test_the_check_sees_both_import_forms(tmp_path):
    f = tmp_path / "m.py"
    f.write_text(
        "import importlib\nfrom cablefx.report import build_report\n"
        "importlib.import_module('cablefx.report.render')\n"
    )
    assert {"cablefx.report", "cablefx.report.render"} <= set(_imports(f))


def test_report_reproduce_adds_the_report_stage(monkeypatch):
    import cablefx.report.stage as st
    from cablefx.experiments.pipeline import get_budget

    seen = {}
    monkeypatch.setattr(st, "_reproduce_experiments", lambda d, **kw: seen.update(kw) or {})
    st.reproduce("results", preset="quick", only=["report"])
    assert seen["preset"] == "quick" and seen["only"] == ["report"]
    (factory,) = seen["finish"]
    stage = factory([], get_budget("quick"))
    assert stage.name == "report" and stage.run is st.run_report

"""Screenshots of the report at 1280 px for docs/experiments.md (docs/img/report_*.png).

Renders the report from the realistic stand-in results tree of the tests
(tests/report/realistic.py: the committed snapshot's numbers in the experiments' real layout)
in a temporary folder, and photographs it in the system Chromium through Playwright:

    python docs/make_report_screenshots.py
"""

from __future__ import annotations

import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "report"))

from realistic import realistic_results  # noqa: E402

from cablefx.report import build_report  # noqa: E402

SHOTS = {"report_top.png": None, "report_table1.png": "table1"}


def main(out_dir: Path = ROOT / "docs" / "img") -> list[Path]:
    """Write the PNGs (1280 × 900 px viewport) and return their paths."""
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("needs the system chromium (apt-get install chromium)")
    written = []
    with tempfile.TemporaryDirectory() as tmp:
        results = realistic_results(Path(tmp) / "results", charts=True)
        _md, page = build_report(results, results / "report")
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
            tab = browser.new_page(viewport={"width": 1280, "height": 900})
            tab.goto(page.as_uri(), wait_until="load")
            for name, anchor in SHOTS.items():
                if anchor:
                    tab.evaluate(f"document.getElementById('{anchor}').scrollIntoView()")
                path = out_dir / name
                tab.screenshot(path=str(path))
                written.append(path)
            browser.close()
    return written


if __name__ == "__main__":
    for p in main():
        print(f"{p} ({p.stat().st_size // 1024} kB)")

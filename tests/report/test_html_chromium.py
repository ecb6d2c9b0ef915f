"""Open report.html in headless Chromium: every image loads and every table has rows, and the
layout holds at 1280 and 800 px (Playwright on the system Chromium, no browser download)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from realistic import realistic_results
from standins import fake_results

from cablefx.report import build_report

CHECK = """<script>
window.addEventListener('load', function () {
  var imgs = Array.from(document.images), tables = Array.from(document.querySelectorAll('table'));
  var out = {
    images: imgs.length,
    broken: imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); }).length,
    tables: tables.length,
    empty: tables.filter(function (t) { return t.querySelectorAll('tbody tr').length === 0; })
      .length
  };
  var pre = document.createElement('pre');
  pre.id = 'cablefx-check';
  pre.textContent = 'CHECK' + JSON.stringify(out) + 'END';
  document.body.appendChild(pre);
});
</script>"""


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.mark.skipif(
    _chromium() is None, reason="chromium is not installed (apt-get install chromium)"
)
def test_report_renders_in_headless_chromium(tmp_path):
    results = fake_results(tmp_path / "results")
    page = tmp_path / "check.html"
    html = (results / "report.html").read_text()
    page.write_text(html.replace("</body>", CHECK + "</body>"))
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.run(
            [
                _chromium(),
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-quic",
                "--no-first-run",
                "--disable-background-networking",
                "--disable-component-update",
                "--disable-sync",
                "--disable-dev-shm-usage",
                f"--user-data-dir={profile}",
                "--virtual-time-budget=5000",
                "--dump-dom",
                page.as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=90,
        )
    m = re.search(r"CHECK(\{.*?\})END", proc.stdout)
    assert m, f"no check output from chromium (rc {proc.returncode}): {proc.stderr[-2000:]}"
    res = json.loads(m.group(1))
    assert res["images"] >= 2 and res["broken"] == 0, res
    assert res["tables"] >= 6 and res["empty"] == 0, res  # claims, 2 tables, 3 provenance


# -- layout, as a reader sees it (Playwright driving the system Chromium) ---------------------
LAYOUT = """() => {
  const problems = [];
  const de = document.documentElement;
  if (de.scrollWidth > de.clientWidth + 1)
    problems.push(`page overflows horizontally: ${de.scrollWidth} > ${de.clientWidth} px`);
  const sel = 'h1,h2,h3,p,ul,table,figure,img,pre,details,.paper,.tbl,.pair>div';
  const blocks = Array.from(document.querySelectorAll(sel))
    .map(el => [el, el.getBoundingClientRect()])
    .filter(([el, r]) => r.width > 0 && r.height > 0)
    .filter(([el]) => !(el.parentElement && el.parentElement.closest('details:not([open])')));
  for (let i = 0; i < blocks.length; i++) {
    for (let j = i + 1; j < blocks.length; j++) {
      const [a, ra] = blocks[i], [b, rb] = blocks[j];
      if (a.contains(b) || b.contains(a)) continue;
      const w = Math.min(ra.right, rb.right) - Math.max(ra.left, rb.left);
      const h = Math.min(ra.bottom, rb.bottom) - Math.max(ra.top, rb.top);
      if (w > 1 && h > 1)
        problems.push(`overlap: <${a.tagName} ${a.className}> and ` +
                      `<${b.tagName} ${b.className}> (${w.toFixed(0)}×${h.toFixed(0)} px)`);
    }
  }
  document.querySelectorAll('table').forEach((t, k) => {
    const box = t.parentElement.clientWidth, tw = t.getBoundingClientRect().width;
    if (tw > box + 1)
      problems.push(`table ${k} is wider than its container: ${tw.toFixed(0)} > ${box} px`);
    const heads = Array.from(t.querySelectorAll('thead th'));
    heads.forEach((th, c) => {
      const cells = Array.from(t.querySelectorAll(`tbody tr > :nth-child(${c + 1})`));
      if (th.classList.contains('text')) {
        if (cells.some(td => /^-?[0-9.]+(e-?[0-9]+)?$/.test(td.textContent.trim())))
          problems.push(`table ${k}: numbers in the text column "${th.textContent}"`);
      } else {
        const u = th.querySelector('.unit');
        if (!u || !u.textContent.trim())
          problems.push(`table ${k}: column "${th.textContent}" has no unit`);
      }
    });
    t.querySelectorAll('tbody td').forEach(td => {
      const s = td.textContent.trim();
      if (!s || /(^|[^a-z])(nan|none|null|undefined)([^a-z]|$)/i.test(s))
        problems.push(`table ${k}: cell "${s}"`);
    });
  });
  Array.from(document.images).forEach(im => {
    if (!(im.complete && im.naturalWidth > 0)) problems.push(`image not loaded: ${im.alt}`);
  });
  return {problems: Array.from(new Set(problems)).slice(0, 40),
          tables: document.querySelectorAll('table').length, images: document.images.length};
}"""


def layout_problems(page: Path, widths: tuple[int, ...] = (1280, 800)) -> dict[int, dict]:
    """What the layout check finds in ``page`` at each window width (px)."""
    from playwright.sync_api import sync_playwright

    found = {}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=_chromium(),
            args=["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
        )
        try:
            for w in widths:
                tab = browser.new_page(viewport={"width": w, "height": 900})
                tab.goto(page.as_uri(), wait_until="load")
                found[w] = tab.evaluate(LAYOUT)
                tab.close()
        finally:
            browser.close()
    return found


def _has_playwright() -> bool:
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return False
    return True


@pytest.mark.skipif(
    _chromium() is None or not _has_playwright(),
    reason="needs chromium (apt-get install chromium) and playwright (pip install .[test])",
)
def test_report_layout_at_1280_and_800_px(tmp_path):
    """No overlap, no table wider than its box, no sideways scroll, every image loaded, every
    table with units and without blank or NaN cells. ``CABLEFX_REPORT_HTML`` checks another
    report (e.g. one rendered by an older version) instead of one built here."""
    other = os.environ.get("CABLEFX_REPORT_HTML")
    if other:
        page = Path(other)
    else:
        results = realistic_results(tmp_path / "results")
        _md, page = build_report(results, results / "report")
    for width, res in layout_problems(page).items():
        assert res["tables"] >= 10 and res["images"] >= 8, (width, res)
        assert not res["problems"], f"at {width} px: " + "\n".join(res["problems"])

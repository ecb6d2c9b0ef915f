"""Open report.html in headless Chromium: every image loads and every table has rows."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile

import pytest
from standins import fake_results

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
    assert res["tables"] >= 8 and res["empty"] == 0, res

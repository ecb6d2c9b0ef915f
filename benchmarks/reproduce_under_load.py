"""Time one ``cablefx reproduce`` from a fresh results folder beside CPU-bound hog processes.

Issue 19 asks for one wall-time figure *under load*: a second CPU-bound process running while
the quick reproduce runs, for today's code and for the previous HEAD. This script starts
``--hogs`` processes that spin (``while True: pass``), starts the reproduce of the given
checkout as a newcomer would (its own ``cablefx`` console script, ``PYTHONPATH`` removed so
that checkout's installed code runs), waits for it, stops the hogs and prints:

- the reproduce's wall time (this script's clock, start to exit) and its exit status;
- the first time-left figure the progress display printed (before the first stage ended),
  and its ratio to the measured wall time (issue 19: within 25 %);
- per stage: status, wall seconds, start and end relative to the run's start (from each
  ``stage.json``'s ``finished_at`` and ``wall_seconds``), so the overlap of the stages shows;
- the CPU seconds the hogs got (so it is visible that they did compete).

    python benchmarks/reproduce_under_load.py --cablefx /tmp/fresh4/.venv/bin/cablefx \\
        --out /tmp/under_load_old [--preset quick] [--hogs 1] [-- extra reproduce args]

Run it once per checkout, one after the other on the same machine, each with a results
folder that does not exist yet (the script refuses an existing one: a cached stage would not
be timed). ``--hogs 0`` times the same run without load. The progress log goes to
``<out>.log``.
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

HOG = "while True: pass"


def _parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cablefx", default=shutil.which("cablefx"),
                    help="the checkout's console script (default: cablefx on PATH)")  # fmt: skip
    ap.add_argument("--out", required=True, type=Path, help="a results folder that does not exist")
    ap.add_argument("--preset", default="quick")
    ap.add_argument("--hogs", type=int, default=1, help="CPU-bound processes beside (default 1)")
    ap.add_argument("extra", nargs="*", help="more arguments for cablefx reproduce (after --)")
    args = ap.parse_args()
    if not args.cablefx or not Path(args.cablefx).is_file():
        ap.error(f"no cablefx console script at {args.cablefx!r}; give --cablefx PATH")
    if args.out.exists():
        ap.error(f"{args.out} exists: give a fresh results folder (cached stages are not timed)")
    if args.hogs < 0:
        ap.error("--hogs must be >= 0")
    return args


def _stage_rows(out: Path, t0_wall: float) -> list[tuple[str, str, float, float, float]]:
    """(stage, status, wall s, start s, end s) from each stage.json, in start order."""
    rows = []
    for p in sorted(out.glob("*/stage.json")):
        rec = json.loads(p.read_text())
        wall = float(rec.get("wall_seconds") or 0.0)
        end = rec.get("finished_at")
        t_end = dt.datetime.strptime(end, "%Y-%m-%dT%H:%M:%S%z").timestamp() if end else 0.0
        rows.append((p.parent.name, str(rec.get("status")), wall, t_end - wall - t0_wall,
                     t_end - t0_wall))  # fmt: skip
    return sorted(rows, key=lambda r: r[3])


def main() -> int:
    args = _parse()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    hogs = [subprocess.Popen([sys.executable, "-c", HOG]) for _ in range(args.hogs)]
    log = args.out.with_name(args.out.name + ".log")
    cmd = [args.cablefx, "reproduce", "--preset", args.preset, "--out", str(args.out)]
    cmd += args.extra
    try:
        time.sleep(1.0 if hogs else 0.0)  # the hogs are running before the reproduce looks
        t0_wall, t0 = time.time(), time.perf_counter()
        with open(log, "w") as fh:
            rc = subprocess.call(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env)
        wall = time.perf_counter() - t0
    finally:
        hog_cpu = 0.0
        for h in hogs:
            h.kill()
            _, _, ru = os.wait4(h.pid, 0)
            hog_cpu += ru.ru_utime + ru.ru_stime
    text = log.read_text(errors="replace")
    m = re.search(r"left ~((?:\d+:)?\d+:\d\d)", text)
    print(f"command: {' '.join(cmd)}")
    print(f"exit status {rc}; wall {wall:.1f} s ({wall / 60:.2f} min); {args.hogs} hog(s) "
          f"beside, {hog_cpu:.0f} CPU s between them ({hog_cpu / wall:.2f} cores)")  # fmt: skip
    if m:
        parts = [int(x) for x in m.group(1).split(":")]
        est = sum(v * 60**i for i, v in enumerate(reversed(parts)))
        print(f"first time-left shown: {m.group(1)} = {est} s, {est / wall:.3f} of the wall time")
    host = (json.loads((args.out / "pipeline.json").read_text()) if
            (args.out / "pipeline.json").is_file() else {}).get("host")  # fmt: skip
    if host:
        print(f"pipeline.json host: {host}")
    print(f"\n{'stage':<15} {'status':<8} {'wall s':>8} {'start s':>8} {'end s':>8}")
    for name, status, w, a, b in _stage_rows(args.out, t0_wall):
        print(f"{name:<15} {status:<8} {w:8.1f} {a:8.0f} {b:8.0f}")
    return rc


if __name__ == "__main__":
    sys.exit(main())

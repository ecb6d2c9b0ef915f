"""Two real stages side by side, with and without the forkserver's preload of torch.

Copies a finished quick reproduce (``RESULTS``, e.g. session 5's results) into ``WORK`` once,
then, in interleaved rounds, reruns ``--stages`` (default ``fig8 fig9``: small stages, so the
start of their process is most of their time) with ``reproduce(only=..., force=...)`` in a fresh
Python, once as the pipeline runs now (``preload``) and once with the forkserver started
before the pipeline asks for its preload, so that it keeps its default (``plain``). Printed:
each stage's ``wall_seconds`` (its ``stage.json``: from the stage's start in its process,
imports included, to its end) and the whole call's wall, per round, and the medians.

    python benchmarks/bench_preload_stages.py RESULTS WORK [--rounds 2] [--stages fig8 fig9]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path

# "plain": the forkserver is started first, with its default preload; a running forkserver
# ignores the pipeline's later request, so the stages import torch themselves, as before.
CHILD = """
import multiprocessing, sys
from cablefx.report import reproduce
if sys.argv[1] == "plain":
    p = multiprocessing.get_context("forkserver").Process(target=int)
    p.start()
    p.join()
reproduce(sys.argv[2], preset="quick", only=sys.argv[3:], force=sys.argv[3:], stream=None)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("work", type=Path)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--stages", nargs="+", default=["fig8", "fig9"])
    args = ap.parse_args()
    if not args.work.exists():
        shutil.copytree(args.results, args.work)
    res: dict[str, dict[str, list[float]]] = {"plain": {}, "preload": {}}
    for r in range(args.rounds):
        for kind in ("plain", "preload"):
            t0 = time.perf_counter()
            cmd = [sys.executable, "-c", CHILD, kind, str(args.work), *args.stages]
            subprocess.run(cmd, check=True)
            wall = time.perf_counter() - t0
            row = {"call": wall}
            for st in args.stages:
                rec = json.loads((args.work / st / "stage.json").read_text())
                if rec.get("status") != "done":
                    raise SystemExit(f"{st}: {rec.get('status')} {rec.get('reason')}")
                row[st] = float(rec["wall_seconds"])
            for k, v in row.items():
                res[kind].setdefault(k, []).append(v)
            print(f"round {r + 1} {kind}: " + ", ".join(f"{k} {v:.2f} s" for k, v in row.items()),
                  flush=True)  # fmt: skip
    for kind, d in res.items():
        meds = ", ".join(f"{k} median {statistics.median(v):.2f} s" for k, v in d.items())
        print(f"{kind}: {meds}")
    for k in res["plain"]:
        ratio = [p / q for p, q in zip(res["preload"][k], res["plain"][k], strict=True)]
        print(f"{k}: preload / plain per round {[round(x, 3) for x in ratio]}")


if __name__ == "__main__":
    main()

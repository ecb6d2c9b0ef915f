"""What a stage's own process costs before it trains: imports and the first Adam.

Each stage that runs beside another is a process forked by multiprocessing's forkserver. It
imports torch, the training path and, on its first ``torch.optim`` optimizer, ``torch._dynamo``
(``Optimizer.add_param_group`` is wrapped by ``torch._disable_dynamo``, which imports it on
the first call, whatever ``foreach``/``fused``/``capturable`` say). The pipeline now asks the
forkserver to import these once (``experiments.pipeline.PRELOAD``). Each round runs, in turn,
a fresh Python that starts ``--children`` stage-like processes one after the other from a
forkserver with the default preload (``plain``) and from one with ``PRELOAD`` (``preload``);
a child imports what a training stage imports and makes one Adam step. Printed per round and
as medians: the first child (it includes the forkserver's own start, and with ``preload``
its imports) and the mean of the later ones, start to done, s.

    python benchmarks/bench_stage_start.py [--rounds 3] [--children 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time


def child(conn) -> None:  # noqa: ANN001 - a multiprocessing Connection
    """A stage's start: the imports of a training stage, one Adam step; then report."""
    import torch

    import cablefx.estimator.training  # noqa: F401 - the training path, as a stage imports it
    import cablefx.models  # noqa: F401

    torch.set_num_threads(1)
    m = torch.nn.Linear(4, 4)
    opt = torch.optim.Adam(m.parameters(), lr=1e-3)
    m(torch.zeros(2, 4)).sum().backward()
    opt.step()
    conn.send("done")
    conn.close()


def one_round(preload: bool, children: int) -> list[float]:
    """Seconds from ``Process.start`` to the child's report, per child (fresh forkserver)."""
    import multiprocessing

    from cablefx.experiments.pipeline import PRELOAD

    ctx = multiprocessing.get_context("forkserver")
    if preload:
        ctx.set_forkserver_preload(list(PRELOAD))
    out = []
    for _ in range(children):
        a, b = ctx.Pipe(duplex=False)
        t0 = time.perf_counter()
        p = ctx.Process(target=child, args=(b,))
        p.start()
        b.close()
        a.recv()
        out.append(time.perf_counter() - t0)
        p.join()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--children", type=int, default=3)
    ap.add_argument("--one", choices=("plain", "preload"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one_round(args.one == "preload", args.children)))
        return
    res: dict[str, dict[str, list[float]]] = {
        k: {"first": [], "later": []} for k in ("plain", "preload")
    }
    for r in range(args.rounds):
        for kind in ("plain", "preload"):
            cmd = [sys.executable, __file__, "--one", kind, "--children", str(args.children)]
            ts = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
            res[kind]["first"].append(ts[0])
            res[kind]["later"].append(statistics.mean(ts[1:]) if len(ts) > 1 else float("nan"))
            print(f"round {r + 1} {kind}: " + ", ".join(f"{t:.2f}" for t in ts) + " s", flush=True)
    print(f"\n{args.children} children per round, one after the other")
    for kind, d in res.items():
        print(f"{kind}: first child median {statistics.median(d['first']):.2f} s, later "
              f"children median {statistics.median(d['later']):.2f} s")  # fmt: skip
    ratio = [p / q for p, q in zip(res["preload"]["later"], res["plain"]["later"], strict=True)]
    print(f"later children, preload / plain, per round: {[round(x, 3) for x in ratio]}, "
          f"median {statistics.median(ratio):.3f}")  # fmt: skip


if __name__ == "__main__":
    main()

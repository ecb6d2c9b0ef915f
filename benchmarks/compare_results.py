"""Which reproduced metrics moved between two results folders, stage by stage.

Issues 15 and 19 ask that a refactor or a faster schedule leave every metric the same "to the
last digit" wherever no behaviour was meant to change, and that the closing note name the
ones that did change. This prints, per stage, how many scalar metrics (the README snapshot's:
``cablefx.report.readme.snapshot``, every scalar of ``<stage>/result.json``'s ``metrics``) are
equal, how many differ and by how much (largest relative difference), and the differing names.

    python benchmarks/compare_results.py OLD_RESULTS NEW_RESULTS [--names N]
"""

from __future__ import annotations

import argparse
import math

from cablefx.report.readme import snapshot


def _rel(a: float, b: float) -> float:
    """|a − b| relative to the larger magnitude (0 when both are 0)."""
    scale = max(abs(a), abs(b))
    return 0.0 if scale == 0 else abs(a - b) / scale


def compare(old: dict, new: dict) -> list[tuple[str, int, list[tuple[str, float]], list[str]]]:
    """Per stage: (stage, equal count, [(name, relative difference)], names in one side only)."""
    rows = []
    stages = sorted(set(old["stages"]) | set(new["stages"]))
    for stage in stages:
        a = old["stages"].get(stage, {}).get("metrics", {})
        b = new["stages"].get(stage, {}).get("metrics", {})
        both = sorted(set(a) & set(b))
        equal = [k for k in both if a[k] == b[k]]
        moved = [(k, _rel(float(a[k]), float(b[k]))) for k in both if a[k] != b[k]]
        only = sorted(set(a) ^ set(b))
        rows.append((stage, len(equal), sorted(moved, key=lambda kv: -kv[1]), only))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--names", type=int, default=6, help="differing names shown per stage")
    args = ap.parse_args()
    rows = compare(snapshot(args.old), snapshot(args.new))
    print(f"{'stage':<16}{'equal':>7}{'moved':>7}{'max rel. diff':>15}  names (largest first)")
    for stage, n_eq, moved, only in rows:
        worst = max((d for _, d in moved), default=0.0)
        names = ", ".join(k for k, _ in moved[: args.names])
        more = f" (+{len(moved) - args.names})" if len(moved) > args.names else ""
        tail = f"; only one side: {', '.join(only)}" if only else ""
        shown = f"{worst:.3g}" if math.isfinite(worst) else "nan"
        print(f"{stage:<16}{n_eq:>7}{len(moved):>7}{shown:>15}  {names}{more}{tail}")


if __name__ == "__main__":
    main()

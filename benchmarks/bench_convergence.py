"""Convergence of the static gripper wrench with the segment count (issue 16).

Solves ``cablefx.sim.static_wrench`` at n = 25, 50, 100, 200 segments for planar clamped-clamped
poses (both clamps' x axes in the x-z plane, y axes normal to it) and strongly 3-D poses (the
cable leaves the gripper sideways and reaches a fixture offset in both x and y), for each hinge
order of ``SimSettings.hinge_order``. For each pose it prints the force and torque errors
against the Richardson-extrapolated limit, the observed order of convergence

    p = log2(|F_100 - F_50| / |F_200 - F_100|)

and the limit F_inf = F_200 + (F_200 - F_100) / (2^p - 1), with p clipped to [1, 4] (a clean
second-order sequence has p = 2; first order has p = 1). Errors are |F_n - F_inf| / |F_inf|.

    python benchmarks/bench_convergence.py [--n 25 50 100 200] [--orders alternating yz]
        [--poses all|planar|3d] [--weld-impedance 0.9999]

Default run: 4 planar + 3 3-D poses x 2 hinge orders, a few minutes on one core.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from cablefx.config import CableSpec  # noqa: E402
from cablefx.sim import static_wrench  # noqa: E402
from cablefx.sim.config import HINGE_ORDERS  # noqa: E402
from cablefx.sim.static import STATIC_WELD_IMPEDANCE  # noqa: E402
from cablefx.sim.static import clamp_frame as cf  # noqa: E402

DOWN, UP, SIDE_Y = (0, 0, -1), (0, 0, 1), (0, 1, 0)
Pose = tuple[np.ndarray, np.ndarray]  # (fixture pose, gripper pose), 4x4 each

PLANAR: dict[str, Pose] = {
    "U, 0.5 m apart": (cf([0.5, 0, 1.0], DOWN), cf([0, 0, 1.0], DOWN)),
    "S, down to up": (cf([0.4, 0, 0.3], UP), cf([0, 0, 1.0], DOWN)),
    "horizontal exit": (cf([0.6, 0, 0.3], UP), cf([0, 0, 0.9], (1, 0, 0))),
    "tilted clamps": (cf([0.7, 0, 0.6], (1, 0, -1)), cf([0, 0, 0.8], (1, 0, -1))),
}
NONPLANAR: dict[str, Pose] = {
    "3-D: side exit, floor fixture up": (
        cf([0.3, -0.4, 0.3], UP),
        cf([0, 0, 0.9], (1, 0, 0), UP),
    ),
    "3-D: y exit, fixture up": (cf([0.4, 0.3, 0.35], UP), cf([0, 0, 1.0], SIDE_Y, UP)),
    "3-D: y exit, fixture along -x": (
        cf([0.5, 0.4, 0.3], (-1, 0, 0)),
        cf([0, 0, 0.9], SIDE_Y, UP),
    ),
}


def richardson(ws: np.ndarray) -> tuple[np.ndarray, float]:
    """Limit and observed order from the last three of a sequence halving the segment length.

    Parameters
    ----------
    ws : ndarray (k, d), k >= 3
        The quantity (e.g. a force vector) at n, 2n, 4n, ... segments.

    Returns
    -------
    limit : ndarray (d,)
    order : float
        Observed order p (unclipped; nan when the last difference is zero).
    """
    d1 = np.linalg.norm(ws[-2] - ws[-3])
    d2 = np.linalg.norm(ws[-1] - ws[-2])
    p = float(np.log2(d1 / d2)) if d2 > 0 and d1 > 0 else float("nan")
    pc = float(np.clip(p, 1.0, 4.0)) if np.isfinite(p) else 2.0
    return ws[-1] + (ws[-1] - ws[-2]) / (2**pc - 1), p


def study(pose: Pose, ns: list[int], order: str, impedance: float) -> dict:
    """Gripper wrenches (len(ns), 6) and solve times (s) of one pose and hinge order."""
    fix, grip = pose
    ws, ts = [], []
    for n in ns:
        t0 = time.perf_counter()
        sol = static_wrench(
            replace(CableSpec(), n_segments=n),
            fix,
            grip,
            tol=1e-7,
            max_steps=100000,
            hinge_order=order,
            weld_impedance=impedance,
        )
        ts.append(time.perf_counter() - t0)
        ws.append(sol.gripper_wrench)
    return {"w": np.array(ws), "t": ts}


def report(name: str, ns: list[int], res: dict) -> None:
    """Print one pose's errors against the extrapolated limit and the observed orders."""
    w = res["w"]
    f_lim, pf = richardson(w[:, :3])
    t_lim, pt = richardson(w[:, 3:])
    ef = [100 * np.linalg.norm(f - f_lim) / np.linalg.norm(f_lim) for f in w[:, :3]]
    et = [100 * np.linalg.norm(t - t_lim) / np.linalg.norm(t_lim) for t in w[:, 3:]]
    print(
        f"  {name:34s} F err % {' '.join(f'{e:6.3f}' for e in ef)}  p_F {pf:4.2f} | "
        f"T err % {' '.join(f'{e:6.3f}' for e in et)}  p_T {pt:4.2f} | "
        f"|F_inf| {np.linalg.norm(f_lim):.4f} N  solve {sum(res['t']):5.1f} s"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[25, 50, 100, 200])
    ap.add_argument("--orders", nargs="+", default=list(HINGE_ORDERS), choices=HINGE_ORDERS)
    ap.add_argument("--poses", default="all", choices=("all", "planar", "3d"))
    ap.add_argument("--weld-impedance", type=float, default=STATIC_WELD_IMPEDANCE)
    args = ap.parse_args()
    if len(args.n) < 3 or any(b != 2 * a for a, b in zip(args.n, args.n[1:], strict=False)):
        raise SystemExit("--n needs at least three segment counts, each twice the previous")
    poses = {
        **(PLANAR if args.poses != "3d" else {}),
        **(NONPLANAR if args.poses != "planar" else {}),
    }
    print(
        f"static gripper wrench vs the Richardson limit, n = {args.n}, "
        f"weld impedance {args.weld_impedance}, errors in % per n"
    )
    for order in args.orders:
        print(f"hinge_order = {order!r}")
        for name, pose in poses.items():
            report(name, args.n, study(pose, args.n, order, args.weld_impedance))


if __name__ == "__main__":
    main()

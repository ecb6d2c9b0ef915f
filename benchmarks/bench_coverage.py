"""Coverage of the trajectory generator (no physics): tilt, speed and IK discards per family.

Draws the joint references of ``--episodes`` episodes of the default configuration exactly as
``run_episode`` does (``cablefx.sim.episode.episode_trajectory``: the family by weight, the
speed log-uniform, up to ``ATTEMPTS`` draws when a path leaves the reach) and, for comparison,
of the legacy generator (chaotic only, tilt read from the orbit). Prints per generator and
family: first-try failures, discarded episodes, the tilt range and |corr(tilt x, tilt y)|, the
share of frames tilted beyond 15 and 20 deg, and the clamp speed distribution (forward
kinematics every 20 ms, as the 20 Hz recording).

    python benchmarks/bench_coverage.py [--episodes 150] [--duration 25]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cablefx.config.errors import SimulationError
from cablefx.robot.kinematics import fk_batch, flange_to_clamp
from cablefx.sim import episode as ep
from cablefx.sim.config import SimConfig
from cablefx.sim.orientation import tool_angles


def _sample(config: SimConfig, n: int, first_try: dict) -> dict[str, dict]:
    out: dict[str, dict] = {}
    real = ep.ATTEMPTS
    for i in range(n):
        try:
            tr, _, _, attempts = ep.episode_trajectory(config, i)
        except SimulationError:
            out.setdefault("discarded", {"n": 0})["n"] += 1
            continue
        fam = tr.motion["family"]
        d = out.setdefault(fam, {"ang": [], "speed": [], "retried": 0, "n": 0, "scale": []})
        d["n"] += 1
        d["retried"] += attempts > 1
        d["scale"].append(tr.time_scale)
        pose = fk_batch(tr.q[::20]) @ flange_to_clamp()
        d["ang"].append(np.degrees(tool_angles(pose[:, :3, :3])))
        d["speed"].append(np.linalg.norm(np.diff(pose[:, :3, 3], axis=0), axis=1) / 0.02)
    first_try["attempts"] = real
    return out


def _report(name: str, res: dict[str, dict], n: int) -> None:
    print(f"\n== {name}: {n} episodes, {res.get('discarded', {'n': 0})['n']} discarded")
    all_ang = []
    for fam, d in sorted(res.items()):
        if fam == "discarded":
            continue
        a, v = np.vstack(d["ang"]), np.concatenate(d["speed"])
        all_ang.append(a)
        r = np.corrcoef(a[:, 0], a[:, 1])[0, 1]
        print(
            f"{fam:15s} n={d['n']:3d} retried={d['retried']:2d} "
            f"tilt x [{a[:, 0].min():6.1f},{a[:, 0].max():5.1f}] y [{a[:, 1].min():6.1f},"
            f"{a[:, 1].max():5.1f}] yaw [{a[:, 2].min():6.1f},{a[:, 2].max():5.1f}] deg "
            f"r={r:+.3f} | speed mean {v.mean():.3f} p5 {np.percentile(v, 5):.3f} "
            f"p50 {np.median(v):.3f} p95 {np.percentile(v, 95):.3f} m/s, "
            f"<1 cm/s {100 * (v < 0.01).mean():.0f} %, max slow-down {max(d['scale']):.2f}"
        )
    a = np.vstack(all_ang)
    r = np.corrcoef(a[:, 0], a[:, 1])[0, 1]
    beyond = {t: 100 * (np.abs(a[:, :2]) > t).mean(axis=0) for t in (10, 15, 20)}
    print(
        f"all: corr(tilt x, tilt y) = {r:+.3f}; frames with |tilt x|, |tilt y| > 10 deg: "
        f"{beyond[10][0]:.0f} %, {beyond[10][1]:.0f} %; > 15 deg: {beyond[15][0]:.0f} %, "
        f"{beyond[15][1]:.0f} %; > 20 deg: {beyond[20][0]:.1f} %, {beyond[20][1]:.1f} %"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=150)
    ap.add_argument("--duration", type=float, default=25.0)
    args = ap.parse_args()
    new = SimConfig(n_episodes=args.episodes, episode_duration=args.duration, seed=7)
    old = SimConfig.from_dict(
        {**new.to_dict(), "trajectory": {"tilt": 0.35}, "sim": new.to_dict()["sim"]}
    )
    for name, cfg in (("new (default mix)", new), ("legacy (chaotic, orbit tilt)", old)):
        t0 = time.perf_counter()
        res = _sample(cfg, args.episodes, {})
        wall = time.perf_counter() - t0
        _report(name, res, args.episodes)
        print(f"trajectory build: {1000 * wall / args.episodes:.0f} ms per episode (with FK)")


if __name__ == "__main__":
    main()

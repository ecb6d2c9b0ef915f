"""Mirror images (cablefx.data.mirror): the two measurements behind docs/trajectories.md,
"Mirror images as training data".

    python benchmarks/bench_mirror.py physics DATA [EPISODES]
    python benchmarks/bench_mirror.py model RUN DATA

``physics``: a bare clamp (no robot) driven along each of the first EPISODES (default 2)
training episodes' recorded clamp path (the 20 Hz record interpolated to the physics rate)
and along its mirror image, the fixture as the episode drew it (mirrored with the start);
prints the mirrored run's force difference (mirrored back) per time window, beside the
difference a 1e-7 m fixture offset makes (the numerical noise floor).

``model``: a trained run on every episode of DATA and on their mirror images, through the
real-time path (``CableEffectEstimator.predict`` on each episode as a sequence, with its
times, twist and orientation); prints the force / torque error ratios overall and per
window of the episode time.
"""

from __future__ import annotations

import sys

import mujoco
import numpy as np

from cablefx.data import load_dataset
from cablefx.data.mirror import mirror_episode
from cablefx.sim.config import get_preset
from cablefx.sim.episode import fixture_pose
from cablefx.sim.scene import Scene

M = np.diag([1.0, -1.0, 1.0])
WINDOWS_FRAMES = ((0, 10), (10, 40), (40, 100), (100, 180), (180, 250))
WINDOWS_S = ((0, 2), (2, 5), (5, np.inf))


def _poses(ep: dict, every: int) -> list[np.ndarray]:
    """Physics-rate clamp poses: positions lerped, quaternions lerped and normalised."""
    n = len(ep["clamp_pos"])
    tk, tf = np.arange(n * every) / every, np.arange(n)
    pos = np.stack([np.interp(tk, tf, ep["clamp_pos"][:, j]) for j in range(3)], axis=1)
    q = np.stack([np.interp(tk, tf, ep["clamp_quat"][:, j]) for j in range(4)], axis=1)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    out = []
    for p, qq in zip(pos, q, strict=True):
        t, r = np.eye(4), np.zeros(9)
        mujoco.mju_quat2Mat(r, qq)
        t[:3, :3], t[:3, 3] = r.reshape(3, 3), p
        out.append(t)
    return out


def _mirrored(pose: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = M @ pose[:3, :3] @ M, M @ pose[:3, 3]
    return t


def _drive(scene: Scene, poses: list, fixture_pos, twist: float, settle: int, every: int):
    """Cable wrenches (frames, 6) along ``poses`` after ``settle`` steps at the first one."""
    m, d = scene.model, scene.data
    mujoco.mj_resetData(m, d)
    scene.set_clamp_pose(poses[0])
    mujoco.mj_kinematics(m, d)
    scene.set_fixture_pose(fixture_pose(scene, np.asarray(fixture_pos), twist))
    scene.shape_cable()
    scene.step(settle)
    return scene.follow_clamp(poses, every)


def physics(data: str, episodes: int = 2) -> None:
    cfg = get_preset("quick")
    ds = load_dataset(data, features=["time", "clamp_pos", "clamp_quat", "wrench"])
    scene = Scene(cfg.cable, cfg.sim, robot=None)
    every, settle = cfg.sim.steps_per_record, int(round(cfg.sim.settle_time / cfg.sim.timestep))
    for i in range(episodes):
        ep, meta = ds.train[i], ds.episode_meta[ds.train_index[i]]
        poses, fix = _poses(ep, every), np.asarray(meta["fixture_position"])
        tw = float(meta["fixture_twist"])
        w = _drive(scene, poses, fix, tw, settle, every)
        wm = _drive(scene, [_mirrored(p) for p in poses], M @ fix, -tw, settle, every)
        w2 = _drive(scene, poses, fix + 1e-7, tw, settle, every)
        back = mirror_episode({"wrench": wm})["wrench"]
        for a, b in WINDOWS_FRAMES:
            dm = np.linalg.norm(back[a:b, :3] - w[a:b, :3], axis=1).mean()
            dp = np.linalg.norm(w2[a:b, :3] - w[a:b, :3], axis=1).mean()
            print(f"episode {i} frames {a}-{b}: mirror {dm:.2e} N, 1e-7 m offset {dp:.2e} N")


def model(run: str, data: str) -> None:
    from cablefx.estimator import CableEffectEstimator
    from cablefx.models.metrics import error_ratio

    est = CableEffectEstimator.load(run)
    feats = ["time", "node_pos", "node_vel", "wrench", "clamp_twist", "clamp_quat", "clamp_pos"]
    ds = load_dataset(data, features=feats)
    nodes = list(est.node_indices)
    for tag, f in (("as recorded", lambda e: e), ("mirror image", mirror_episode)):
        ys, ps, ts = [], [], []
        for ep in [*ds.train, *ds.val]:
            e = f(ep)
            est.reset()
            ps.append(est.predict(e["node_pos"][:, nodes], times=e["time"],
                                  twist=e["clamp_twist"], orientation=e["clamp_quat"]))  # fmt: skip
            ys.append(e["wrench"])
            ts.append(e["time"] - e["time"][0])
        y, p, t = np.concatenate(ys), np.concatenate(ps), np.concatenate(ts)
        rows = [f"all {error_ratio(y, p)[0]:.4f} / {error_ratio(y, p)[1]:.4f}"]
        for a, b in WINDOWS_S:
            k = (t >= a) & (t < b)
            fr, tr = error_ratio(y[k], p[k])
            rows.append(f"{a}-{b} s {fr:.4f} / {tr:.4f}")
        print(f"{tag}: force / torque error ratio " + "; ".join(rows), flush=True)


if __name__ == "__main__":
    args = sys.argv[1:]
    if len(args) >= 2 and args[0] == "physics":
        physics(args[1], int(args[2]) if len(args) > 2 else 2)
    elif len(args) == 3 and args[0] == "model":
        model(args[1], args[2])
    else:
        sys.exit(__doc__)

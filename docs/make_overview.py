"""Make docs/img/overview.png: a settled cable between the gripper and the fixture (the real
static solver of ``cablefx.sim``), its configured feature points and the wrench on the gripper,
beside the estimation and control chain.

Usage: ``python docs/make_overview.py [--feature-config results/configure/feature_config.json]``
(without one, the points are placed by Algorithm 1's placement rule with an even split).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cablefx.config import CableSpec  # noqa: E402
from cablefx.representation import place_points  # noqa: E402
from cablefx.sim.static import static_wrench  # noqa: E402


def pose(origin, x_axis) -> np.ndarray:
    """4x4 pose whose +x axis is ``x_axis`` (the direction the cable leaves the clamp)."""
    x = np.asarray(x_axis, float) / np.linalg.norm(x_axis)
    y = np.cross([0.0, 1.0, 0.0] if abs(x[1]) < 0.9 else [1.0, 0.0, 0.0], x)
    y = np.cross(x, np.cross(y, x))
    y /= np.linalg.norm(y)
    t = np.eye(4)
    t[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    t[:3, 3] = origin
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--feature-config", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "img" / "overview.png")
    args = ap.parse_args()

    spec = CableSpec()
    gripper = np.array([0.55, 0.0, 0.30])
    fixture = np.array([0.25, 0.0, -0.30])
    sol = static_wrench(spec, pose(fixture, [0, 0, 1]), pose(gripper, [0.3, 0, -1]))
    nodes = np.asarray(sol.nodes)
    if np.linalg.norm(nodes[0] - gripper) > np.linalg.norm(nodes[-1] - gripper):
        nodes = nodes[::-1]  # node 0 at the gripper, as in the data sets
    if args.feature_config and args.feature_config.is_file():
        idx = json.loads(args.feature_config.read_text())["node_indices"]
        how = "Algorithm 1 (from the reproduce run)"
    else:
        idx, _ = place_points(len(nodes), 10, 0.5)
        how = "Algorithm 1's placement, even split"
    f = np.asarray(sol.gripper_wrench[:3])

    fig, (ax, bx) = plt.subplots(
        1, 2, figsize=(10, 4.6), dpi=100, gridspec_kw={"width_ratios": [1.1, 1]}
    )
    ax.plot(nodes[:, 0], nodes[:, 2], "-", color="0.35", lw=3, zorder=1, label="cable (51 nodes)")
    ax.scatter(nodes[:, 0], nodes[:, 2], s=6, color="0.6", zorder=2)
    ax.scatter(
        nodes[idx, 0],
        nodes[idx, 2],
        s=60,
        color="tab:red",
        zorder=3,
        label=f"{len(idx)} feature points ({how})",
    )
    ax.add_patch(plt.Rectangle((gripper[0] - 0.04, gripper[2]), 0.08, 0.07, color="tab:blue"))
    ax.text(gripper[0] + 0.05, gripper[2] + 0.04, "UR5e gripper", color="tab:blue")
    ax.add_patch(
        plt.Rectangle((fixture[0] - 0.05, fixture[2] - 0.05), 0.1, 0.05, color="tab:green")
    )
    ax.text(fixture[0] + 0.06, fixture[2] - 0.04, "fixture", color="tab:green")
    scale = 0.25 / max(np.linalg.norm(f[[0, 2]]), 1e-9)
    ax.annotate(
        "",
        xy=(gripper[0] + scale * f[0], gripper[2] + scale * f[2]),
        xytext=(gripper[0], gripper[2]),
        arrowprops={"arrowstyle": "-|>", "color": "tab:orange", "lw": 2.5},
    )
    ax.text(
        gripper[0] + scale * f[0] + 0.02,
        gripper[2] + scale * f[2],
        f"cable force on gripper\n|F| = {np.linalg.norm(f):.1f} N",
        color="tab:orange",
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m)")
    ax.set_title(f"{spec.length:g} m, {spec.mass:g} kg cable settled in MuJoCo", fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_ylim(-0.4, 0.55)
    ax.set_xlim(0.0, 1.0)

    bx.axis("off")
    steps = [
        ("camera / simulator", "positions of the m feature points, 20 Hz"),
        ("representation", "RF / FM / EFM (+ velocities, Eq. 4 for missing points)"),
        ("cable effect model", "RCEN (or PLSR, MLP, CNN, bi-LSTM)"),
        ("wrench F_p", "[F, T] the cable exerts on the gripper"),
        ("DRSMC controller", "feedforward τ = Jᵀ F_p at 1 kHz"),
    ]
    for k, (head, sub) in enumerate(steps):
        y = 0.9 - k * 0.2
        bx.text(
            0.5,
            y,
            head,
            ha="center",
            fontsize=11,
            weight="bold",
            bbox={"boxstyle": "round", "fc": "#eef2f6", "ec": "#345"},
        )
        bx.text(0.5, y - 0.06, sub, ha="center", fontsize=8)
        if k:
            bx.annotate(
                "", xy=(0.5, y + 0.045), xytext=(0.5, y + 0.115), arrowprops={"arrowstyle": "-|>"}
            )
    bx.set_xlim(0, 1)
    bx.set_ylim(0, 1)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(f"wrote {args.out} ({args.out.stat().st_size // 1024} KB)")


if __name__ == "__main__":
    main()

"""Coverage summary of a data set: what motions it holds (``meta/stats.json["coverage"]``).

Histograms on fixed bin edges (so that they add up one episode at a time) of the clamp speed
and acceleration,
the tool tilt about world x and y and its yaw, the clamp position and the fixture position,
plus the episodes per motion family; :func:`plot_coverage` draws them for the report and
:func:`coverage_result` gives a stage-style table. See docs/trajectories.md, "Coverage".
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import DataError

#: Bin edges: speed m/s, acceleration m/s², angles deg, positions m (robot base frame).
EDGES: dict[str, np.ndarray] = {
    "speed_m_s": np.linspace(0.0, 2.0, 41),
    # the clamp's acceleration: what a small workspace region changes at a given speed
    "clamp_acc_m_s2": np.linspace(0.0, 20.0, 41),
    "tilt_x_deg": np.linspace(-30.0, 30.0, 31),
    "tilt_y_deg": np.linspace(-30.0, 30.0, 31),
    "yaw_deg": np.linspace(-30.0, 30.0, 31),
    "clamp_x_m": np.linspace(0.0, 1.0, 26),
    "clamp_y_m": np.linspace(-0.8, 0.8, 33),
    "clamp_z_m": np.linspace(-0.2, 0.8, 26),
    "fixture_x_m": np.linspace(0.0, 0.8, 33),
    "fixture_y_m": np.linspace(-0.4, 0.4, 33),
    "fixture_z_m": np.linspace(-0.6, 0.0, 25),
}


def clamp_motion(times: np.ndarray, twist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Clamp speed and acceleration magnitude per frame from its twist.

    Parameters
    ----------
    times : ndarray, shape (N,)
        Frame times, s.
    twist : ndarray, shape (N, 6)
        Clamp twist (linear m/s first, then angular rad/s), world frame.

    Returns
    -------
    speed, accel : ndarray, shape (N,)
        ‖v‖ (m/s) and ‖dv/dt‖ (m/s², second-order central differences, one-sided at the
        ends; 0 for a single frame).
    """
    v = np.asarray(twist, dtype=float)[:, :3]
    t = np.asarray(times, dtype=float)
    if len(t) < 2:
        return np.linalg.norm(v, axis=1), np.zeros(len(t))
    return np.linalg.norm(v, axis=1), np.linalg.norm(np.gradient(v, t, axis=0), axis=1)


def _quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (K, 3, 3) of unit quaternions (K, 4), MuJoCo order (w, x, y, z)."""
    w, x, y, z = (q[:, k] for k in range(4))
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )


class CoverageStats:
    """Histogram accumulator over episodes (frames for the clamp, episodes for the fixture)."""

    def __init__(self) -> None:
        self.counts = {k: np.zeros(len(e) - 1, dtype=np.int64) for k, e in EDGES.items()}
        self.outside = dict.fromkeys(EDGES, 0)
        self.families: dict[str, int] = {}
        self.tilts: list[np.ndarray] = []  # subsampled (tilt x, tilt y) for the correlation

    def _add(self, key: str, values: np.ndarray) -> None:
        values = np.asarray(values, dtype=float).ravel()
        c, _ = np.histogram(values, EDGES[key])
        self.counts[key] += c
        self.outside[key] += int(len(values) - c.sum())

    def update(self, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any] | None) -> None:
        """Add one episode: its arrays (``clamp_twist``, ``clamp_quat``, ``clamp_pos``; ``time``
        for the acceleration, which is left out without it) and the
        ``meta`` of its episodes.jsonl record (``fixture_position``, ``motion``)."""
        from cablefx.sim.orientation import tool_angles

        v = np.asarray(arrays["clamp_twist"], dtype=float)[:, :3]
        self._add("speed_m_s", np.linalg.norm(v, axis=1))
        t = np.asarray(arrays.get("time", ()), dtype=float)
        if len(t) == len(v) >= 2 and np.all(np.diff(t) > 0):
            self._add("clamp_acc_m_s2", clamp_motion(t, arrays["clamp_twist"])[1])
        ang = np.degrees(tool_angles(_quat_to_rot(np.asarray(arrays["clamp_quat"], float))))
        for k, name in enumerate(("tilt_x_deg", "tilt_y_deg", "yaw_deg")):
            self._add(name, ang[:, k])
        self.tilts.append(ang[::10, :2])
        pos = np.asarray(arrays["clamp_pos"], dtype=float)
        for k, ax in enumerate("xyz"):
            self._add(f"clamp_{ax}_m", pos[:, k])
        meta = meta or {}
        fixture = meta.get("fixture_position", meta.get("fixture_pos"))
        if fixture is not None and len(fixture) == 3:
            for k, ax in enumerate("xyz"):
                self._add(f"fixture_{ax}_m", [fixture[k]])
        family = (meta.get("motion") or {}).get("family", "unrecorded")
        self.families[family] = self.families.get(family, 0) + 1

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: per quantity ``edges``, ``counts``, ``outside``; ``families``;
        ``tilt_xy_correlation`` (Pearson r of the tilts about x and y, frames)."""
        t = np.vstack(self.tilts) if self.tilts else np.zeros((0, 2))
        r = None
        if len(t) > 2 and t.std(axis=0).min() > 0:
            r = float(np.corrcoef(t[:, 0], t[:, 1])[0, 1])
        return {
            "histograms": {
                k: {
                    "edges": EDGES[k].tolist(),
                    "counts": self.counts[k].tolist(),
                    "outside": self.outside[k],
                }
                for k in EDGES
            },
            "families": dict(sorted(self.families.items())),
            "tilt_xy_correlation": r,
        }


def _coverage_of(stats_or_dir: Any) -> dict[str, Any]:
    if isinstance(stats_or_dir, (str, Path)):
        from cablefx.data.format import STATS_PATH, read_json

        stats_or_dir = read_json(Path(stats_or_dir) / STATS_PATH, "data set statistics")
    cov = stats_or_dir.get("coverage", stats_or_dir) if isinstance(stats_or_dir, dict) else None
    if not isinstance(cov, dict) or "histograms" not in cov:
        raise DataError("no coverage summary (made before coverage histograms existed?)")
    return cov


def coverage_result(stats_or_dir: Any) -> dict[str, Any]:
    """A stage-style table of the coverage: per quantity its 5th/50th/95th percentile (read off
    the histogram, so to within one bin: 0.05 m/s, 2°, 0.025-0.05 m).

    Parameters
    ----------
    stats_or_dir : dict or path
        ``meta/stats.json`` content (or its ``coverage``), or the data set directory.

    Returns
    -------
    dict
        ``columns``, ``rows`` ([quantity, p5, p50, p95, samples]), ``metrics``
        (``tilt_xy_correlation``, episodes per family).
    """
    cov = _coverage_of(stats_or_dir)
    rows = []
    for key, h in cov["histograms"].items():
        counts, edges = np.asarray(h["counts"], float), np.asarray(h["edges"], float)
        if counts.sum() == 0:
            continue
        cdf = np.concatenate([[0.0], np.cumsum(counts) / counts.sum()])
        pct = [float(np.interp(p, cdf, edges)) for p in (0.05, 0.5, 0.95)]
        rows.append([key, *pct, int(counts.sum())])
    metrics = {"tilt_xy_correlation": cov.get("tilt_xy_correlation")}
    metrics.update({f"episodes_{k}": v for k, v in cov.get("families", {}).items()})
    columns = ["quantity", "p5", "p50", "p95", "samples"]
    return {"columns": columns, "rows": rows, "metrics": metrics}


def _label(key: str) -> str:
    """'speed_m_s' -> 'speed (m/s)', 'tilt_x_deg' -> 'tilt x (°)', 'clamp_x_m' -> 'clamp x (m)'."""
    for suffix, unit in (("_m_s2", "m/s²"), ("_m_s", "m/s"), ("_deg", "°"), ("_m", "m")):
        if key.endswith(suffix):
            return f"{key[: -len(suffix)].replace('_', ' ')} ({unit})"
    return key.replace("_", " ")


def plot_coverage(stats_or_dir: Any, path: str | Path) -> Path:
    """Draw the coverage histograms (speed, tilts, yaw, clamp and fixture position) as a PNG.

    Parameters
    ----------
    stats_or_dir : dict or path
        As :func:`coverage_result`.
    path : path
        PNG to write.

    Returns
    -------
    Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cov = _coverage_of(stats_or_dir)
    keys = list(cov["histograms"])
    fig, axes = plt.subplots(2, (len(keys) + 1) // 2, figsize=(16, 5.5))
    for ax, key in zip(axes.ravel(), keys, strict=False):
        h = cov["histograms"][key]
        e = np.asarray(h["edges"])
        ax.stairs(h["counts"], e, fill=True, alpha=0.7)
        ax.set_xlabel(_label(key))
        ax.set_yticks([])
    fam = ", ".join(f"{k} {v}" for k, v in cov.get("families", {}).items())
    r = cov.get("tilt_xy_correlation")
    fig.suptitle(
        f"Data coverage (episodes: {fam}; corr(tilt x, tilt y) = {r:.2f})"
        if r is not None
        else f"Data coverage (episodes: {fam})"
    )
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path

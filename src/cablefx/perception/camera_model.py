"""A statistical camera: what rendered frames deliver, fitted once, applied to any data set.

Rendering every frame of a training set costs ~0.5 s per record on the 2 cores; the camera's
effect on the feature points is, to first order, a function of a few things the data set
already knows. :class:`CameraModel` fits, from ``simulate --camera`` episodes
(docs/perception.md, "Camera measurement model"):

* **frame timing**: the frame period, the phase of the frame clock and the lag from a frame's
  mid-exposure time to the first record that can report it (the frame's age);
* **dropout** probability per bin of point speed (m/s) and view angle;
* **position error** ``|camera_pos − camera_true_pos|`` per bin, as 21 quantiles (mm), applied
  in a uniformly random direction.

The *view angle* is a proxy computable from the node positions alone (the cube's roll is not
recorded): ``c = |cos|`` of the angle between the line of sight and the cable's tangent at the
node. The lateral faces are parallel to the tangent, so ``c → 1`` means every marker is seen
edge-on and ``c → 0`` that the best face is within 45° of frontal.

:meth:`CameraModel.apply` turns an episode's true node states into camera-like columns
(``camera_time``, ``camera_pos``), which ``load_dataset(camera_model=...)`` then treats exactly
as a rendered episode's. Plain NumPy; JSON through the one writer, validated when read.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import ConfigError, DataError

FORMAT = "cablefx.camera_model"
#: Bin edges of the point speed, m/s (the last bin is open).
SPEED_EDGES = (0.0, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0)
#: Bin edges of c = |cos(line of sight, cable tangent)| (1 = tangent along the line of sight).
VIEW_EDGES = (0.0, 0.25, 0.5, 0.75)
#: Quantile levels of the stored error distributions.
LEVELS = tuple(np.linspace(0.0, 1.0, 21).round(3).tolist())
#: Fewest detected samples for a bin's own error distribution (else its speed row's, else all).
MIN_SAMPLES = 30
#: Pseudo-counts pulling a bin's dropout rate towards its speed row's (sparse bins).
PRIOR_COUNT = 5.0


@dataclass(frozen=True)
class CameraModel:
    """A fitted camera measurement model (see the module docstring; fields are JSON-ready).

    Attributes
    ----------
    nodes : tuple of int
        The measured (cube) nodes.
    eye : tuple of float
        Camera position, world frame, m.
    period, phase, lag : float
        Frame period, s; frame mid-exposure times are ``phase + k · period``; a record at
        ``t`` reports the latest frame with ``mid + lag ≤ t``, s.
    speed_edges, view_edges : tuple of float
        Bin edges (m/s; ``|cos|``).
    dropout : tuple of tuple of float
        (n_speed, n_view) probability that a point is missing.
    error_mm : tuple of tuple of tuple of float
        (n_speed, n_view, len(LEVELS)) error quantiles, mm.
    counts : tuple of tuple of int
        (n_speed, n_view) samples the bin was fitted from.
    """

    nodes: tuple[int, ...]
    eye: tuple[float, float, float]
    period: float
    phase: float
    lag: float
    speed_edges: tuple[float, ...]
    view_edges: tuple[float, ...]
    dropout: tuple[tuple[float, ...], ...]
    error_mm: tuple[tuple[tuple[float, ...], ...], ...]
    counts: tuple[tuple[int, ...], ...]

    def __post_init__(self) -> None:
        ns, nv = len(self.speed_edges), len(self.view_edges)
        drop, err = np.asarray(self.dropout, float), np.asarray(self.error_mm, float)
        if drop.shape != (ns, nv) or err.shape != (ns, nv, len(LEVELS)):
            raise ConfigError(
                f"camera model tables must be ({ns}, {nv}) and ({ns}, {nv}, {len(LEVELS)}), got "
                f"{drop.shape} and {err.shape}"
            )
        if not (np.isfinite(drop).all() and ((drop >= 0) & (drop <= 1)).all()):
            raise ConfigError("camera model dropout rates must be probabilities in [0, 1]")
        if not (np.isfinite(err).all() and (err >= 0).all() and (np.diff(err, axis=-1) >= 0).all()):
            raise ConfigError("camera model error quantiles must be finite, >= 0 and increasing")
        for name in ("period", "lag"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigError(f"camera model {name} must be a finite time >= 0 s, got {v!r}")
        if not self.period > 0 or not math.isfinite(self.phase):
            raise ConfigError("camera model period must be > 0 s and its phase finite")
        if len(self.nodes) < 1 or len(self.eye) != 3:
            raise ConfigError("camera model needs its measured nodes and a 3-D eye position")

    # Persistence -----------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict, with the format tag."""
        return {"format": FORMAT, **asdict(self)}

    @classmethod
    def from_dict(cls, d: Any) -> CameraModel:
        """Validated model from :meth:`to_dict`'s dict (ConfigError naming the problem)."""
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise ConfigError(f"not a camera model (format {FORMAT!r} expected)")
        fields = set(cls.__dataclass_fields__)
        body = {k: v for k, v in d.items() if k != "format"}
        if set(body) != fields:
            raise ConfigError(
                f"camera model fields differ: missing {sorted(fields - set(body))}, "
                f"unknown {sorted(set(body) - fields)}"
            )
        try:
            return cls(
                nodes=tuple(int(i) for i in body["nodes"]),
                eye=tuple(float(x) for x in body["eye"]),
                period=float(body["period"]),
                phase=float(body["phase"]),
                lag=float(body["lag"]),
                speed_edges=tuple(float(x) for x in body["speed_edges"]),
                view_edges=tuple(float(x) for x in body["view_edges"]),
                dropout=tuple(tuple(float(x) for x in r) for r in body["dropout"]),
                error_mm=tuple(
                    tuple(tuple(float(x) for x in c) for c in r) for r in body["error_mm"]
                ),
                counts=tuple(tuple(int(x) for x in r) for r in body["counts"]),
            )
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"camera model has an ill-typed field: {exc}") from None

    def save(self, path: str | Path) -> Path:
        """Write atomically as JSON (the one JSON writer); returns the path."""
        from cablefx.config.jsonio import write_json

        return write_json(Path(path), self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> CameraModel:
        """Read and validate a saved model (ConfigError naming the file when it is not one)."""
        import json

        p = Path(path)
        try:
            d = json.loads(p.read_text())
        except (OSError, UnicodeDecodeError, ValueError) as exc:
            raise ConfigError(f"{p}: cannot read a camera model: {exc}") from None
        try:
            return cls.from_dict(d)
        except ConfigError as exc:
            raise ConfigError(f"{p}: {exc}") from None

    # Apply -----------------------------------------------------------------------------------
    def frame_times(self, t: np.ndarray) -> np.ndarray:
        """(T,) mid-exposure time of the frame each record at ``t`` (s) reports; NaN before
        the first frame (a frame reported before the records start is not invented)."""
        t = np.asarray(t, dtype=float)
        k = np.floor((t - self.lag - self.phase) / self.period + 1e-9)
        ct = self.phase + k * self.period
        return np.where(ct >= t[0] - self.period - self.lag, ct, np.nan) if len(t) else ct

    def apply(self, ep: dict[str, np.ndarray], rng: np.random.Generator) -> None:
        """Add camera-like ``camera_time`` (T,) s and ``camera_pos`` (T, M, 3) m to ``ep``.

        Needs ``time`` (T,) s, ``node_pos`` (T, N, 3) m and ``node_vel`` (T, N, 3) m/s (true
        states); the positions are interpolated to each frame's time, then dropped or
        displaced as the bins of the frame's point speed and view angle say. Records that
        report the same frame get the same measurement.
        """
        t, pos, vel = ep["time"], ep["node_pos"], ep["node_vel"]
        if max(self.nodes) >= pos.shape[1]:
            raise DataError(
                f"camera model measures nodes {self.nodes}; the data has {pos.shape[1]}"
            )
        ct = self.frame_times(t)
        uniq, inv = np.unique(np.where(np.isfinite(ct), ct, -np.inf), return_inverse=True)
        idx = list(self.nodes)
        truth = _interp(t, pos, uniq)  # (F, N, 3) at the frame times
        speed = np.linalg.norm(_interp(t, vel, uniq)[:, idx], axis=-1)
        view = _view(truth, idx, np.asarray(self.eye))
        si, vi = _bin(speed, self.speed_edges), _bin(view, self.view_edges)
        drop = np.asarray(self.dropout)[si, vi] > rng.random(si.shape)
        q = np.asarray(self.error_mm)[si, vi]  # (F, M, L)
        u = rng.random(si.shape) * (len(LEVELS) - 1)
        lo = np.floor(u).astype(int).clip(0, len(LEVELS) - 2)
        mag = np.take_along_axis(q, lo[..., None], -1)[..., 0] * (
            1 - (u - lo)
        ) + np.take_along_axis(q, lo[..., None] + 1, -1)[..., 0] * (u - lo)
        d = rng.standard_normal((*si.shape, 3))
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        meas = truth[:, idx] + 1e-3 * mag[..., None] * d
        meas[drop] = np.nan
        meas[~np.isfinite(uniq)] = np.nan
        ep["camera_time"] = np.where(np.isfinite(uniq), uniq, np.nan)[inv]
        ep["camera_pos"] = meas[inv]


def _interp(t: np.ndarray, x: np.ndarray, at: np.ndarray) -> np.ndarray:
    """(T, N, 3) samples at ``t`` → (F, N, 3) linearly interpolated at ``at`` (clamped)."""
    a = np.clip(np.where(np.isfinite(at), at, t[0]), t[0], t[-1])
    j = np.clip(np.searchsorted(t, a, side="right") - 1, 0, max(len(t) - 2, 0))
    if len(t) < 2:
        return x[np.zeros(len(a), dtype=int)]
    w = ((a - t[j]) / (t[j + 1] - t[j]))[:, None, None]
    return (1 - w) * x[j] + w * x[j + 1]


def _view(pos: np.ndarray, idx: list[int], eye: np.ndarray) -> np.ndarray:
    """(F, M) |cos| between the line of sight and the cable tangent at the nodes ``idx``."""
    n = pos.shape[1]
    lo = np.clip(np.asarray(idx) - 1, 0, n - 1)
    hi = np.clip(np.asarray(idx) + 1, 0, n - 1)
    tan = pos[:, hi] - pos[:, lo]
    ray = pos[:, idx] - eye
    num = np.abs((tan * ray).sum(-1))
    den = np.linalg.norm(tan, axis=-1) * np.linalg.norm(ray, axis=-1)
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)


def _bin(x: np.ndarray, edges: Sequence[float]) -> np.ndarray:
    return np.clip(np.searchsorted(np.asarray(edges), x, side="right") - 1, 0, len(edges) - 1)


# Fit -----------------------------------------------------------------------------------------
def samples(
    ep: dict[str, np.ndarray], nodes: Sequence[int], eye: Sequence[float], rows: Any = None
) -> dict[str, np.ndarray]:
    """Per (frame, point) samples of a rendered episode: speed, view, error (mm, NaN = missed).

    ``ep`` needs ``camera_time``, ``camera_pos``, ``camera_true_pos`` and the true ``time``,
    ``node_pos``, ``node_vel``; ``rows`` selects records (e.g. a held-out half). Each frame is
    counted once, however many records report it.
    """
    ct = np.asarray(ep["camera_time"], dtype=float)
    keep = np.isfinite(ct)
    if rows is not None:
        sel = np.zeros(len(ct), dtype=bool)
        sel[rows] = True
        keep &= sel
    _, first = np.unique(np.where(keep, ct, np.inf), return_index=True)
    first = first[keep[first]]
    idx = list(nodes)
    truth = ep["camera_true_pos"][first]
    at = ct[first]
    speed = np.linalg.norm(_interp(ep["time"], ep["node_vel"], at)[:, idx], axis=-1)
    view = _view(_interp(ep["time"], ep["node_pos"], at), idx, np.asarray(eye, float))
    err = 1e3 * np.linalg.norm(ep["camera_pos"][first] - truth, axis=-1)
    return {"speed": speed.ravel(), "view": view.ravel(), "error_mm": err.ravel()}


def fit(
    episodes: Sequence[dict[str, np.ndarray]],
    nodes: Sequence[int],
    eye: Sequence[float],
    rows: Sequence[Any] | None = None,
) -> CameraModel:
    """Fit a :class:`CameraModel` from rendered episodes (``simulate --camera``, true-state load).

    Parameters
    ----------
    episodes : sequence of dict
        See :func:`samples`.
    nodes : sequence of int
        The cube nodes (``Dataset.camera_nodes``).
    eye : sequence of float, shape (3,)
        Camera position, m (``info["camera"]["eye"]``).
    rows : sequence, optional
        Per episode, the records to fit on (default all).
    """
    if not episodes:
        raise DataError("fitting a camera model needs at least one rendered episode")
    rows = rows if rows is not None else [None] * len(episodes)
    s = [samples(ep, nodes, eye, r) for ep, r in zip(episodes, rows, strict=True)]
    speed, view, err = (np.concatenate([x[k] for x in s]) for k in ("speed", "view", "error_mm"))
    if len(err) == 0:
        raise DataError("the rendered episodes hold no camera frame to fit")
    period, phase, lag = _timing(episodes)
    si, vi = _bin(speed, SPEED_EDGES), _bin(view, VIEW_EDGES)
    drop, qs, counts = _tables(si, vi, err)
    return CameraModel(
        nodes=tuple(int(i) for i in nodes),
        eye=tuple(float(x) for x in eye),
        period=period,
        phase=phase,
        lag=lag,
        speed_edges=SPEED_EDGES,
        view_edges=VIEW_EDGES,
        dropout=tuple(tuple(r) for r in drop.tolist()),
        error_mm=tuple(tuple(tuple(c) for c in r) for r in qs.tolist()),
        counts=tuple(tuple(r) for r in counts.tolist()),
    )


def _timing(episodes: Sequence[dict[str, np.ndarray]]) -> tuple[float, float, float]:
    """Frame period, phase and lag (s) from the episodes' record and frame times."""
    steps, ages, cts = [], [], []
    for ep in episodes:
        ct, t = np.asarray(ep["camera_time"], float), np.asarray(ep["time"], float)
        ok = np.isfinite(ct)
        d = np.diff(np.unique(ct[ok]))
        steps.append(d[d > 1e-6])
        ages.append((t - ct)[ok])
        cts.append(ct[ok])
    step = np.concatenate(steps)
    if step.size == 0:
        raise DataError("the rendered episodes need two distinct frames for the frame period")
    # Records at another rate skip frames: every step is a whole number of periods; the
    # least-squares period over all steps, from the smallest recurring one.
    n = np.maximum(np.round(step / np.percentile(step, 5)), 1.0)
    period = float(step.sum() / n.sum())
    ct = np.concatenate(cts)
    # Circular mean of the frame times modulo the period (the phase wraps around).
    ang = 2 * np.pi * np.mod(ct, period) / period
    phase = float(np.mod(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()), 2 * np.pi))
    phase *= period / (2 * np.pi)
    return period, phase, float(max(np.concatenate(ages).min(), 0.0))


def _tables(si: np.ndarray, vi: np.ndarray, err: np.ndarray) -> tuple[np.ndarray, ...]:
    """Dropout (S, V), error quantiles (S, V, L) and counts (S, V), sparse bins pooled."""
    ns, nv = len(SPEED_EDGES), len(VIEW_EDGES)
    seen = np.isfinite(err)
    overall_drop = 1.0 - seen.mean()
    overall_q = np.quantile(err[seen], LEVELS) if seen.any() else np.zeros(len(LEVELS))
    drop, qs, counts = np.zeros((ns, nv)), np.zeros((ns, nv, len(LEVELS))), np.zeros((ns, nv), int)
    rows_q = _row_quantiles(si, err, seen, ns)
    for a in range(ns):
        row = si == a
        row_drop = (PRIOR_COUNT * overall_drop + (~seen[row]).sum()) / (PRIOR_COUNT + row.sum())
        row_q = rows_q[a] if rows_q[a] is not None else overall_q
        for b in range(nv):
            cell = row & (vi == b)
            counts[a, b] = int(cell.sum())
            drop[a, b] = (PRIOR_COUNT * row_drop + (~seen[cell]).sum()) / (PRIOR_COUNT + cell.sum())
            cell_seen = err[cell & seen]
            qs[a, b] = np.quantile(cell_seen, LEVELS) if len(cell_seen) >= MIN_SAMPLES else row_q
    return drop, np.maximum.accumulate(qs, axis=-1), counts


def _row_quantiles(si: np.ndarray, err: np.ndarray, seen: np.ndarray, ns: int) -> list:
    """Per speed row, the error quantiles of the row, else of the nearest row that has
    ``MIN_SAMPLES`` detections (ties: the faster, since the error grows with speed); None
    when no row has enough."""
    own = [
        np.quantile(err[(si == a) & seen], LEVELS)
        if ((si == a) & seen).sum() >= MIN_SAMPLES
        else None
        for a in range(ns)
    ]
    ok = [a for a in range(ns) if own[a] is not None]
    if not ok:
        return own
    return [own[min(ok, key=lambda b, a=a: (abs(b - a), -b))] for a in range(ns)]


def compare(
    model: CameraModel, episodes: Sequence[dict[str, np.ndarray]], rows: Sequence[Any], seed: int
) -> list[dict[str, float]]:
    """Rendered against modelled error distributions of held-out records, per speed bin.

    Returns
    -------
    list of dict
        Per speed bin with samples: ``speed_lo`` (m/s), ``n``, and for ``rendered`` and
        ``model``: missing rate and error mean / p50 / p95 (mm).
    """
    rng = np.random.default_rng(seed)
    real, synth = [], []
    for ep, r in zip(episodes, rows, strict=True):
        real.append(samples(ep, model.nodes, model.eye, r))
        fake = {k: ep[k] for k in ("time", "node_pos", "node_vel")}
        model.apply(fake, rng)
        fake["camera_true_pos"] = _interp(ep["time"], ep["node_pos"], fake["camera_time"])[
            :, list(model.nodes)
        ]
        synth.append(samples(fake, model.nodes, model.eye, r))
    out = []
    for a, lo in enumerate(model.speed_edges):
        row: dict[str, float] = {"speed_lo": lo}
        for name, s in (("rendered", real), ("model", synth)):
            sp = np.concatenate([x["speed"] for x in s])
            e = np.concatenate([x["error_mm"] for x in s])[_bin(sp, model.speed_edges) == a]
            ok = e[np.isfinite(e)]
            row[f"n_{name}"] = len(e)
            row[f"{name}_missing"] = float(1 - np.isfinite(e).mean()) if len(e) else math.nan
            for key, f in (("mean", np.mean), ("p50", np.median)):
                row[f"{name}_{key}_mm"] = float(f(ok)) if len(ok) else math.nan
            row[f"{name}_p95_mm"] = float(np.percentile(ok, 95)) if len(ok) else math.nan
        if row["n_rendered"]:
            out.append(row)
    return out

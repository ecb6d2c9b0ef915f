"""Algorithm 1: choose m feature points among the simulated cable's nodes.

PLSR per data segment -> informative nodes by VIP -> shares m0, m1 of those nodes in the gripper
half [0, L/2) and the clamp half [L/2, L] -> m points placed with those shares, evenly within each
half, first and last node always kept. Rules and reasons: ``docs/feature_config.md``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from sklearn.cross_decomposition import PLSRegression
from threadpoolctl import threadpool_limits

from cablefx.config.errors import ConfigError, DataError
from cablefx.config.jsonio import write_json

from ._checks import as_points, check_finite, check_int, check_positive

_FORMAT = "cablefx.feature_config/1"


def vip_scores(pls: PLSRegression) -> np.ndarray:
    """Variable importance in projection of a fitted PLSR model.

    ``VIP_j = sqrt(p * sum_a SS_a (w_ja / |w_a|)^2 / sum_a SS_a)`` with
    ``SS_a = |t_a|^2 |q_a|^2`` the response variance component a explains. The mean of VIP^2 over
    the p variables is 1, hence the usual threshold VIP > 1.

    Parameters
    ----------
    pls : PLSRegression
        A fitted model.

    Returns
    -------
    ndarray, shape (p,)
        One score per input column.
    """
    t, w, q = pls.x_scores_, pls.x_weights_, pls.y_loadings_
    ss = (t**2).sum(axis=0) * (q**2).sum(axis=0)
    wn = w / np.linalg.norm(w, axis=0, keepdims=True)
    return np.sqrt(w.shape[0] * (wn**2 @ ss) / ss.sum())


def node_vip(
    positions: np.ndarray, velocities: np.ndarray, wrench: np.ndarray, n_components: int = 5
) -> np.ndarray:
    """Node importance from one PLSR fit of the wrench on all nodes' positions and velocities.

    Parameters
    ----------
    positions, velocities : ndarray, shape (N, n_nodes, 3)
        Node positions (m) and velocities (m/s).
    wrench : ndarray, shape (N, 6)
        Force (N) and torque (N·m); PLSR standardises every column, so units do not matter.
    n_components : int
        PLS components.

    Returns
    -------
    ndarray, shape (n_nodes,)
        ``sqrt(mean VIP^2)`` over each node's six columns, so that the node scores also average
        to 1 in the mean-square sense and VIP > 1 keeps its meaning.
    """
    n, n_nodes, _ = positions.shape
    x = np.concatenate([positions, velocities], axis=-1).reshape(n, 6 * n_nodes)
    pls = PLSRegression(n_components=min(n_components, x.shape[1], n - 1), scale=True)
    pls.fit(x, wrench)
    vip = vip_scores(pls)
    return np.sqrt((vip.reshape(n_nodes, 6) ** 2).mean(axis=1))


def _segments(segments: int | np.ndarray, n: int) -> list[np.ndarray]:
    if isinstance(segments, (int, np.integer)) and not isinstance(segments, bool):
        k = check_int("segments", segments, 1)
        if n < 2 * k:
            raise DataError(f"{n} samples cannot be cut into {k} segments of at least 2 samples")
        return np.array_split(np.arange(n), k)
    labels = np.asarray(segments)
    if labels.shape != (n,):
        raise DataError(
            f"segment labels must be shaped ({n},) like the samples, got {labels.shape}"
        )
    return [np.flatnonzero(labels == u) for u in np.unique(labels)]


def place_points(n_nodes: int, m: int, m0: float) -> tuple[tuple[int, ...], tuple[int, int]]:
    """Steps 4-5 of Algorithm 1: m node indices with a share m0 of them in the gripper half.

    Half 0 holds the nodes with ``j / (n_nodes - 1) < 1/2``, half 1 the rest. Half 0 gets
    ``n0 = round(m * m0)`` points (at least 1, at most what fits), half 1 ``n1 = m - n0``. Targets
    are ``s = k d0`` (k = 0 .. n0-1) from the gripper with ``d0 = (1/2) / (n0 - 1/2)`` and
    ``s = 1 - k d1`` from the clamp likewise, so equal shares give ``linspace(0, 1, m)``; each
    target takes the nearest unused node of its half.

    Parameters
    ----------
    n_nodes : int
        Nodes of the discretised cable (n_segments + 1).
    m : int
        Points wanted, 2 <= m <= n_nodes.
    m0 : float
        Share of points in the gripper half, in [0, 1].

    Returns
    -------
    indices : tuple of int
        Sorted, unique, length m, containing 0 and n_nodes - 1.
    (n0, n1) : tuple of int
        Points in each half.
    """
    n_nodes = check_int("n_nodes", n_nodes, 2)
    m = check_int("m (feature points)", m, 2)
    if m > n_nodes:
        raise ConfigError(f"m = {m} feature points cannot be chosen among {n_nodes} nodes")
    if not 0.0 <= m0 <= 1.0:
        raise ConfigError(f"m0 must be a share in [0, 1], got {m0}")
    s = np.arange(n_nodes) / (n_nodes - 1)
    halves = [np.flatnonzero(s < 0.5), np.flatnonzero(s >= 0.5)]
    n0 = int(np.clip(np.floor(m * m0 + 0.5), 1, m - 1))
    n0 = int(np.clip(n0, m - len(halves[1]), len(halves[0])))
    counts = (n0, m - n0)
    chosen: list[int] = []
    for half, count, sign in ((halves[0], counts[0], 1), (halves[1], counts[1], -1)):
        d = 0.5 / (count - 0.5)
        free = list(half)
        for k in range(count):
            target = k * d if sign > 0 else 1.0 - k * d
            best = min(free, key=lambda j: abs(s[j] - target))
            free.remove(best)
            chosen.append(int(best))
    return tuple(sorted(chosen)), counts


@dataclass(frozen=True)
class FeatureConfig:
    """Result of Algorithm 1, saved as JSON beside the data or model that uses it.

    Attributes
    ----------
    node_indices : tuple of int
        The m chosen nodes, sorted, 0 (gripper) and n_nodes - 1 (clamp) included.
    n_nodes : int
        Nodes of the cable the data came from.
    length : float
        Cable length L, m.
    m0, m1 : float
        Average shares of informative nodes in [0, L/2) and [L/2, L].
    n_per_half : tuple of int
        Points placed in each half.
    segment_selections : tuple of tuple of int
        Informative nodes (VIP > threshold) of each segment.
    node_vip : tuple of float
        Node VIP averaged over the segments.
    settings : dict
        How it was computed (n_components, vip_threshold, segments, samples).
    """

    node_indices: tuple[int, ...]
    n_nodes: int
    length: float
    m0: float
    m1: float
    n_per_half: tuple[int, int]
    segment_selections: tuple[tuple[int, ...], ...]
    node_vip: tuple[float, ...]
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def m(self) -> int:
        """Number of feature points."""
        return len(self.node_indices)

    @property
    def arc_positions(self) -> np.ndarray:
        """Arc length of each chosen node from the gripper, m, shape (m,)."""
        return np.asarray(self.node_indices) / (self.n_nodes - 1) * self.length

    def select(self, nodes: np.ndarray) -> np.ndarray:
        """Pick the feature points out of node arrays shaped (..., n_nodes, 3)."""
        a = as_points("nodes", nodes, self.n_nodes)
        if a.shape[-2] != self.n_nodes:
            raise DataError(f"expected {self.n_nodes} nodes on axis -2, got shape {a.shape}")
        return a[..., list(self.node_indices), :]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary, with a format tag."""
        return {"format": _FORMAT, **asdict(self)}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> FeatureConfig:
        """Inverse of :meth:`to_dict`; raises ConfigError on another format."""
        if not isinstance(data, dict):
            raise ConfigError(f"not a feature configuration: a JSON {type(data).__name__}")
        if data.get("format") != _FORMAT:
            raise ConfigError(
                f"not a feature configuration ({_FORMAT}): format={data.get('format')!r}"
            )
        d = {k: v for k, v in data.items() if k != "format"}
        try:
            return cls(
                node_indices=tuple(int(i) for i in d["node_indices"]),
                n_nodes=int(d["n_nodes"]),
                length=float(d["length"]),
                m0=float(d["m0"]),
                m1=float(d["m1"]),
                n_per_half=(int(d["n_per_half"][0]), int(d["n_per_half"][1])),
                segment_selections=tuple(tuple(int(i) for i in s) for s in d["segment_selections"]),
                node_vip=tuple(float(v) for v in d["node_vip"]),
                settings=dict(d.get("settings", {})),
            )
        except (KeyError, TypeError, ValueError, IndexError, OverflowError) as err:
            # IndexError: e.g. "n_per_half": "" (found by the run-directory fuzz test).
            raise ConfigError(f"feature configuration is incomplete or malformed: {err}") from err

    def save(self, path: str | Path) -> Path:
        """Write the configuration as JSON; returns the path."""
        return write_json(path, self.to_dict(), sort_keys=False)

    @classmethod
    def load(cls, path: str | Path) -> FeatureConfig:
        """Read a configuration written by :meth:`save`.

        Raises
        ------
        ConfigError
            The file is missing or unreadable, not JSON, or not a valid configuration; the
            message names the file.
        """
        path = Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise ConfigError(f"feature configuration {path} not found") from None
        except OSError as exc:
            raise ConfigError(f"cannot read feature configuration {path}: {exc.strerror}") from None
        except (ValueError, UnicodeDecodeError) as exc:
            raise ConfigError(f"feature configuration {path} is not valid JSON: {exc}") from None
        try:
            return cls.from_dict(data)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None


def configure_feature_points(
    positions: np.ndarray,
    velocities: np.ndarray,
    wrench: np.ndarray,
    m: int,
    length: float = 1.1,
    segments: int | np.ndarray = 10,
    n_components: int = 5,
    vip_threshold: float = 1.0,
) -> FeatureConfig:
    """Algorithm 1: feature-point configuration from recorded manipulation data.

    Parameters
    ----------
    positions, velocities : ndarray, shape (N, n_nodes, 3)
        Positions (m) and velocities (m/s) of all simulated nodes, node 0 at the gripper.
    wrench : ndarray, shape (N, 6)
        Cable wrench on the gripper, force (N) then torque (N·m).
    m : int
        Desired number of feature points, 2 <= m <= n_nodes.
    length : float
        Cable length L, m (node j sits at arc ``j / (n_nodes - 1) * L``).
    segments : int or ndarray of shape (N,)
        Number of contiguous chunks (default 10), or a label per sample (e.g. episode ids): one
        PLSR model per segment.
    n_components : int
        PLS components per model (default 5).
    vip_threshold : float
        A node is informative in a segment when its node VIP exceeds this (default 1).

    Returns
    -------
    FeatureConfig
    """
    p = as_points("positions", positions, 2)
    v = as_points("velocities", velocities, 2)
    y = np.asarray(wrench, dtype=float)
    if p.ndim != 3 or p.shape != v.shape:
        raise DataError(
            "positions and velocities must both be shaped (N, n_nodes, 3), "
            f"got {p.shape} and {v.shape}"
        )
    n, n_nodes, _ = p.shape
    if y.shape != (n, 6):
        raise DataError(f"wrench must be shaped ({n}, 6), got {y.shape}")
    for name, a in (("positions", p), ("velocities", v), ("wrench", y)):
        check_finite(name, a)
    length = check_positive("length (m)", length)
    n_components = check_int("n_components", n_components, 1)
    vip_threshold = check_positive("vip_threshold", vip_threshold)
    if m > n_nodes or m < 2:
        raise ConfigError(f"m must lie in [2, {n_nodes}] for {n_nodes} nodes, got {m}")
    chunks = _segments(segments, n)
    half0 = np.arange(n_nodes) / (n_nodes - 1) < 0.5
    selections, shares, vips = [], [], []
    for idx in chunks:
        if idx.size < 3:
            raise DataError(f"a segment has only {idx.size} samples; PLSR needs at least 3")
        # NIPALS is a chain of small matrix-vector products: threaded BLAS only adds spin-waits,
        # 0.5 s single-threaded against up to 14 s with 2 threads on a loaded 2-core machine.
        with threadpool_limits(limits=1, user_api="blas"):
            score = node_vip(p[idx], v[idx], y[idx], n_components)
        chosen = np.flatnonzero(score > vip_threshold)
        vips.append(score)
        selections.append(tuple(int(j) for j in chosen))
        if chosen.size:
            shares.append(half0[chosen].mean())
    if not shares:
        raise DataError("no node passed the VIP threshold in any segment; lower vip_threshold")
    m0 = float(np.mean(shares))
    indices, counts = place_points(n_nodes, m, m0)
    seg_desc = int(segments) if isinstance(segments, (int, np.integer)) else "labels"
    return FeatureConfig(
        node_indices=indices,
        n_nodes=n_nodes,
        length=length,
        m0=m0,
        m1=1.0 - m0,
        n_per_half=counts,
        segment_selections=tuple(selections),
        node_vip=tuple(float(x) for x in np.mean(vips, axis=0)),
        settings={
            "n_components": n_components,
            "vip_threshold": vip_threshold,
            "segments": seg_desc,
            "n_segments_used": len(chunks),
            "samples": n,
            "features_per_node": "p, v (world frame), standardised",
        },
    )

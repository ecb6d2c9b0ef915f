"""Held-out error ratios set beside the in-distribution ratio of matched frames.

A held-out family moves differently from the training set (slower, faster, harder turns), and
the error follows the motion, so a family's error ratio is compared with the in-distribution
ratio of frames *like its own*: the in-distribution frames are binned (clamp speed, and for the
diagnostic also clamp acceleration) and each bin's Eq. 6 ratio is weighted by the share of the
family's frames in that bin (:func:`matched_reference`).

How sure a "×" figure is depends on how many episodes stand behind it: a held-out family of
two episodes moves its figure by several tenths with the draw. :func:`bootstrap_interval`
resamples whole episodes (of the family and of the reference alike) and gives a percentile
interval of the × figures. See docs/experiments.md, "Generalization".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablefx.config.errors import ConfigError
from cablefx.models.metrics import error_ratio, frame_error_ratios

#: Clamp speed bins for the speed-matched in-distribution figure, m/s.
SPEED_EDGES = (0.0, 0.1, 0.2, 0.3, 0.45, 0.65, 0.9, np.inf)
#: Clamp acceleration bins of the diagnostic (speed and acceleration matched), m/s².
ACCEL_EDGES = (0.0, 1.0, 3.0, 6.0, np.inf)
MIN_BIN_FRAMES = 20  # an in-distribution bin with fewer frames is not used as a reference


@dataclass(frozen=True)
class Frames:
    """One episode's (or one set's) frames as the metrics need them.

    Attributes
    ----------
    y, p : ndarray, shape (N, 6)
        True and predicted wrench, N and N·m.
    speed : ndarray, shape (N,)
        Clamp speed, m/s.
    accel : ndarray, shape (N,)
        Magnitude of the clamp's linear acceleration, m/s².
    """

    y: np.ndarray
    p: np.ndarray
    speed: np.ndarray
    accel: np.ndarray

    @staticmethod
    def concat(parts: list[Frames]) -> Frames:
        """All frames of ``parts`` in order."""
        return Frames(*(np.concatenate([getattr(f, k) for f in parts]) for k in _FIELDS))


_FIELDS = ("y", "p", "speed", "accel")


def frame_bins(speed: np.ndarray, accel: np.ndarray | None = None) -> np.ndarray:
    """Bin index per frame: by speed (``SPEED_EDGES``), or by speed and acceleration."""
    b = np.digitize(speed, SPEED_EDGES[1:-1])
    if accel is None:
        return b
    return b * len(ACCEL_EDGES) + np.digitize(accel, ACCEL_EDGES[1:-1])


def matched_reference(
    y_in: np.ndarray,
    p_in: np.ndarray,
    v_in: np.ndarray,
    v_family: np.ndarray,
    a_in: np.ndarray | None = None,
    a_family: np.ndarray | None = None,
) -> tuple[float, float, float]:
    """In-distribution error ratios (force, torque) at the family's motion distribution.

    The in-distribution frames are binned by clamp speed (``SPEED_EDGES``), and by clamp
    acceleration too (``ACCEL_EDGES``) when ``a_in`` and ``a_family`` are given; each bin's
    Eq. 6 ratio is weighted by the share of the family's frames in that bin. Bins with fewer
    than ``MIN_BIN_FRAMES`` in-distribution frames are left out and the weights renormalised.

    Parameters
    ----------
    y_in, p_in : ndarray, shape (N, 6)
        In-distribution true and predicted wrenches.
    v_in, v_family : ndarray, shape (N,), (M,)
        Clamp speeds, m/s.
    a_in, a_family : ndarray, shape (N,), (M,), optional
        Clamp accelerations, m/s² (both or neither).

    Returns
    -------
    force, torque : float
        Matched ratios (NaN when no bin is usable).
    covered : float
        Share of the family's frames whose bin had a reference.
    """
    b_in, b_f = frame_bins(v_in, a_in), frame_bins(v_family, a_family)
    ref, weight = np.zeros(2), 0.0
    for b in np.unique(b_f):
        sel = b_in == b
        if sel.sum() < MIN_BIN_FRAMES:
            continue
        w = float((b_f == b).mean())
        ref += w * np.asarray(error_ratio(y_in[sel], p_in[sel]))
        weight += w
    if weight == 0:
        return float("nan"), float("nan"), 0.0
    return float(ref[0] / weight), float(ref[1] / weight), weight


def _frame_terms(y: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Each frame's Eq. 6 terms (force, torque), shape (N, 2), floored over this set."""
    return np.stack(frame_error_ratios(y, p), axis=1)


def _cuts(episodes: list[Frames]) -> np.ndarray:
    """Where each episode starts in the concatenated frames (for ``np.split``)."""
    return np.cumsum([len(f.y) for f in episodes])[:-1]


def _sums(episodes: list[Frames], bins: list[np.ndarray], terms: list[np.ndarray], n_bins: int):
    """Per episode and bin: summed terms (E, n_bins, 2) and frame counts (E, n_bins)."""
    s = np.zeros((len(episodes), n_bins, 2))
    c = np.zeros((len(episodes), n_bins))
    for e, (b, t) in enumerate(zip(bins, terms, strict=True)):
        np.add.at(s[e], b, t)
        np.add.at(c[e], b, 1.0)
    return s, c


def bootstrap_interval(
    family: list[Frames],
    reference: list[Frames],
    n: int = 500,
    seed: int = 0,
    level: float = 0.9,
) -> np.ndarray:
    """Percentile interval of the speed-matched × figures, resampling whole episodes.

    Each resample draws the family's episodes and the reference's episodes with replacement
    (so the frames of an episode stay together: neighbouring frames are far from
    independent) and recomputes held-out ratio / matched reference. Each frame keeps its
    Eq. 6 term as the full sets floor it, so with every episode drawn once the figure is
    exactly :func:`matched_reference`'s.

    Parameters
    ----------
    family, reference : list of Frames
        The held-out family's episodes and the in-distribution episodes.
    n : int
        Resamples.
    seed : int
        Seed of the resampling generator.
    level : float
        Central coverage of the interval, in (0, 1).

    Returns
    -------
    ndarray, shape (2, 2)
        ``[[force lo, force hi], [torque lo, torque hi]]`` of the × figures (NaN where a
        resample had no usable reference bin).
    """
    if not (family and reference):
        raise ConfigError("bootstrap_interval needs at least one episode in each set")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"n (resamples) must be a positive integer, got {n!r}")
    if not 0 < level < 1:
        raise ConfigError(f"level must be in (0, 1), got {level!r}")
    n_bins = len(SPEED_EDGES) - 1
    ref_all = Frames.concat(reference)
    b_all = frame_bins(ref_all.speed)
    terms_all = np.zeros((len(b_all), 2))
    for b in np.unique(b_all):  # floors per bin, as matched_reference's error_ratio sets them
        terms_all[b_all == b] = _frame_terms(ref_all.y[b_all == b], ref_all.p[b_all == b])
    cuts = _cuts(reference)
    r_s, r_c = _sums(reference, np.split(b_all, cuts), np.split(terms_all, cuts), n_bins)
    fam_all = Frames.concat(family)
    f_terms = np.split(_frame_terms(fam_all.y, fam_all.p), _cuts(family))
    f_s, f_c = _sums(family, [frame_bins(f.speed) for f in family], f_terms, n_bins)
    rng = np.random.default_rng(seed)
    w_r = rng.multinomial(len(reference), np.full(len(reference), 1 / len(reference)), n)
    w_f = rng.multinomial(len(family), np.full(len(family), 1 / len(family)), n)
    # Resampled sums: (n, bins, 2) and (n, bins).
    rs, rc = np.einsum("ne,ebk->nbk", w_r, r_s), w_r @ r_c
    fs, fc = np.einsum("ne,ebk->nbk", w_f, f_s), w_f @ f_c
    held = fs.sum(axis=1) / fc.sum(axis=1, keepdims=True)  # (n, 2)
    share = fc / fc.sum(axis=1, keepdims=True)  # the family's frames per bin
    usable = rc >= MIN_BIN_FRAMES
    with np.errstate(invalid="ignore", divide="ignore"):
        per_bin = rs / rc[..., None]
        w = np.where(usable, share, 0.0)
        ref = np.einsum("nb,nbk->nk", w, np.where(usable[..., None], per_bin, 0.0))
        ref = ref / w.sum(axis=1, keepdims=True)
        ratio = held / ref
    q = [(1 - level) / 2 * 100, (1 + level) / 2 * 100]
    out = np.full((2, 2), np.nan)
    for k in range(2):  # a column without one usable resample stays NaN, without a warning
        ok = np.isfinite(ratio[:, k])
        if ok.any():
            out[k] = np.percentile(ratio[ok, k], q)
    return out

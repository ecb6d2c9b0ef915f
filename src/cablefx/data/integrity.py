"""Integrity and plausibility checks of a data set at load time (``load_dataset``).

What is refused, and why, is listed in ``docs/data_format.md`` ("What loading refuses"):

* an episode file whose size or SHA-256 differs from its ``meta/episodes.jsonl`` record (a
  flipped byte, a truncated or replaced file); ``verify=False`` skips the hash, not the size;
* an episode with fewer than ``ranges.MIN_FRAMES`` frames;
* a non-finite value in any simulator column; the camera columns may hold NaN (a point not
  detected, no frame yet) but never an infinity;
* a time column that does not increase;
* values outside the range recorded in ``meta/stats.json`` when the statistics cover exactly
  the episodes listed (they were computed from the same bytes, so clean data never fall
  outside);
* physically absurd values, with bounds loose enough never to refuse a simulated episode: a
  cable wrench above ``WRENCH_WEIGHTS`` times the cable's weight (torque: times weight x
  length), a cable node farther than ``STRETCH`` times the cable length from the clamp node,
  a clamp quaternion whose norm is off 1 by more than ``QUAT_TOL``.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from cablefx.config.errors import DataError
from cablefx.config.ranges import MIN_FRAMES
from cablefx.data.format import sha256_file
from cablefx.data.recording_info import RecordingInfo
from cablefx.sim.schema import CAMERA_FEATURES

logger = logging.getLogger("cablefx.data")

#: Gravity, m/s².
GRAVITY = 9.81
#: Largest plausible |F| of the cable on a clamp, in cable weights (m g). A hanging cable
#: pulls with about one weight; the paper's figures (20 N for a ~1.5 kg cable) and our
#: simulations stay within 2-3; 100 leaves room for any dynamic peak and still refuses a
#: wrench scaled x1000 (or x100 from a normal value).
WRENCH_WEIGHTS = 100.0
#: Largest plausible distance of a node from the clamp node, in cable lengths: the straight
#: line can never exceed the arc length (1) unless the cable stretches; 2 is a 100 % stretch.
STRETCH = 2.0
#: Largest plausible deviation of |clamp_quat| from 1 (MuJoCo normalises to ~1e-15).
QUAT_TOL = 1e-3
#: Relative slack of the comparison with the recorded min/max (they round-trip exactly
#: through JSON; the slack only absorbs a different float formatting of an old writer).
STATS_SLACK = 1e-9


def verify_episode_file(root: Path, rec: dict[str, Any], verify: bool) -> None:
    """Check an episode file against its record: size always, SHA-256 when ``verify``.

    Raises
    ------
    DataError
        Missing file, different size or hash, too few frames.
    """
    path = root / rec["file"]
    where = f"episode {rec['index']} ({path})"
    if rec["n_frames"] < MIN_FRAMES:
        raise DataError(f"{where} has {rec['n_frames']} frames; at least {MIN_FRAMES} are needed")
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise DataError(f"episode file missing: {path}") from None
    except OSError as exc:
        raise DataError(f"cannot read {where}: {exc.strerror}") from None
    want_size, want_sha = rec.get("bytes"), rec.get("sha256")
    if (
        isinstance(want_size, bool)
        or not isinstance(want_size, int)
        or not isinstance(want_sha, str)
    ):
        logger.warning("%s has no recorded size/hash in episodes.jsonl: unverified", where)
        return
    if size != want_size:
        raise DataError(
            f"{where} is {size} bytes, episodes.jsonl records {want_size}: truncated or "
            "replaced; regenerate it (cablefx simulate resumes and recomputes it)"
        )
    if verify and sha256_file(path) != want_sha:
        raise DataError(
            f"{where} does not match its recorded SHA-256: the file is corrupt; regenerate it "
            "(cablefx simulate resumes and recomputes it)"
        )


def stats_bounds(
    stats: dict[str, Any] | None, records: list[dict[str, Any]]
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per-feature (min, max) of ``meta/stats.json`` when it covers exactly ``records``.

    Returns an empty dict when there are no statistics, or when they describe another set of
    episodes (an interrupted resume): then only the physical bounds apply.
    """
    if not isinstance(stats, dict) or not isinstance(stats.get("features"), dict):
        return {}
    n_frames = sum(r["n_frames"] for r in records)
    if stats.get("n_episodes") != len(records) or stats.get("n_frames") != n_frames:
        return {}
    out = {}
    for name, s in stats["features"].items():
        try:
            lo = np.asarray(s["min"], dtype=np.float64)
            hi = np.asarray(s["max"], dtype=np.float64)
        except (KeyError, TypeError, ValueError):
            raise DataError(f"meta/stats.json: feature {name!r} has no numeric min/max") from None
        out[name] = (lo, hi)
    return out


def check_episode_values(
    ep: dict[str, np.ndarray],
    where: str,
    config: Any,
    bounds: dict[str, tuple[np.ndarray, np.ndarray]],
) -> None:
    """Refuse non-finite, non-monotonic, out-of-recorded-range or absurd values (see module).

    Parameters
    ----------
    ep : dict of str to ndarray
        The stored arrays (before noise or missing points are applied).
    where : str
        The episode, for messages.
    config : SimConfig or RecordingInfo
        Gives the cable's mass and length for the physical bounds. A recording's
        ``node_pos`` may hold NaN (a marker not seen), never an infinity; without its
        ``cable_mass`` the wrench bound is not checked.
    bounds : dict
        From :func:`stats_bounds`.
    """
    recorded = isinstance(config, RecordingInfo)
    for name, a in ep.items():
        if name in CAMERA_FEATURES or (recorded and name == "node_pos"):
            # NaN allowed (not detected, not seen), infinity never
            if np.isinf(a).any():
                raise DataError(
                    f"{where}: column {name!r} holds non-finite values (an infinity; only NaN, "
                    "a point not detected, is allowed there)"
                )
            continue
        # Per-element min and max: NaN and infinities show up in them (two passes instead of
        # isfinite plus two comparisons), and they are what the recorded range is checked on.
        lo_a, hi_a = a.min(axis=0), a.max(axis=0)
        if not (np.isfinite(lo_a).all() and np.isfinite(hi_a).all()):
            frame = int(np.argwhere(~np.isfinite(a))[0][0])
            raise DataError(f"{where}: column {name!r} holds non-finite values (frame {frame})")
        if name in bounds:
            lo, hi = bounds[name]
            slack = STATS_SLACK * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
            if lo.shape == lo_a.shape and ((lo_a < lo - slack).any() or (hi_a > hi + slack).any()):
                raise DataError(
                    f"{where}: column {name!r} holds values outside the range recorded in "
                    "meta/stats.json: the data were changed after they were written"
                )
    t = ep.get("time")
    if t is not None and len(t) > 1 and not (np.diff(t) > 0).all():
        raise DataError(f"{where}: column 'time' does not increase")
    _check_physical(ep, where, config)


def _check_physical(ep: dict[str, np.ndarray], where: str, config: Any) -> None:
    if isinstance(config, RecordingInfo):
        mass, length = config.cable_mass, config.cable_length
    else:
        mass, length = config.cable.mass, config.cable.length
    weight = GRAVITY * (mass if mass is not None else np.inf)
    for name in ("wrench", "fixture_wrench"):
        if name not in ep:
            continue
        f = np.linalg.norm(ep[name][:, :3], axis=1).max(initial=0.0)
        t = np.linalg.norm(ep[name][:, 3:], axis=1).max(initial=0.0)
        if f > WRENCH_WEIGHTS * weight or t > WRENCH_WEIGHTS * weight * length:
            raise DataError(
                f"{where}: column {name!r} reaches |F| {f:.4g} N, |T| {t:.4g} N·m: more than "
                f"{WRENCH_WEIGHTS:g} x the cable's weight ({weight:.3g} N; torque x its length "
                f"{length:g} m) is not physical"
            )
    if "node_pos" in ep:
        p = ep["node_pos"]
        # nanmax: a recording's unseen markers are NaN (an all-NaN frame gives no distance).
        with np.errstate(invalid="ignore"):
            d2 = np.square(p - p[:, :1]).sum(axis=2)
        d = float(np.sqrt(np.nanmax(d2, initial=0.0))) if d2.size else 0.0
        if d > STRETCH * length:
            raise DataError(
                f"{where}: a cable node lies {d:.4g} m from the clamp node, more than "
                f"{STRETCH:g} x the cable length {length:g} m"
            )
    if "clamp_quat" in ep:
        dev = np.abs(np.linalg.norm(ep["clamp_quat"], axis=1) - 1.0).max(initial=0.0)
        if dev > QUAT_TOL:
            raise DataError(f"{where}: 'clamp_quat' is not a unit quaternion (off {dev:.3g})")

"""The paper's claims against our measured metrics: one table for the README and the report.

Each claim is a small :class:`ClaimSpec`: the metric keys it reads and a check that turns the
numbers into ours / verdict / deviation. The verdict is always computed from the numbers: *met*,
*not met*, or *not comparable* (the paper reports no number of the same quantity). A metric
that is missing (a stage not run, a key renamed by a later change) gives *not measured* for
that claim only, never an error. The choices behind each check are in docs/experiments.md
("The claims table").
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from cablefx.report.fmt import fmt_value, pct

MET, NOT_MET, NOT_COMPARABLE, NOT_MEASURED = "met", "not met", "not comparable", "not measured"

#: The real-time budget per estimate at the paper's 20 Hz measurement rate, µs.
STEP_BUDGET_US = 50_000.0
#: The simulator speed asked for by the project (an issue, not the paper): 8× real time per core.
SIM_GOAL = 8.0


class Missing(LookupError):
    """A metric the claim needs is not in the results."""


Metrics = Mapping[str, Mapping[str, Any]]


class Results:
    """Read access to the measured metrics: ``results(stage, *keys)`` and ``results.keys(stage)``.

    Parameters
    ----------
    stages : mapping
        ``{stage: {"status": str, "metrics": {name: number}}}``.
    """

    def __init__(self, stages: Metrics) -> None:
        self.stages = stages

    def keys(self, stage: str) -> list[str]:
        """The metric names of ``stage`` (empty when it has none)."""
        return list((self.stages.get(stage) or {}).get("metrics") or {})

    def __call__(self, stage: str, *keys: str) -> float:
        """The first of ``keys`` present and finite in ``stage``'s metrics, else Missing."""
        metrics = (self.stages.get(stage) or {}).get("metrics") or {}
        for key in keys:
            v = metrics.get(key)
            if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
                return float(v)
        raise Missing(f"{stage}: {' / '.join(keys)}")


@dataclass(frozen=True)
class Outcome:
    """What one claim check found: our value as text, the verdict and, unless met, why."""

    ours: str
    verdict: str
    deviation: str = ""


@dataclass(frozen=True)
class ClaimSpec:
    """One row of the claims table.

    Attributes
    ----------
    claim : str
        The claim in a few words, as the paper states it.
    paper : str
        The paper's value as printed (with its unit).
    unit : str
        The unit of the "ours" column.
    check : callable
        ``check(get) -> Outcome``; ``get(stage, *keys)`` returns a metric or raises
        :class:`Missing`.
    why : str
        The known reason for a deviation (documented elsewhere; shown only when not met).
    """

    claim: str
    paper: str
    unit: str
    check: Callable[[Results], Outcome]
    why: str = ""


@dataclass(frozen=True)
class ClaimRow:
    """An evaluated claim: the table row, the deviation line and its known reason."""

    claim: str
    paper: str
    ours: str
    unit: str
    verdict: str
    deviation: str
    why: str = ""


def _pct(x: float) -> str:
    return pct(x)


def _le(ours: float, paper: float) -> str:
    return MET if ours <= paper else NOT_MET


# -- the checks (pipeline order) ---------------------------------------------------------------
def _sim_speed(get: Results) -> Outcome:
    rtf = 1.0 / get("simulate", "seconds_per_sim_second")
    ok = rtf >= SIM_GOAL
    why = f"the simulator runs {rtf:.1f}× real time per core, below the project's 8× goal"
    return Outcome(f"{rtf:.1f}", MET if ok else NOT_MET, "" if ok else why)


def _m10(get: Results) -> Outcome:
    m = get("configure", "m")
    ok = m == 10
    return Outcome(fmt_value(m, "count"), MET if ok else NOT_MET, "" if ok else f"m = {m:g}")


def _table1(get: Results) -> Outcome:
    efm = get("table1", "efm_configured_val_loss")
    others = {
        "FM": get("table1", "fm_configured_val_loss"),
        "RF": get("table1", "rf_configured_val_loss"),
    }
    best = min(others, key=others.get)  # type: ignore[arg-type]
    ok = efm <= others[best]
    ours = f"EFM {fmt_value(efm)}, {best} {fmt_value(others[best])}"
    why = (
        f"{best} ({fmt_value(others[best])}) beats EFM ({fmt_value(efm)}) on configured points "
        f"by {100 * (efm / others[best] - 1):.0f} %"
    )
    return Outcome(ours, MET if ok else NOT_MET, "" if ok else why)


def _table2(get: Results) -> Outcome:
    pts = sorted(
        (float(m.group(1)), get("table2", k))
        for k in get.keys("table2")
        if (m := re.fullmatch(r"val_loss_sigma_([0-9.]+)mm", k))
    )
    if len(pts) < 2:
        raise Missing("table2: val_loss_sigma_*mm")
    rises = sum(b[1] > a[1] for a, b in zip(pts, pts[1:], strict=False))
    ok = rises == len(pts) - 1
    ours = (
        f"{rises} of {len(pts) - 1} steps rise ({fmt_value(pts[0][1])} → {fmt_value(pts[-1][1])})"
    )
    falls = [f"{a[0]:g}→{b[0]:g} mm" for a, b in zip(pts, pts[1:], strict=False) if b[1] <= a[1]]
    return Outcome(ours, MET if ok else NOT_MET, "" if ok else f"loss falls at {', '.join(falls)}")


_LEARNED = ("mlp", "cnn", "bilstm")


def _table3_best(get: Results) -> Outcome:
    rcen = get("table3", "rcen_clean_mean_force_error")
    rivals = {}
    for name in ("plsr0", "plsr1", *_LEARNED):
        try:
            rivals[name] = get("table3", f"{name}_clean_mean_force_error")
        except Missing:
            continue
    if not rivals:
        raise Missing("table3: other methods")
    best = min(rivals, key=rivals.get)  # type: ignore[arg-type]
    ok = rcen <= rivals[best]
    ours = f"RCEN {fmt_value(rcen)}, next {best.upper()} {fmt_value(rivals[best])}"
    return Outcome(ours, MET if ok else NOT_MET, "" if ok else f"{best.upper()} beats RCEN")


def _table3_reduction(get: Results) -> Outcome:
    try:
        red = get("table3", "rcen_vs_plsr1_force_error_reduction_clean")
    except Missing:
        rcen = get("table3", "rcen_clean_mean_force_error")
        red = 1.0 - rcen / get("table3", "plsr1_clean_mean_force_error")
    ok = red >= 0.67
    return Outcome(_pct(red), MET if ok else NOT_MET, "" if ok else f"only {_pct(red)} below")


def _pair(
    stage: str, keys: tuple[str, str], paper: tuple[float, float], unit: tuple[str, str]
) -> Callable[[Results], Outcome]:
    """A force / torque pair that must each be at most the paper's (lower is better)."""

    def check(get: Results) -> Outcome:
        f, t = get(stage, keys[0]), get(stage, keys[1])
        ours = f"{_with_unit(f, unit[0])} / {_with_unit(t, unit[1])}"
        bad = [
            f"{lab} {_with_unit(v, u)} above the paper's {_paper_value(p, u)}"
            for lab, v, p, u in (("force", f, paper[0], unit[0]), ("torque", t, paper[1], unit[1]))
            if v > p
        ]
        return Outcome(ours, MET if not bad else NOT_MET, "; ".join(bad))

    return check


def _with_unit(v: float, unit: str) -> str:
    return pct(v) if unit == "%" else f"{fmt_value(v)} {unit}"


def _paper_value(p: float, unit: str) -> str:
    """The paper's number as printed (never re-rounded)."""
    return f"{100 * p:g} %" if unit == "%" else f"{p:g} {unit}"


def _accuracy(get: Results) -> Outcome:
    f = get("fig9", "top_bin_accuracy_force")
    t = get("fig9", "top_bin_accuracy_torque")
    try:
        speed = f" at {get('fig9', 'top_bin_mean_speed'):.2f} m/s"
    except Missing:
        speed = ""
    ok = min(f, t) >= 0.85
    why = f"accuracy{speed} below 85 %"
    return Outcome(f"{_pct(f)} / {_pct(t)}{speed}", MET if ok else NOT_MET, "" if ok else why)


def _latency(get: Results) -> Outcome:
    us = get("timing", "rcen_step_p99_us_torch", "rcen_step_p99_us_onnx", "rcen_step_p50_us")
    ok = us <= STEP_BUDGET_US
    why = f"RCEN's step takes {fmt_value(us / 1e3)} ms, over the 50 ms of a 20 Hz cycle"
    return Outcome(fmt_value(us / 1e3), MET if ok else NOT_MET, "" if ok else why)


def _drsmc(get: Results) -> Outcome:
    d = get("control", "drsmc_error_mm")
    ok = d < 0.01
    return Outcome(fmt_value(d), MET if ok else NOT_MET, "" if ok else "DRSMC above 0.01 mm")


def _pid(get: Results) -> Outcome:
    pid, free = get("control", "pid_error_mm"), get("control", "pid_nocable_error_mm")
    ratio = pid / free if free > 0 else math.inf
    ok = ratio >= 10
    ours = f"{fmt_value(pid)} ({fmt_value(ratio)}× no cable)"
    why = f"PID's error is {fmt_value(pid)} mm, {pid / 0.3:.1f}× the paper's 0.3 mm"
    return Outcome(ours, MET if ok else NOT_MET, why if ok else "PID under 10× its no-cable error")


def _feedforward(get: Results) -> Outcome:
    """No worse than no model at the hold, and (where the stage measured the moves) ≥ 2×
    better during them, in RMS error or overshoot (issue 13's goal)."""
    model, none = get("control", "drsmc_error_mm"), get("control", "drsmc_nomodel_error_mm")
    hold_ok = model <= none
    try:
        gain = max(
            get("control", "feedforward_gain_rms_move"),
            get("control", "feedforward_gain_overshoot"),
        )
    except Missing:
        gain = None
    ours = f"hold {fmt_value(model)} vs {fmt_value(none)} without"
    if gain is not None:
        ours += f"; moves {fmt_value(gain)}× better"
    ok = hold_ok and (gain is None or gain >= FEEDFORWARD_GAIN)
    why = (
        f"at the hold the learned feedforward gives {model / none:.2f}× the error without it"
        if not hold_ok
        else f"during the moves it is {gain:.2f}× better than no model, under "
        f"{FEEDFORWARD_GAIN:g}× (a 30 Hz camera delays the estimate; docs/drsmc.md)"
    )
    return Outcome(ours, MET if ok else NOT_MET, "" if ok else why)


#: The feedforward's required gain over no model during the moves (RMS or overshoot).
FEEDFORWARD_GAIN = 2.0
#: Largest camera/true-point force-error ratio by speed (m/s, upper end of the band).
CAMERA_RATIO = ((0.25, 1.2), (0.5, 1.5), (math.inf, 2.0))
#: Largest share of markers missing at the top speed.
CAMERA_MISSING = 0.2


def _camera(get: Results) -> Outcome:
    """Camera over true-point RCEN force error per speed, tracked points where measured."""
    tags = sorted(
        (float(m.group(1).replace("p", ".")), m.group(1))
        for k in get.keys("camera")
        if (m := re.fullmatch(r"rcen_force_truth_([0-9p]+)", k))
    )
    if not tags:
        raise Missing("camera: rcen_force_truth_*")
    tracked = all(f"rcen_force_tracked_{t}" in get.keys("camera") for _, t in tags)
    kind = "tracked" if tracked else "camera"
    ratios, bad = [], []
    for speed, tag in tags:
        r = get("camera", f"rcen_force_{kind}_{tag}") / get("camera", f"rcen_force_truth_{tag}")
        ratios.append(r)
        bound = next(b for top, b in CAMERA_RATIO if speed <= top)
        if r > bound:
            bad.append(f"{r:.2f}× at {speed:g} m/s (goal ≤ {bound:g}×)")
    top_speed, top = tags[-1]
    missing = get("camera", f"missing_rate_{top}")
    if missing > CAMERA_MISSING:
        bad.append(f"{missing:.0%} of markers missing at {top_speed:g} m/s")
    speeds = " / ".join(f"{v:g}" for v, _ in tags)
    ours = f"{' / '.join(f'{r:.2f}' for r in ratios)} at {speeds} m/s ({kind})"
    return Outcome(ours, NOT_MET if bad else MET, "; ".join(bad))


_F_T = ("N", "N·m")

CLAIMS: list[ClaimSpec] = [
    ClaimSpec(
        "Simulator speed (project goal, not the paper's)",
        "8× real time",
        "× real time",
        _sim_speed,
        "the 50-segment cable's per-step cost, and the figure follows the host's speed at the "
        "time (the same code ran 10.4× in session 6 and 4.2× in session 7 on a host ~2.5× "
        "slower: docs/experiments.md, Wall time, part 8); see docs/cable_model.md, speed",
    ),
    ClaimSpec("Algorithm 1 configures m = 10 feature points", "10", "points", _m10),
    ClaimSpec(
        "Table 1: EFM has the lowest test loss (configured points)",
        "EFM best",
        "Eq. 3 loss",
        _table1,
        "one seed; our EFM is variant (a), the FM tiled 3×3, which adds no information and "
        "whose 9× wider first dense layer is slower to fit (docs/representations.md)",
    ),
    ClaimSpec(
        "Table 2: test loss grows with measurement noise", "monotonic", "Eq. 3 loss", _table2
    ),
    ClaimSpec("Table 3: RCEN has the lowest force error", "RCEN best", "N", _table3_best),
    ClaimSpec("Table 3: RCEN's force error below PLSR1's", "≥ 67 %", "%", _table3_reduction),
    ClaimSpec(
        "Fig. 8: error ratio at ≤ 0.25 m/s (force / torque)",
        "5.2 % / 9.1 %",
        "%",
        _pair("fig8", ("error_ratio_force", "error_ratio_torque"), (0.052, 0.091), ("%", "%")),
    ),
    ClaimSpec(
        "Fig. 8: mean error (force / torque)",
        "0.503 N / 0.087 N·m",
        "N / N·m",
        _pair("fig8", ("mean_force_error", "mean_torque_error"), (0.503, 0.087), _F_T),
    ),
    ClaimSpec(
        "Fig. 8: max error (force / torque)",
        "1.272 N / 0.284 N·m",
        "N / N·m",
        _pair("fig8", ("max_force_error", "max_torque_error"), (1.272, 0.284), _F_T),
        "a maximum over one simulated episode against one real-robot episode",
    ),
    ClaimSpec("Fig. 9: accuracy at up to 1.0 m/s (force / torque)", "≥ 85 %", "%", _accuracy),
    ClaimSpec("RCEN step real-time at 20 Hz (p99 ≤ 50 ms)", "34 ms (GPU, mean)", "ms", _latency),
    ClaimSpec("Fig. 11: DRSMC + cable model steady error", "< 0.01 mm", "mm", _drsmc),
    ClaimSpec(
        "Fig. 11: PID with the cable ≥ 10× its no-cable error",
        "0.3 mm",
        "mm",
        _pid,
        "our PID gains and cable differ from the paper's (docs/drsmc.md)",
    ),
    ClaimSpec(
        "Learned feedforward (project goal): no worse at the hold, ≥ 2× better in the moves",
        "implied",
        "mm / ×",
        _feedforward,
        "the paper shows the feedforward helps; it reports no hold-vs-move split (docs/drsmc.md)",
    ),
    ClaimSpec(
        "RCEN on camera points (project goal): force error ≤ 1.2× / 1.5× / 2.0× true points",
        "not reported",
        "× true points",
        _camera,
        "the paper's real-robot data are all camera-measured, with no true-point reference",
    ),
]


def evaluate(stages: Metrics, claims: list[ClaimSpec] | None = None) -> list[ClaimRow]:
    """Every claim checked against ``stages``.

    Parameters
    ----------
    stages : mapping
        ``{stage: {"status": str, "metrics": {name: number}}}`` (the README snapshot's
        ``stages``, or the same built from a results tree).
    claims : list of ClaimSpec, optional
        Default :data:`CLAIMS`.

    Returns
    -------
    list of ClaimRow
        One per claim, in order; a claim whose metrics are missing is *not measured*.
    """
    get = Results(stages)
    rows = []
    for spec in claims or CLAIMS:
        try:
            out = spec.check(get)
        except (Missing, ZeroDivisionError) as exc:
            out = _not_measured(stages, str(exc))
        why = spec.why if out.verdict in (NOT_MET, NOT_COMPARABLE) else ""
        rows.append(
            ClaimRow(spec.claim, spec.paper, out.ours, spec.unit, out.verdict, out.deviation, why)
        )
    return rows


def _not_measured(stages: Metrics, what: str) -> Outcome:
    """Why a claim has no number: its stage did not finish, or the metric is absent."""
    stage = what.split(":")[0]
    status = (stages.get(stage) or {}).get("status")
    if status and status not in ("done", "reused"):
        why = f"the {stage} stage is {status}"
    elif status is None:
        why = f"no {stage} stage in these results"
    else:
        why = f"no metric {what.split(': ', 1)[-1]} in {stage}'s results"
    return Outcome(NOT_MEASURED, NOT_MEASURED, why)

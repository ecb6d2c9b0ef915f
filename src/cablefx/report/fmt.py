"""Numbers and column headers as a reader sees them: a unit on every column, rounding to what
the measurement supports, no ``nan`` and no blank cell.

One door for the report and the README: every value printed by :mod:`cablefx.report` goes
through :func:`fmt_value`, every column name through :func:`column_label`.
"""

from __future__ import annotations

import math
import re
from typing import Any

#: Below this magnitude a value is numerical zero for every quantity we report (mm, N, s, ...):
#: a steady error of 1.6e-12 mm is the solver's round-off, so it reads "< 1e-9".
FLOOR = 1e-9

#: Significant digits shown: the quick preset's run-to-run spread is a few percent, so a
#: fourth digit would claim a precision the measurement does not have.
SIG = 3

#: Text shown instead of a missing value (``None`` or ``nan``) in a numeric column.
MISSING = "not measured"

# Exact column names -> (label, unit). A unit "–" marks a dimensionless number (a loss, a
# count, a ratio); "text" marks a column of names, which needs no unit.
_EXACT: dict[str, tuple[str, str]] = {
    "train": ("train loss (Eq. 3)", "–"),
    "test": ("test loss (Eq. 3)", "–"),
    "loss": ("test loss (Eq. 3)", "–"),
    "noise": ("noise σ", "mm"),
    "snr_db": ("SNR", "dB"),
    "points": ("points", "count"),
    "m": ("m", "points"),
    "epochs": ("epochs", "count"),
    "max_epochs": ("max epochs", "count"),
    "n_runs": ("runs", "count"),
    "n_samples": ("samples", "count"),
    "frames": ("frames", "count"),
    "flops": ("FLOPs per call", "count"),
    "fit_s": ("fit time", "s"),
    "train_wall_s": ("training time", "s"),
    "speed": ("speed", "m/s"),
    "bin_m_s": ("speed bin", "m/s"),
    "requested speed": ("requested speed", "m/s"),
    "target": ("target", "index"),
    "p50": ("step p50", "µs"),
    "p99": ("step p99", "µs"),
    "paper_us": ("paper time", "µs"),
    "cable": ("cable", "text"),
    "value": ("value", "see quantity"),
    "peak_fraction_onnx_model": ("fraction of peak (ONNX model)", "%"),
    "mean_force_error": ("mean force error", "N"),
    "mean_torque_error": ("mean torque error", "N·m"),
    "missing_rate": ("missing rate", "%"),
    "mean_error": ("mean error", "N"),
}

# Suffix / substring rules, tried in order, for names not listed above.
_RULES: tuple[tuple[str, str], ...] = (
    (r"^n_|^n |samples|frames|episodes$", "count"),
    (r"_?mm$", "mm"),
    (r"(^|_)mm(_|$)", "mm"),
    (r"_us$|_us_|µs", "µs"),
    (r"_ms$", "ms"),
    (r"_s$|seconds", "s"),
    (r"ratio|accuracy|rate|reduction|fraction", "%"),
    (r"_nm$|torque", "N·m"),
    (r"_n$|force", "N"),
    (r"speed", "m/s"),
    (r"_m$|length", "m"),
    (r"loss", "–"),
)

#: Dimensionless fractions are shown as percentages (the paper quotes 5.2 %, not 0.052).
PERCENT_UNIT = "%"


def column_unit(name: str) -> str | None:
    """The unit of a column (``"–"`` dimensionless, ``"text"`` names), or None if unknown."""
    key = str(name).strip()
    if key in _EXACT:
        return _EXACT[key][1]
    low = key.lower()
    m = re.search(r"\(([^()]*)\)\s*$", key)  # already carries a unit: "wall time (s)"
    if m:
        return m.group(1)
    for pattern, unit in _RULES:
        if re.search(pattern, low):
            return unit
    return None


def column_label(name: str) -> str:
    """A readable label without the unit (``test_force_mae_N`` -> ``test force MAE``)."""
    key = str(name).strip()
    if key in _EXACT:
        return _EXACT[key][0]
    if re.search(r"\([^()]*\)\s*$", key):
        return re.sub(r"\s*\([^()]*\)\s*$", "", key)
    s = re.sub(r"_(mm|us|ms|s|N|Nm|m_s|m)$", "", key)
    s = s.replace("_", " ").replace(" mae", " MAE").replace("onnx", "ONNX")
    return s.replace("rcen", "RCEN").replace("p50", "p50").strip()


def is_number(x: Any) -> bool:
    """True for an int or float (bool excluded), finite or not."""
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def to_number(x: Any) -> float | None:
    """``x`` as a float when it is a number or numeric text (nan/inf included), else None."""
    if is_number(x):
        return float(x)
    if isinstance(x, str):
        try:
            return float(x.strip())
        except ValueError:
            return None
    return None


def fmt_value(x: Any, unit: str | None = None, missing: str = MISSING) -> str:
    """One cell as text.

    Parameters
    ----------
    x : number, str or None
        The stored value (a fraction when ``unit == "%"``).
    unit : str, optional
        The column's unit: ``"%"`` multiplies by 100 (the header carries the ``%``);
        ``"count"`` shows an integer.
    missing : str
        Shown for None or nan (never ``"nan"``).

    Returns
    -------
    str
        Never empty.
    """
    if isinstance(x, bool):
        return "yes" if x else "no"
    v = to_number(x)
    if v is None:
        s = "" if x is None else str(x).strip()
        return s if s and s.lower() not in ("nan", "none", "null") else missing
    if math.isnan(v):
        return missing
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if unit == PERCENT_UNIT:
        return _sig(100 * v) if v == 0 or abs(v) >= FLOOR else "< 1e-7"
    if unit in ("count", "index", "points") or (isinstance(x, int) and not isinstance(x, bool)):
        return f"{v:.0f}" if v.is_integer() else _sig(v)
    if v != 0 and abs(v) < FLOOR:
        return "< 1e-9"
    return _sig(v)


def pct(x: Any) -> str:
    """A fraction as inline text with its sign: ``0.0470 -> "4.70 %"``."""
    s = fmt_value(x, PERCENT_UNIT)
    return s if s == MISSING else f"{s} %"


def _sig(v: float) -> str:
    """``SIG`` significant digits, no exponent between 1e-4 and 1e6."""
    if v == 0:
        return "0"
    if abs(v) >= 10**SIG:
        return f"{v:.0f}"
    if abs(v) < 1e-4:
        return f"{v:.{SIG - 1}e}"
    digits = SIG - 1 - math.floor(math.log10(abs(v)))
    return f"{round(v, digits):.{max(digits, 0)}f}"


def header(name: str) -> tuple[str, str]:
    """(label, unit) of a column; an unknown unit becomes ``"–"`` (a plain number)."""
    return column_label(name), column_unit(name) or "–"

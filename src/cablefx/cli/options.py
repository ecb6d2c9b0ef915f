"""Command-line options that several ``cablefx`` commands declare the same way.

One declaration and one parser per shared option, so that ``--workers`` or ``--ray`` reads and
fails the same in ``simulate``, ``reproduce`` and ``experiment``, and ``--noise-mm`` /
``--missing`` the same in ``train`` and ``evaluate``. Options whose default or meaning differs
per command (``--out``, ``--seed``) stay with the command: a helper there would hide the
difference.
"""

from __future__ import annotations

import argparse
from typing import Any

from cablefx.cli.numbers import add_number, parse_float, parse_int
from cablefx.config import ranges as R
from cablefx.config.errors import ConfigError


def add_preset(parser: argparse.ArgumentParser) -> None:
    """``--preset NAME`` (default quick)."""
    parser.add_argument(
        "--preset", default="quick", metavar="NAME", help="quick (default) or paper"
    )


def add_workers(parser: argparse.ArgumentParser) -> None:
    """``--workers W``: parallel processes; read it with :func:`workers_arg`."""
    add_number(parser, "--workers", R.WORKERS, "parallel processes (default: all cores)", "W")


def workers_arg(text: str | None) -> int | None:
    """``--workers`` as an int in ``ranges.WORKERS`` (None when absent); ConfigError otherwise."""
    return parse_int("--workers", text, R.WORKERS)


def add_ray(parser: argparse.ArgumentParser, what: str) -> None:
    """``--ray [ADDRESS]``; ``what`` is the work that goes to Ray ("run", "simulate")."""
    parser.add_argument(
        "--ray",
        nargs="?",
        const="local",
        default=None,
        metavar="ADDRESS",
        help=f"{what} on Ray: no ADDRESS starts a local instance; 'auto' or HOST:PORT joins a "
        "cluster",
    )


def ray_arg(text: str | None) -> str | None:
    """``--ray`` as given (None when absent); ConfigError for an empty address."""
    if text is not None and not text.strip():
        raise ConfigError("--ray ADDRESS must not be empty (omit it to start a local instance)")
    return text


def add_corruption(parser: argparse.ArgumentParser) -> None:
    """``--noise-mm σ`` and ``--missing P`` (both default 0); read them with :func:`corruption`."""
    add_number(parser, "--noise-mm", R.NOISE_MM, "measurement noise", "σ", default="0")
    add_number(parser, "--missing", R.PROBABILITY, "missing-point probability", "P", default="0")


def corruption(args: argparse.Namespace) -> dict[str, float]:
    """``{"noise_mm": σ (mm), "missing": P}`` from ``args``; ConfigError when out of range."""
    return {
        "noise_mm": parse_float("--noise-mm", args.noise_mm, R.NOISE_MM),
        "missing": parse_float("--missing", args.missing, R.PROBABILITY),
    }


def add_cable(parser: argparse.ArgumentParser, what: str) -> None:
    """``--cable FILE``: a cable file (``CableSpec.save``, ``cablefx identify``); ``what`` says
    what the command does with it. Read it with :func:`cable_arg`."""
    parser.add_argument("--cable", metavar="FILE", help=f"cable file (JSON): {what}")


def cable_arg(path: str | None) -> Any:
    """The ``CableSpec`` of ``--cable`` (None when absent).

    Raises
    ------
    ConfigError
        Missing or not JSON, or a field missing, unknown or outside its range (named, with the
        range).
    """
    if path is None:
        return None
    from cablefx.config.cable import CableSpec

    return CableSpec.load(path)

"""The one number parser of the ``cablefx`` command line.

Numbers are parsed here rather than by argparse so that every bad argument gets the
dispatcher's one-line error (a ``ConfigError`` naming the option, its range and the text)
instead of argparse's usage block. The ranges come from :mod:`cablefx.config.ranges`, the same
ones the config dataclasses enforce, and :func:`with_range` puts them into ``--help``.
"""

from __future__ import annotations

import math
from typing import Any

from cablefx.config.errors import ConfigError
from cablefx.config.ranges import Range


def with_range(text: str, rng: Range) -> str:
    """``text`` for ``--help`` with the option's allowed range appended."""
    return f"{text}; range {rng}"


def add_number(
    parser: Any, flag: str, rng: Range, text: str, metavar: str | None = None, **kwargs: Any
) -> None:
    """Declare a numeric option whose ``--help`` shows its range; parse it with ``parse_*``.

    Parameters
    ----------
    parser : argparse.ArgumentParser or argument group
        Where the option goes.
    flag : str
        The option, e.g. ``"--seed"``.
    rng : Range
        Its allowed values, appended to ``text`` (:func:`with_range`).
    text : str
        The help text.
    metavar : str, optional
        The value's name in ``--help``.
    **kwargs
        Further ``add_argument`` keywords (``default``, ``nargs``); the value stays text, so
        that :func:`parse_int` / :func:`parse_float` give the one-line error.
    """
    parser.add_argument(flag, metavar=metavar, help=with_range(text, rng), **kwargs)


def parse_int(name: str, text: str | int | None, rng: Range) -> int | None:
    """``text`` as an integer inside ``rng`` (None stays None).

    Parameters
    ----------
    name : str
        The option, e.g. ``"--seed"``: named in the error.
    text : str, int or None
        The command-line text ("12", " 12 "); floats such as "1.5" or "1e3" are refused.
    rng : Range
        Allowed values.

    Raises
    ------
    ConfigError
        Not an integer, or out of range.
    """
    if text is None:
        return None
    if isinstance(text, bool):
        raise ConfigError(f"{name} must be an integer in {rng}, got {text!r}")
    try:
        value = int(text)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be an integer in {rng}, got {text!r}") from None
    if not rng.contains(value):
        raise ConfigError(f"{name} must be in {rng}, got {value}")
    return value


def parse_float(name: str, text: str | float | None, rng: Range) -> float | None:
    """``text`` as a finite float inside ``rng`` (None stays None).

    Raises
    ------
    ConfigError
        Not a number, NaN or infinite, or out of range.
    """
    if text is None:
        return None
    if isinstance(text, bool):
        raise ConfigError(f"{name} must be a number in {rng}, got {text!r}")
    try:
        value = float(text)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"{name} must be a number in {rng}, got {text!r}") from None
    if not math.isfinite(value) or not rng.contains(value):
        raise ConfigError(f"{name} must be a finite number in {rng}, got {text}")
    return value


def parse_float_list(name: str, text: str | None, rng: Range) -> list[float] | None:
    """Comma-separated numbers, each a finite float inside ``rng`` (None stays None)."""
    if text is None:
        return None
    items = str(text).split(",")
    if any(not t.strip() for t in items):
        raise ConfigError(f"{name} must be comma-separated numbers, got {text!r}")
    return [parse_float(name, t.strip(), rng) for t in items]  # type: ignore[misc]


def parse_int_list(name: str, text: str | None, rng: Range) -> list[int] | None:
    """Comma-separated integers, each inside ``rng`` (None stays None)."""
    if text is None:
        return None
    items = [t for t in str(text).split(",")]
    if not items or any(not t.strip() for t in items):
        raise ConfigError(f"{name} must be comma-separated integers, got {text!r}")
    return [parse_int(name, t.strip(), rng) for t in items]  # type: ignore[misc]

"""The ``cablefx`` command. Each sub-command lives in its own module, imported only when used.

A sub-command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path
from typing import NoReturn

from cablefx import __version__

COMMANDS: dict[str, str] = {
    "simulate": "cablefx.cli.simulate",
    "configure": "cablefx.cli.configure",
    "train": "cablefx.cli.train",
    "evaluate": "cablefx.cli.evaluate",
    "import": "cablefx.cli.importing",
    "export": "cablefx.cli.export",
    "experiment": "cablefx.cli.experiment",
    "control": "cablefx.cli.control",
    "reproduce": "cablefx.cli.reproduce",
    "identify": "cablefx.cli.identify",
}


class UsageError(Exception):
    """A command line argparse cannot parse (unknown option, missing value)."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error becomes one line through :func:`main` instead of a usage
    block and ``SystemExit``."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see {self.prog} --help)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = _Parser(
        prog="cablefx",
        description="Learn and compensate the wrench a heavy cable exerts on a robot.",
    )
    parser.add_argument("--version", action="version", version=f"cablefx {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, modname in COMMANDS.items():
        mod = importlib.import_module(modname)
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_module=mod)
    return parser


def _os_error(exc: OSError) -> str:
    """One line for an OSError: what failed, on which file, and why."""
    why = exc.strerror or type(exc).__name__
    name = exc.filename
    if isinstance(exc, (FileExistsError, NotADirectoryError)) and name is not None:
        # mkdir(exist_ok=True) and open() below a file: a file sits where a directory belongs.
        here = Path(os.fsdecode(name))
        for p in (here, *here.parents):
            if p.exists() and not p.is_dir():
                return f"{p} is a file where a directory is expected ({why})"
    if exc.filename is not None and exc.filename2 is not None:
        return f"{why}: {exc.filename} -> {exc.filename2}"
    if exc.filename is not None:
        return f"{why}: {exc.filename}"
    return str(exc) or why


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code.

    Every failure ends as one line on stderr, ``cablefx COMMAND: error: ...``, and a non-zero
    code: 2 for an expected failure (a bad argument or input, a ``CablefxError``; an OS error
    such as an unwritable ``--out`` or a file where a directory is expected; memory
    exhausted), 130 when interrupted, and 70 for an internal error (a bug: set
    ``CABLEFX_DEBUG=1`` to see its traceback). See docs/design.md, "Errors".
    """
    from cablefx.config.errors import CablefxError

    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(f"cablefx: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help and --version
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    if args.command is None:
        parser.print_help()
        return 2
    where = f"cablefx {args.command}: error:"
    blank = _blank_option(args)
    if blank is not None:
        # An empty path or number is never meant: "--run ''" used to mean "no run" and start
        # the whole benchmark.
        print(f"{where} {_one_line(blank)} must not be empty", file=sys.stderr)
        return 2
    try:
        return int(args._module.run(args) or 0)
    except CablefxError as exc:
        print(f"{where} {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{where} {_one_line(_os_error(exc))}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"{where} out of memory (try fewer episodes, a shorter duration or fewer workers)",
              file=sys.stderr)  # fmt: skip
        return 2
    except KeyboardInterrupt:
        print(f"cablefx {args.command}: interrupted; finished work is kept", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the last resort: one line, never a traceback
        if os.environ.get("CABLEFX_DEBUG"):
            raise
        name = type(exc).__name__
        print(f"{where} internal error ({name}: {_one_line(str(exc))}); this is a bug, please "
              "report it (CABLEFX_DEBUG=1 shows the traceback)", file=sys.stderr)  # fmt: skip
        return 70


def _blank_option(args: argparse.Namespace) -> str | None:
    """The first option given an empty (or all-blank) value, as ``--name``; None if none."""
    for dest, value in vars(args).items():
        values = value if isinstance(value, list) else [value]
        if dest not in ("command", "_module") and any(
            isinstance(v, str) and not v.strip() for v in values
        ):
            return "NAME" if dest == "name" else "--" + dest.replace("_", "-")
    return None


def _one_line(text: str) -> str:
    """``text`` on one line: messages that quote a file may hold newlines, and arguments may
    hold control characters (shown escaped, e.g. ``\\x1e``, which would break the line)."""
    text = " ".join(text.replace("\t", " ").replace("\r", " ").split("\n"))
    shown = "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in text)
    return " ".join(shown.split()) or "(no message)"

"""The ``cablefx`` command. Each sub-command lives in its own module, imported only when used.

A sub-command module defines ``HELP`` (one line), ``add_arguments(parser)`` and
``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from cablefx import __version__

COMMANDS: dict[str, str] = {
    "simulate": "cablefx.cli.simulate",
    "configure": "cablefx.cli.configure",
    "train": "cablefx.cli.train",
    "evaluate": "cablefx.cli.evaluate",
    "export": "cablefx.cli.export",
    "experiment": "cablefx.cli.experiment",
    "control": "cablefx.cli.control",
    "reproduce": "cablefx.cli.reproduce",
}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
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


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    from cablefx.config.errors import CablefxError

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(args._module.run(args) or 0)
    except CablefxError as exc:
        print(f"cablefx {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"cablefx {args.command}: interrupted; finished work is kept", file=sys.stderr)
        return 130

"""The ``heeltoe`` console script: one sub-command per module of :mod:`sim.cli`."""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import sys

from planner.errors import HeeltoeError

#: Sub-commands in the order ``heeltoe --help`` lists them.
COMMANDS = (
    "scenarios", "check", "plan", "model", "run", "torques", "replay", "plot", "info", "sweep",
    "report",
)  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="heeltoe",
        description="Heel-to-toe walking testbench (Tazaki et al. 2023) on MuJoCo and Pinocchio.",
    )
    parser.add_argument(
        "--version",
        action="store_true",
        help="print the versions of heeltoe, Python and the libraries it runs on, and exit",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        modname = f"sim.cli.{name}"
        if importlib.util.find_spec(modname) is None:
            continue
        importlib.import_module(modname).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.version:
        from sim.versions import versions

        for name, v in versions().items():
            print(f"{name:<20} {v}")
        return 0
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except HeeltoeError as exc:
        print(f"heeltoe {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # the reader of stdout went away (`heeltoe plan X | head`)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1

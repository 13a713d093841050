"""``heeltoe scenarios``: the shipped scenarios, each with its description.

Any of the names it prints can stand in for a scenario file (``heeltoe run talos_fast_hold``).
"""

from __future__ import annotations

import argparse

import scenarios


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "scenarios",
        help="list the shipped scenarios (their names can stand in for a scenario file)",
        description="List the scenarios shipped with heeltoe, with their descriptions. Each "
        "name can be given wherever a scenario file is expected.",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    names = scenarios.names()
    width = max(map(len, names))
    for name in names:
        print(f"{name:<{width}}  {scenarios.description(name)}")
    print(f"\n({len(names)} scenarios in {scenarios.directory()})")
    return 0

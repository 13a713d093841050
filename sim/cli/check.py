"""``heeltoe check SCENARIO``: check every table of a scenario without planning or simulating.

Loads the scenario (``[planner]``, ``[sole]``, the walk), then checks the tables the planner
carries untouched (``[robot]``, ``[controller]``) as ``heeltoe run`` does. Exit status 0 when
the scenario is valid, 2 with the one-line error otherwise.
"""

from __future__ import annotations

import argparse

import scenarios


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "check",
        help="check every table of a scenario (no planning, no simulation)",
        description="Check a scenario file as heeltoe run would, without running it.",
    )
    p.add_argument("scenario", help="scenario TOML file, or the name of a shipped scenario")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from planner.scenario import load_scenario
    from sim.run import check_scenario

    sc = load_scenario(scenarios.resolve(args.scenario))
    for line in check_scenario(sc):
        print(f"ok  {line}")
    print(f"{sc.path}: valid")
    return 0

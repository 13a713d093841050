"""``heeltoe run [SCENARIO]``: plan, then simulate the walk in MuJoCo at 1 kHz, print a summary.

Exit status: 0 when the robot walked the whole scenario, 1 when it fell (or the run was
interrupted), 2 on bad input (via ``sim.cli``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import scenarios
from sim.disturbance import parse_push
from sim.run import REPLAN_DEFAULT, run_scenario


class FilterPassesDefault:
    """``--dynamics-filter``'s default: the passes of ``DynamicsFilterParams``, read (and its
    heavy module imported) only when the help is printed."""

    def __str__(self) -> str:
        from control.dynamics_filter import DynamicsFilterParams

        return str(DynamicsFilterParams().iterations)


def filter_passes(args: argparse.Namespace) -> int | None:
    """The ``--dynamics-filter`` count given on the command line (None: the default)."""
    value = args.dynamics_filter
    return None if isinstance(value, FilterPassesDefault) else value


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run",
        help="plan and simulate a scenario in MuJoCo, print the run summary",
        description="Plan the scenario, simulate it headless at 1 ms with the whole-body "
        "controller and print the run summary (JSON). Exit status 1 if the robot falls.",
    )
    add_scenario_arguments(p)
    p.add_argument("--summary", metavar="OUT.json", help="also write the summary to this file")
    p.add_argument(
        "--qp",
        metavar="BACKEND",
        default=None,
        help="QP back end of the inverse dynamics: daqp (default), osqp (native, "
        "warm-started), qpsolvers:<solver>",
    )
    p.add_argument("--log", metavar="RUN.mcap", help="write an MCAP log of the run")
    p.add_argument(
        "--log-rate",
        metavar="HZ",
        type=float,
        default=100.0,
        help="rate of /tf, /sim/state and /scene/markers in the log (>= 100 Hz, default 100; "
        "the /ts time series are always logged every 1 ms tick)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    add_replan_arguments(p)
    # live view (sim.viewer.live)
    p.add_argument(
        "--live",
        action="store_true",
        help="serve the run live to Foxglove (WebSocket on 127.0.0.1, started before planning, "
        "paced at real time); works with --log",
    )
    p.add_argument(
        "--live-port",
        metavar="PORT",
        type=int,
        default=None,
        help="port of the live view (default 8765; 0: a free port)",
    )
    p.add_argument(
        "--live-fast",
        action="store_true",
        help="live view as fast as the simulation runs (not paced at real time)",
    )
    p.set_defaults(func=run_command)


def add_replan_arguments(p: argparse.ArgumentParser) -> None:
    """``--push`` (repeatable), ``--replan`` / ``--no-replan``."""
    from sim.disturbance import PUSH_FORMAT

    p.add_argument(
        "--push",
        metavar=PUSH_FORMAT,
        action="append",
        default=[],
        help="push the robot: a force (N, world) from T s for DURATION s (default 0.1) at the "
        "origin of BODY (default: the upper torso, Talos torso_2_link); repeatable; adds to "
        "the scenario's [[disturbances]]",
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--replan",
        dest="replan",
        action="store_true",
        default=None,
        help="replan both planner stages in the loop from the measured state"
        + (" (the default)" if REPLAN_DEFAULT else ""),
    )
    g.add_argument(
        "--no-replan",
        dest="replan",
        action="store_false",
        help="track the plan made before the run, open loop"
        + ("" if REPLAN_DEFAULT else " (the default)"),
    )


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """The optional SCENARIO (a file, or the name of a shipped scenario; default: the Talos
    walk that must succeed) and ``--dynamics-filter PASSES`` (checked by
    :func:`sim.run.dynamics_filter_params`)."""
    p.add_argument(
        "scenario",
        nargs="?",
        default=scenarios.DEFAULT,
        help="scenario TOML file, or the name of a shipped scenario (heeltoe scenarios lists "
        f"them; default: {scenarios.DEFAULT})",
    )
    p.add_argument(
        "--dynamics-filter",
        metavar="PASSES",
        type=int,
        default=FilterPassesDefault(),
        help="passes of the whole-body correction of the plan's CoM (control.dynamics_filter; "
        "default: %(default)s; 0: the CoM as planned)",
    )


def live_arguments(args: argparse.Namespace) -> dict[str, Any]:
    """``run_scenario``'s live-view keywords from ``--live``, ``--live-port``, ``--live-fast``
    (a one-line error when the last two come without ``--live``)."""
    from planner.errors import HeeltoeError
    from sim.viewer.live import DEFAULT_PORT, check_port

    if not args.live and (args.live_port is not None or args.live_fast):
        raise HeeltoeError("--live-port and --live-fast need --live")
    port = DEFAULT_PORT if args.live_port is None else check_port(args.live_port)
    return {"live": args.live, "live_port": port, "live_fast": args.live_fast}


def run_command(args: argparse.Namespace) -> int:
    summary = run_scenario(
        scenarios.resolve(args.scenario),
        args.qp,
        args.log,
        progress=not args.no_progress,
        log_rate_hz=args.log_rate,
        filter_passes=filter_passes(args),
        pushes=tuple(parse_push(x) for x in args.push),
        replan=args.replan,
        **live_arguments(args),
    )
    text = json.dumps(summary, indent=2)
    print(text)
    if args.summary:
        Path(args.summary).write_text(text + "\n", encoding="utf-8")
    if summary["fell"]:
        print(
            f"heeltoe run: the robot fell at t = {summary['fall_time_s']:.3f} s "
            f"({summary['fall_reason']})",
            file=sys.stderr,
        )
        return 1
    return 0 if summary["ended"] == "completed" else 1

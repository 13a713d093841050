"""``heeltoe report SWEEPS_DIR --out DIR``: docs/results.md from the experiments' sweeps.

Reads each experiment's rows (``DIR/results/<name>.csv``) and, where it needs them, its runs'
logs (``DIR/results/logs/<name>/``), and writes ``DIR/results.md`` with its figures in
``DIR/figures/`` (:mod:`sim.analysis.report`). ``--run`` first runs the sweeps whose rows or
logs are missing, ``--rerun`` all of them (``heeltoe sweep`` underneath).
"""

from __future__ import annotations

import argparse
import sys
import time


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "report",
        help="write docs/results.md (the paper's experiments) from the sweeps' tables",
        description="Write DIR/results.md and its figures from the experiments' sweep tables "
        "(the sweep files in SWEEPS_DIR, rows in DIR/results/); --run runs the sweeps that "
        "have no rows yet, --rerun all of them.",
    )
    p.add_argument(
        "sweeps",
        metavar="SWEEPS_DIR",
        nargs="?",
        help="directory of the experiments' sweeps (default: the shipped scenarios/sweeps)",
    )
    p.add_argument("--out", metavar="DIR", required=True, help="where results.md goes")
    p.add_argument("--results", metavar="DIR", help="sweep tables (default: DIR/results)")
    p.add_argument(
        "--logs", metavar="DIR", help="the runs' MCAP logs (default: the results dir's logs/)"
    )
    g = p.add_mutually_exclusive_group()
    g.add_argument("--run", action="store_true", help="run the sweeps whose rows are missing")
    g.add_argument("--rerun", action="store_true", help="run every sweep again")
    p.add_argument("--only", metavar="NAME", nargs="+", default=(), help="only these experiments")
    p.add_argument("--workers", metavar="N", type=int, help="worker processes of the sweeps")
    p.add_argument("--timeout", metavar="S", type=float, help="time limit of each run (s)")
    p.add_argument("--ray", metavar="ADDRESS", nargs="?", const="local", help="run on Ray")
    p.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=report_command)


def report_command(args: argparse.Namespace) -> int:
    from planner.errors import HeeltoeError
    from sim.analysis.report import write_report

    if args.workers is not None and args.workers < 1:
        raise HeeltoeError(f"--workers: {args.workers} not allowed; allowed: >= 1")
    t0 = time.perf_counter()

    def say(text: str) -> None:
        if not args.no_progress:
            print(f"heeltoe report: {time.perf_counter() - t0:6.1f} s  {text}", file=sys.stderr)

    import scenarios

    path = write_report(
        args.sweeps or scenarios.directory() / "sweeps",
        args.out,
        results=args.results,
        logs=args.logs,
        run=args.run,
        rerun=args.rerun,
        only=tuple(args.only),
        workers=args.workers,
        timeout_s=args.timeout,
        ray_address=args.ray,
        progress=not args.no_progress,
        say=say,
    )
    print(f"heeltoe report: wrote {path}")
    return 0

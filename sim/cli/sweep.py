"""``heeltoe sweep SWEEP.toml``: run a scenario many times with fields overridden.

The sweep file names a base scenario and a grid (or a list) of overrides by dotted name
(:mod:`sim.sweep.spec`); every run is validated before the first one starts. Rows go to a CSV
as runs finish (:mod:`sim.sweep.table`). Exit status: 0 when every run has a row (whatever
its walk did), 1 when the sweep was interrupted, 2 on bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from planner.errors import HeeltoeError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="run a scenario many times with fields overridden (process pool or Ray), "
        "one CSV row per run",
        description="Run every combination of a sweep file's overrides of a base scenario "
        "(docs/scenarios.md, 'Sweeps') on a local process pool or on Ray and write one CSV "
        "row per run: the overrides, status and reason, wall and set-up time, and every "
        "summary field.",
    )
    p.add_argument("sweep", help="sweep TOML file")
    p.add_argument(
        "--out", metavar="RESULTS.csv", help="results table (default: the sweep file's name, .csv)"
    )
    p.add_argument(
        "--workers",
        metavar="N",
        type=int,
        help="worker processes (default: the number of cores); with --ray and no address, "
        "the CPUs of the local Ray instance",
    )
    p.add_argument(
        "--ray",
        metavar="ADDRESS",
        nargs="?",
        const="local",
        help="run the runs as Ray tasks: on a new local Ray instance, or on the cluster at "
        "ADDRESS (auto, host:6379, ray://host:10001); needs pip install 'heeltoe[cluster]'",
    )
    p.add_argument(
        "--timeout", metavar="S", type=float, help="time limit of each run (s of wall time)"
    )
    p.add_argument("--logs", metavar="DIR", help="write an MCAP log of each run into DIR")
    p.add_argument("--resume", action="store_true", help="run only the runs not yet in --out")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    p.add_argument("--no-progress", action="store_true", help="no progress line on stderr")
    p.add_argument(
        "--list", action="store_true", help="validate the sweep and list its runs; run nothing"
    )
    p.add_argument(
        "--write-scenarios",
        metavar="DIR",
        help="write each run's scenario to DIR/run<N>.toml (for heeltoe run); run nothing",
    )
    p.set_defaults(func=sweep_command)


def sweep_command(args: argparse.Namespace) -> int:
    from sim.sweep.execute import log_path, run_sweep
    from sim.sweep.spec import load_sweep

    if args.workers is not None and args.workers < 1:
        raise HeeltoeError(f"--workers: {args.workers} not allowed; allowed: >= 1")
    if args.timeout is not None and not args.timeout > 0:
        raise HeeltoeError(f"--timeout: {args.timeout:g} not allowed; allowed: > 0 s")
    if args.resume and args.overwrite:
        raise HeeltoeError("--resume and --overwrite: give one of them")
    sweep = load_sweep(args.sweep)
    if args.list or args.write_scenarios:
        total = len(sweep.runs)
        if args.write_scenarios:
            out = Path(args.write_scenarios)
            out.mkdir(parents=True, exist_ok=True)
            for r in sweep.runs:
                path = Path(log_path(out, r.index, total)).with_suffix(".toml")
                head = f"# {sweep.path}, run {r.index}: {r.describe()}\n"
                if r.options:
                    flags = ", ".join(f"{k} = {v!r}" for k, v in r.options)
                    head += f"# run with the options {flags} (heeltoe run flags: --qp, ...)\n"
                path.write_text(head + r.text, encoding="utf-8")
        print(f"{sweep.path}: {total} runs of {sweep.base}")
        for r in sweep.runs:
            print(f"  run {r.index}: {r.describe()}")
        return 0
    outcome = run_sweep(
        sweep,
        args.out,
        workers=args.workers,
        ray_address=args.ray,
        timeout_s=args.timeout,
        logs=args.logs,
        resume=args.resume,
        overwrite=args.overwrite,
        progress=not args.no_progress,
    )
    counts = ", ".join(f"{n} {s}" for s, n in sorted(outcome.counts.items())) or "none"
    where = f"{sum(outcome.counts.values())} of {outcome.total} rows"
    if outcome.interrupted:
        print(
            f"heeltoe sweep: interrupted; {where} in {outcome.out} ({counts}); "
            "--resume runs the rest",
            file=sys.stderr,
        )
        return 1
    resumed = f", {outcome.skipped} already there" if outcome.skipped else ""
    print(f"heeltoe sweep: {where} in {outcome.out} ({counts}{resumed})")
    return 0

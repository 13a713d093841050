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

#: The scenario ``heeltoe run`` walks when none is given (a Talos walk that must succeed).
DEFAULT_SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "talos_flat.toml"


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
    p.set_defaults(func=run_command)


def add_scenario_arguments(p: argparse.ArgumentParser) -> None:
    """The optional SCENARIO (default: the Talos walk that must succeed) and
    ``--dynamics-filter PASSES`` (checked by :func:`dynamics_filter_params`)."""
    p.add_argument(
        "scenario",
        nargs="?",
        default=str(DEFAULT_SCENARIO),
        help=f"scenario TOML (default: {DEFAULT_SCENARIO.name})",
    )
    p.add_argument(
        "--dynamics-filter",
        metavar="PASSES",
        type=int,
        default=None,
        help="passes of the whole-body correction of the plan's CoM (control.dynamics_filter; "
        "default: DynamicsFilterParams.iterations; 0: the CoM as planned)",
    )


def longest_step(footsteps: Any) -> float:
    """Longest forward distance between consecutive footsteps (m)."""
    xs = [f.x for f in footsteps]
    return max((abs(b - a) for a, b in zip(xs[:-1], xs[1:], strict=True)), default=0.0)


def scenario_robot(sc: Any) -> Any:
    """The robot a scenario names in ``[robot] name``; a one-line ScenarioError otherwise."""
    import models
    from planner.errors import ScenarioError

    names = ", ".join(models.list_robots())
    name = sc.robot.get("name")
    if not isinstance(name, str):
        problem = "missing" if name is None else f"must be a string, got {name!r}"
        raise ScenarioError(
            sc.path, "robot.name", f"{problem}; heeltoe run needs [robot] name = one of {names}"
        )
    try:
        return models.get_robot(name)
    except models.UnknownRobotError:
        raise ScenarioError(
            sc.path, "robot.name", f"unknown robot {name!r}; choose one of {names}"
        ) from None


def dynamics_filter_params(passes: int | None) -> Any:
    """``DynamicsFilterParams`` with ``passes`` iterations (None: the default); a negative
    count is a one-line HeeltoeError naming ``--dynamics-filter``."""
    from dataclasses import replace

    from control.dynamics_filter import DynamicsFilterParams
    from planner.errors import HeeltoeError

    if passes is not None and passes < 0:
        raise HeeltoeError(f"--dynamics-filter: {passes} not allowed; allowed: >= 0")
    dyn = DynamicsFilterParams()
    return dyn if passes is None else replace(dyn, iterations=passes)


def run_scenario(
    path: str,
    qp: str | None = None,
    log: str | None = None,
    progress: bool = True,
    log_rate_hz: float = 100.0,
    filter_passes: int | None = None,
) -> dict[str, Any]:
    """Plan and simulate scenario ``path``; returns the run summary (docs/architecture.md).

    ``log`` names an MCAP file to write, with poses and states at ``log_rate_hz``;
    ``filter_passes`` overrides the passes of the plan's dynamics filter (None: default).
    """
    from dataclasses import replace

    from control.qp_backends import make_backend
    from planner.plan import plan as make_plan
    from planner.scenario import load_scenario
    from sim.controller_config import scenario_controller
    from sim.mcap_log import MIN_RATE_HZ, LogError
    from sim.runner import RunOptions, Simulation

    dyn = dynamics_filter_params(filter_passes)  # before planning
    if log and not log_rate_hz >= MIN_RATE_HZ:  # before planning: nothing is written
        raise LogError(
            f"--log-rate: {log_rate_hz:g} Hz not allowed; allowed: >= {MIN_RATE_HZ:g} Hz"
        )
    sc = load_scenario(path)
    robot = scenario_robot(sc)
    controller = scenario_controller(sc)  # the scenario's [controller] overrides
    if qp:
        controller = replace(controller, qp_backend=qp)
    backend = controller.qp_backend
    make_backend(backend)  # unknown name: one-line error before planning
    pl = make_plan(sc)
    options = RunOptions(controller=controller, dynamics_filter=dyn)
    sim = Simulation(pl, robot, sc.sole, options)
    logger = None
    if log:
        from sim.mcap_log import McapLogger

        logger = McapLogger(
            log,
            mj_model=sim.mj_model,
            scenario_text=sc.text,
            scenario_path=sc.path,
            plan=sim.plan,
            joint_names=sim.jmap.joint_names,
            rate_hz=log_rate_hz,
            metadata={"robot": robot.name, "qp_backend": backend},
        )
    summary: dict[str, Any] = {"scenario": sc.path, "robot": robot.name, "qp_backend": backend}
    try:
        res = sim.run(
            logger=logger,
            progress=progress,
            step_period_s=sc.timing.ssp + sc.timing.dsp,
        )
        summary.update(res)
    except Exception:
        if logger is not None:
            logger.close({**summary, "ended": "error"})
            logger = None
        raise
    summary["longest_step_m"] = longest_step(sc.footsteps)
    summary["dynamics_filter_mm"] = sim.dynamics_filter_mm
    order = (
        "scenario",
        "robot",
        "qp_backend",
        "ended",
        "fell",
        "fall_time_s",
        "fall_reason",
        "duration_s",
        "distance_m",
        "mean_speed_kmh",
        "peak_speed_kmh",
        "longest_step_m",
        "zmp_rms_mm",
        "zmp_peak_mm",
        "zmp_world_rms_mm",
        "weight_rms",
        "weight_peak",
        "qp_failures",
        "dynamics_filter_mm",
        "real_time_factor",
    )
    summary = {k: summary[k] for k in order}
    if logger is not None:
        logger.close(summary)
    return summary


def run_command(args: argparse.Namespace) -> int:
    summary = run_scenario(
        args.scenario,
        args.qp,
        args.log,
        progress=not args.no_progress,
        log_rate_hz=args.log_rate,
        filter_passes=args.dynamics_filter,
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

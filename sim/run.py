"""Running a scenario: plan it, simulate it in MuJoCo, return the run summary.

The library behind ``heeltoe run`` (and ``heeltoe torques``): :func:`run_scenario` is the
whole path scenario file -> planner -> controller -> MuJoCo -> summary (and MCAP log).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.footsteps import step_lengths

if TYPE_CHECKING:
    from control.dynamics_filter import DynamicsFilterParams
    from models.description import RobotDescription
    from planner.replan import ReplanParams
    from planner.scenario import Disturbance, Scenario
    from sim.runner import Simulation
    from sim.viewer.live import LiveView


def scenario_robot(sc: Scenario) -> RobotDescription:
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


def check_scenario(sc: Scenario) -> list[str]:
    """Check the tables of scenario ``sc`` that the planner carries untouched: ``[robot]``
    (when it names a robot) and ``[controller]``; a one-line ScenarioError at the first
    mistake. Returns what was checked (for ``heeltoe check``)."""
    from sim.controller_config import scenario_controller

    checked = ["[planner], [sole], the walk (loaded)"]
    if sc.robot:
        robot = scenario_robot(sc)
        checked.append(f"[robot] name = {robot.name!r}")
    scenario_controller(sc)
    checked.append(f"[controller] ({len(sc.controller)} overrides)")
    if sc.disturbances:
        check_disturbances(sc, scenario_robot(sc))
        checked.append(f"[[disturbances]] ({len(sc.disturbances)}, bodies on the MuJoCo model)")
    return checked


def check_disturbances(
    sc: Scenario, robot: RobotDescription, extra: tuple[Disturbance, ...] = ()
) -> None:
    """The bodies of the scenario's pushes (and ``extra`` ones from ``--push``) exist on the
    robot's MuJoCo model; a one-line ScenarioError naming the field otherwise."""
    from sim.disturbance import Pushes
    from sim.mjmodel import build_mujoco_model

    pushes, fields = disturbance_list(sc, extra)
    if pushes:
        Pushes(build_mujoco_model(robot, sc.sole), robot, pushes, sc.path, fields)


def disturbance_list(
    sc: Scenario, extra: tuple[Disturbance, ...] = ()
) -> tuple[tuple[Disturbance, ...], list[str]]:
    """(the scenario's pushes and ``extra`` ones, the error field of each)."""
    fields = [f"disturbances[{i}].body" for i in range(len(sc.disturbances))]
    fields += ["--push"] * len(extra)
    return (*sc.disturbances, *extra), fields


#: whether ``heeltoe run`` replans in the loop unless told (--replan / --no-replan)
REPLAN_DEFAULT = True


def scenario_replan(sc: Scenario) -> ReplanParams:
    """``planner.replan.ReplanParams`` with the scenario's ``[replan]`` overrides."""
    from planner.replan import ReplanParams

    overrides: dict[str, Any] = dict(sc.replan)  # each value checked against its field's type
    return ReplanParams(**overrides)


def dynamics_filter_params(passes: int | None) -> DynamicsFilterParams:
    """``DynamicsFilterParams`` with ``passes`` iterations (None: the default); a negative
    count is a one-line HeeltoeError naming ``--dynamics-filter``."""
    from dataclasses import replace

    from control.dynamics_filter import DynamicsFilterParams
    from planner.errors import HeeltoeError

    if passes is not None and passes < 0:
        raise HeeltoeError(f"--dynamics-filter: {passes} not allowed; allowed: >= 0")
    dyn = DynamicsFilterParams()
    return dyn if passes is None else replace(dyn, iterations=passes)


def scenario_simulation(
    sc: Scenario, filter_passes: int | None = None, replan: bool = False
) -> Simulation:
    """The simulation of scenario ``sc`` as ``heeltoe run`` builds it: its plan, its robot,
    its ``[controller]`` overrides, the dynamics filter with ``filter_passes`` (None: the
    default) and, with ``replan``, replanning with its ``[replan]`` settings; no
    disturbances, log or live view."""
    from planner.plan import plan as make_plan
    from sim.controller_config import scenario_controller
    from sim.runner import RunOptions, Simulation

    options = RunOptions(
        controller=scenario_controller(sc),
        dynamics_filter=dynamics_filter_params(filter_passes),
        replan=scenario_replan(sc) if replan else None,
    )
    return Simulation(make_plan(sc), scenario_robot(sc), sc.sole, options)


def run_scenario(
    path: str | Path | Scenario,
    qp: str | None = None,
    log: str | None = None,
    progress: bool = True,
    log_rate_hz: float = 100.0,
    filter_passes: int | None = None,
    live: bool = False,
    live_port: int = 8765,
    live_fast: bool = False,
    pushes: tuple[Disturbance, ...] = (),
    replan: bool | None = None,
) -> dict[str, Any]:
    """Plan and simulate scenario ``path`` (a file, or a validated ``Scenario``); returns the
    run summary (docs/architecture.md).

    ``log`` names an MCAP file to write, with poses and states at ``log_rate_hz``;
    ``filter_passes`` overrides the passes of the plan's dynamics filter (None: default).
    ``live``: serve the run to Foxglove on 127.0.0.1:``live_port`` (started before planning,
    its address printed on stderr; :mod:`sim.viewer.live`), paced at real time unless
    ``live_fast``.
    ``pushes``: ``planner.scenario.Disturbance`` pushes added to the scenario's (``--push``);
    ``replan``: replan in the loop (None: ``REPLAN_DEFAULT``), with the scenario's
    ``[replan]`` settings.
    """
    from dataclasses import replace

    from control.qp import make_backend
    from planner.plan import plan as make_plan
    from planner.scenario import Scenario, load_scenario
    from sim.controller_config import scenario_controller
    from sim.log.mcap_log import MIN_RATE_HZ, LogError
    from sim.progress import Progress
    from sim.runner import RunOptions, Simulation

    dyn = dynamics_filter_params(filter_passes)  # before planning
    if log and not log_rate_hz >= MIN_RATE_HZ:  # before planning: nothing is written
        raise LogError(
            f"--log-rate: {log_rate_hz:g} Hz not allowed; allowed: >= {MIN_RATE_HZ:g} Hz"
        )
    sc = path if isinstance(path, Scenario) else load_scenario(path)
    robot = scenario_robot(sc)
    controller = scenario_controller(sc)  # the scenario's [controller] overrides
    if qp:
        controller = replace(controller, qp_backend=qp)
    backend = controller.qp_backend
    make_backend(backend)  # unknown name: one-line error before planning
    live_view = start_live_view(live_port, live_fast) if live else None  # before planning
    logger = None
    try:
        bar = Progress() if progress else None
        if bar is not None:
            bar.stage(f"planning {sc.name} ({len(sc.footsteps)} footsteps)")
        pl = make_plan(sc)
        disturbances, fields = disturbance_list(sc, tuple(pushes))
        use_replan = REPLAN_DEFAULT if replan is None else bool(replan)
        options = RunOptions(
            controller=controller,
            dynamics_filter=dyn,
            replan=scenario_replan(sc) if use_replan else None,
            disturbances=disturbances,
            disturbance_fields=tuple(fields),
            scenario_path=sc.path,
        )
        sim = Simulation(pl, robot, sc.sole, options, status=bar.stage if bar else None)
        reach = leg_reach_mm(sim)  # of the plan the run starts with (replans replace it)
        if log or live_view is not None:
            from sim.log.mcap_log import McapLogger

            logger = McapLogger(
                log or None,
                mj_model=sim.mj_model,
                scenario_text=sc.text,
                scenario_path=sc.path,
                plan=sim.plan,
                joint_names=sim.jmap.joint_names,
                rate_hz=log_rate_hz,
                metadata={"robot": robot.name, "qp_backend": backend},
                process=live_view.process if live_view is not None else None,
                pace=live_view.pace if live_view is not None else None,
            )
        summary: dict[str, Any] = {"scenario": sc.path, "robot": robot.name,
                                   "qp_backend": backend}  # fmt: skip
        try:
            res = sim.run(
                logger=logger,
                progress=bar or False,
                step_period_s=sc.timing.ssp + sc.timing.dsp,
            )
            summary.update(res)
        except BaseException:  # an error, or a sweep's time limit (sim.sweep.task)
            if logger is not None:
                logger.close({**summary, "ended": "error"})
                logger = None
            raise
    finally:
        if live_view is not None and sys.exc_info()[0] is not None:
            live_view.close()  # the run failed or never started: stop the server
    summary["longest_step_m"] = float(np.max(np.abs(step_lengths(sc.footsteps))))
    summary["dynamics_filter_mm"] = sim.dynamics_filter_mm
    summary["leg_reach_mm"] = reach
    summary["reach_drop_mm"] = round(1e3 * sim.reach_drop_m, 1)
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
        "leg_reach_mm",
        "reach_drop_mm",
        "real_time_factor",
        "torque_saturation_pct",
        "torque_demand_peak",
        "torque_hf_share",
        "disturbances",
        "replan",
        "torque_clip_pct",
        "ik_bounded_pct",
    )
    summary = {k: summary[k] for k in order}
    if logger is not None:
        logger.close(summary)  # finishes the file and stops the live view's server
    return summary


def leg_reach_mm(sim: Simulation, t_from: float = 0.0) -> dict[str, float | None]:
    """The summary's ``leg_reach_mm``: the largest distance (mm) by which the plan of ``sim``
    puts an ankle beyond its stretched leg, over both legs, while the foot is in the air
    (``swing``) and in contact (``contact``), sampled every tick from ``t_from`` (s) to the
    plan's end (:mod:`control.leg_reach`; > 0: out of reach; None: no such phase, or less
    than two ticks left)."""
    from control.leg_reach import plan_reach
    from models import reference_configuration

    pl = sim.plan
    t = t_from + np.arange(int(np.floor((pl.duration - t_from) / sim.dt + 1e-9)) + 1) * sim.dt
    out: dict[str, float | None] = {"swing": None, "contact": None}
    if t.size < 2:
        return out
    legs = plan_reach(
        sim.pin_model, reference_configuration(sim.robot, sim.pin_model), sim.robot.feet, t,
        pl.evaluate(t),
    )  # fmt: skip
    for part in ("swing", "contact"):
        vals = [getattr(r, f"{part}_max_m") for r in legs]
        vals = [v for v in vals if v is not None]
        out[part] = 1000.0 * max(vals) if vals else None
    return out


def start_live_view(port: int, fast: bool) -> LiveView:
    """The live view of ``heeltoe run --live`` (:class:`sim.viewer.live.LiveView`), its
    address printed on stderr."""
    from sim.viewer.live import LiveView

    view = LiveView(port, fast=fast)
    print(f"heeltoe run: {view.banner()}", file=sys.stderr, flush=True)
    return view

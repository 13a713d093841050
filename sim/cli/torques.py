"""``heeltoe torques [SCENARIO]``: the joint torques the plan needs, against the motor limits.

Plans the scenario, applies the dynamics filter exactly as ``heeltoe run`` does, replays the
plan through the loop's IK (kinematics only) and computes with RNEA the joint torques that
walking it exactly would take in single support (:mod:`control.torque_demand`). Prints, per
leg joint and role (stance / swing), the 95th and 99th percentile and the maximum of
|tau| / limit over single support, the upper-body joints that need the most, and the plan's
own peak CoM speed over one step period; per joint also the largest |velocity| / limit of the
replay and the share of single support in which the IK holds it at its velocity limit; per
leg, how far the plan's ankle lies beyond the stretched leg's reach (:mod:`control.leg_reach`),
largest in swing and in contact, and for how long. No
MuJoCo step is taken: the numbers belong to the plan and the IK, not to the controller. Exit
status 0, 2 on bad input.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

import scenarios
from sim.cli.run import add_scenario_arguments, filter_passes

if TYPE_CHECKING:
    from control.dynamics_filter import ReplayResult
    from models.description import RobotDescription
    from planner.scenario import Scenario
    from sim.runner import Simulation

#: percentiles of |tau| / limit reported per joint
PERCENTILES = (95.0, 99.0)
#: a joint whose |velocity| is within this share of its limit moves at the limit (the IK's
#: bound holds it there exactly)
SPEED_TOL = 1e-6


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "torques",
        help="joint torques the plan needs in single support, against the motor limits",
        description="Replay the (dynamics-filtered) plan through the controller's IK and print "
        "the joint torques exact tracking would take in single support (RNEA), as fractions of "
        "the motors' effort limits: is the plan feasible for the robot?",
    )
    add_scenario_arguments(p)
    p.add_argument("--json", metavar="OUT.json", help="also write the figures to this file")
    p.set_defaults(func=run)


def scenario_replay(
    path: str, filter_passes: int | None = None
) -> tuple[Scenario, RobotDescription, Simulation, ReplayResult]:
    """The IK's kinematic replay of scenario ``path``'s plan, with the loop's IK and the
    dynamics-filtered plan built exactly as for ``heeltoe run``: (scenario, robot
    description, ``sim.runner.Simulation``, ``control.dynamics_filter.ReplayResult``)."""
    from control.dynamics_filter import replay
    from planner.scenario import load_scenario
    from sim.run import scenario_simulation

    sc = load_scenario(path)
    sim = scenario_simulation(sc, filter_passes)
    return sc, sim.robot, sim, replay(sim.controller.ik.fresh(), sim.plan, sim.dt)


def torque_report(path: str, filter_passes: int | None = None) -> dict[str, Any]:
    """Figures of ``heeltoe torques`` for scenario ``path`` (see the module docstring)."""
    from control.torque_demand import single_support_torques
    from sim.summary import KMH_PER_MPS, peak_window_speed

    sc, robot, sim, res = scenario_replay(path, filter_passes)
    right, left = robot.feet
    feet = (right.sole_frame, left.sole_frame)

    def contacts(t: float) -> tuple[bool, bool]:
        s = sim.plan.sample(t)
        return s.contact_r, s.contact_l

    demand = single_support_torques(sim.pin_model, res, contacts, feet)
    period = sc.timing.ssp + sc.timing.dsp
    ref = sim.plan.evaluate(res.t)
    mid = 0.5 * (ref["foot_r_pos"][:, :2] + ref["foot_l_pos"][:, :2])
    joints: list[dict[str, Any]] = []

    def add(name: str, role: str, limit: float, r: np.ndarray, speed: np.ndarray) -> None:
        stats = {f"p{p:g}": float(np.percentile(r, p)) for p in PERCENTILES}
        joints.append(
            {"joint": name, "role": role, "limit_nm": float(limit), **stats, "max": float(r.max()),
             "speed_max": float(speed.max()),
             "at_speed_limit_pct": 100.0 * float(np.mean(speed >= 1.0 - SPEED_TOL))}
        )  # fmt: skip

    names, limits = demand.joint_names, demand.limits
    if demand.t.size:
        speed = demand.speed_ratio
        for role in ("stance", "swing"):
            r, v = demand.leg_ratio(role), demand.leg_ratio(role, speed)
            for i in range(r.shape[1]):
                pair = f"{names[demand.legs[0][i]]} / {names[demand.legs[1][i]]}"
                add(pair, role, limits[demand.legs[0][i]], r[:, i], v[:, i])
        in_legs = set(np.concatenate(demand.legs).tolist())
        ratio = demand.ratio
        for j in range(len(names)):
            if j not in in_legs:
                add(names[j], "upper body", limits[j], ratio[:, j], speed[:, j])
    reach = leg_reach_report(sim, robot, res.t, ref)
    return {
        "scenario": sc.path,
        "robot": robot.name,
        "dynamics_filter_mm": sim.dynamics_filter_mm,
        "plan_peak_speed_kmh": KMH_PER_MPS * peak_window_speed(res.t, res.com[:, :2], mid, period),
        "single_support_ticks": int(demand.t.size),
        "joints": joints,
        "reach": reach,
    }


def leg_reach_report(
    sim: Simulation, robot: RobotDescription, t: np.ndarray, ref: dict[str, np.ndarray]
) -> list[dict[str, Any]]:
    """Per leg (right, left), from the plan sampled at times ``t`` (N,) as ``ref``
    (``Plan.evaluate``): the stretched length and the largest hip-to-ankle excess over it in
    swing and in contact, with their times, and the time out of reach (:mod:`control.leg_reach`)."""
    from control.leg_reach import plan_reach
    from models import reference_configuration

    q_ref = reference_configuration(robot, sim.pin_model)
    mm = lambda x: None if x is None else 1000.0 * x  # noqa: E731
    return [
        {"leg": r.side, "length_m": r.length_m,
         "swing_max_mm": mm(r.swing_max_m), "swing_max_t": r.swing_max_t,
         "contact_max_mm": mm(r.contact_max_m), "contact_max_t": r.contact_max_t,
         "out_of_reach_s": r.out_of_reach_s}
        for r in plan_reach(sim.pin_model, q_ref, robot.feet, t, ref)
    ]  # fmt: skip


def format_report(rep: dict[str, Any], upper_body_rows: int = 6) -> str:
    """Text table of :func:`torque_report`: leg joints by role, the upper-body joints with
    the highest 95th percentile, and the joints over their limit for more than 5 % of single
    support."""
    pk = [f"p{p:g}" for p in PERCENTILES]
    head = f"{'joint':44s} {'role':10s} {'limit N m':>9s} " + " ".join(f"{k:>6s}" for k in pk)
    head += f" {'max':>6s}   {'speed max':>9s} {'% at speed limit':>16s}"
    lines = [
        f"scenario {rep['scenario']} ({rep['robot']}): plan peak CoM speed "
        f"{rep['plan_peak_speed_kmh']:.2f} km/h over one step period; dynamics filter residual "
        f"(mm) {rep['dynamics_filter_mm']}",
        f"|tau| / limit over {rep['single_support_ticks']} single-support ticks (RNEA on the "
        "IK's replay of the plan), and |velocity| / limit (the IK keeps to the limit):",
        head,
    ]
    legs = [j for j in rep["joints"] if j["role"] != "upper body"]
    upper = sorted(
        (j for j in rep["joints"] if j["role"] == "upper body"), key=lambda j: -j[pk[0]]
    )[:upper_body_rows]
    for j in legs + upper:
        vals = " ".join(f"{j[k]:6.2f}" for k in (*pk, "max"))
        lines.append(
            f"{j['joint']:44s} {j['role']:10s} {j['limit_nm']:9.1f} {vals}   "
            f"{j['speed_max']:9.2f} {j['at_speed_limit_pct']:16.1f}"
        )
    over = [f"{j['joint']} ({j['role']}, {j[pk[0]]:.2f})" for j in rep["joints"] if j[pk[0]] > 1]
    lines.append(
        "over the limit for more than 5 % of single support: " + (", ".join(over) or "none")
    )
    lines.append(
        "leg reach: the plan's hip-to-ankle distance beyond the stretched leg (mm, > 0: out of "
        "reach; hip at its standing offset from the CoM):"
    )
    for r in rep["reach"]:
        parts = [
            f"{part} {r[f'{part}_max_mm']:+6.1f} at {r[f'{part}_max_t']:5.2f} s"
            for part in ("swing", "contact")
            if r[f"{part}_max_mm"] is not None
        ]
        lines.append(
            f"  {r['leg']:5s} leg {1000 * r['length_m']:.0f} mm: largest in "
            + ", in ".join(parts)
            + f"; out of reach for {r['out_of_reach_s']:.2f} s"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    rep = torque_report(scenarios.resolve(args.scenario), filter_passes(args))
    print(format_report(rep))
    if args.json:
        Path(args.json).write_text(json.dumps(rep, indent=2) + "\n", encoding="utf-8")
    return 0

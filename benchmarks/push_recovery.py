"""The push-recovery table: walk x direction x impulse x timing, with and without replanning.

Each case walks a whole scenario in the real loop (``sim.runner.Simulation``, as ``heeltoe
run`` does) with one 0.1 s push on the robot's upper torso (Talos: torso_2_link), and records
whether the robot walked to the end. The walks:

- ``flat``: ``talos_flat`` (0.3 m flat-footed steps, CoM 0.88 m), pushed in its third single
  support (left foot on the ground, the right foot swinging);
- ``heeltoe``: ``talos_push_heeltoe`` (0.6 m heel-to-toe steps, CoM 0.88 m), pushed in its
  fourth single support (right foot on the ground, the left foot swinging).

Directions forward (+x), backward, left (+y), right; impulses 10, 20, 40, 60 N s (100 to 600 N
for 0.1 s); timings: early single support (the push starts 0.05 s into it), mid single
support (centred on its middle), double support (it starts with the double support after
that single support, 0.1 s long: all of it).

    python -W ignore benchmarks/push_recovery.py [--jobs 2] [--walks flat heeltoe]
        [--impulses 10 20 40 60] [--replan off on] [--period S] [--no-dcm]
        [--set NAME=VALUE ...] [--out push_recovery.json]
    python -W ignore benchmarks/push_recovery.py --trace WALK,DIRECTION,TIMING,IMPULSE
        [--replan on|off] [--set NAME=VALUE ...]
    python -W ignore benchmarks/push_recovery.py --capture [--walks ...] [--impulses ...]

``--set`` overrides a replanning setting (a field of ``planner.replan.ReplanParams`` or of
``sim.replan.ReplanSchedule``, ``NAME=VALUE``) or, with a dotted name, any scenario value as
``walks_table.py --set`` does (``controller.accel.kp_base=400``), in every case, to compare
settings. Prints one row per walk, direction and timing: survived (``ok``) or the time of
the fall, per impulse, without / with replanning; ``--out`` also writes every run's summary
(JSON).
``--trace`` walks one case in this process and prints, tick by tick, what its replans did
(with how far each new plan puts an ankle beyond its stretched leg, :mod:`control.leg_reach`)
and where the feet met or left the ground against the plan (:func:`trace_case`).
``--capture`` prints, without walking, how far the pendulum's DCM gets beyond the stance
sole's outer edge after a lateral push towards that foot, at best (:func:`capture_bounds`).
Each run is one process of the pool (``--jobs``, niced by 10).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import walks_table

WALKS = {"flat": ("talos_flat", 3), "heeltoe": ("talos_push_heeltoe", 4)}
DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0),
              "right": (0.0, -1.0)}  # fmt: skip
TIMINGS = ("early SSP", "mid SSP", "DSP")
DURATION_S = 0.1
#: the push-recovery target: these pushes survived in every direction on both walks
TARGET_TIMING, TARGET_IMPULSE = "mid SSP", 40.0
#: ``--trace`` reports a swing foot on the ground at least this long before its touchdown (s)
EARLY_S = 0.02


def push_time(phases, ssp_index: int, timing: str) -> float:
    """Start (s) of the push for a timing in the ``ssp_index``-th (1-based) single support."""
    ssp = [p for p in phases if p.kind != "D"][ssp_index - 1]
    if timing == "early SSP":
        return ssp.t_start + 0.05
    if timing == "mid SSP":
        return 0.5 * (ssp.t_start + ssp.t_end) - 0.5 * DURATION_S
    return ssp.t_end  # the double support that follows


def case_simulation(case: dict, records: bool = False):
    """(simulation, push start s, step period s) of one case, built as ``heeltoe run`` builds a
    pushed walk; ``records``: keep every tick's record (for ``--trace``)."""
    from dataclasses import fields, replace

    import scenarios
    from planner.plan import plan as make_plan
    from planner.scenario import Disturbance, load_scenario, parse_scenario
    from sim.controller_config import scenario_controller
    from sim.replan import ReplanSchedule
    from sim.run import scenario_replan, scenario_robot
    from sim.runner import RunOptions, Simulation

    settings = case.get("set", {})
    dotted = tuple((k, v) for k, v in settings.items() if "." in k)
    if dotted:
        sc = parse_scenario(walks_table.variant(case["scenario"], dotted), case["scenario"])
    else:
        sc = load_scenario(scenarios.resolve(case["scenario"]))
    pl = make_plan(sc)
    t = push_time(pl.phases, case["ssp_index"], case["timing"])
    f = case["impulse"] / DURATION_S
    dx, dy = DIRECTIONS[case["direction"]]
    push = Disturbance("push", None, t, DURATION_S, (f * dx, f * dy, 0.0))
    schedule = ReplanSchedule(
        period_s=case.get("period_s", 0.0),
        dcm_error_m=ReplanSchedule.dcm_error_m if case.get("dcm", True) else 0.0,
    )
    params = scenario_replan(sc)
    for name, value in settings.items():
        if "." in name:
            continue
        if name in {f.name for f in fields(params)}:
            params = replace(params, **{name: value})
        else:
            schedule = replace(schedule, **{name: value})
    opt = RunOptions(
        controller=scenario_controller(sc),
        replan=params if case["replan"] else None,
        replan_schedule=schedule,
        disturbances=(push,),
        scenario_path=sc.path,
        records=records,
    )
    return Simulation(pl, scenario_robot(sc), sc.sole, opt), t, sc.timing.ssp + sc.timing.dsp


def run_case(case: dict) -> dict:
    """One walk with one push (in a worker process)."""
    os.nice(10)
    wall = time.perf_counter()
    sim, t, period = case_simulation(case)
    summary = sim.run(step_period_s=period)
    return {
        **case,
        "push_t": t,
        "fell": summary["fell"],
        "fall_time_s": summary["fall_time_s"],
        "fall_reason": summary["fall_reason"],
        "wall_s": time.perf_counter() - wall,
        "summary": summary,
    }


def _mm(v) -> str:
    return "(" + ", ".join(f"{1e3 * x:+.0f}" for x in v) + ") mm"


def plan_reach_text(sim, t: float) -> str:
    """How far the simulation's plan, from time ``t`` on, puts an ankle beyond its stretched
    leg (:func:`sim.run.leg_reach_mm`), largest in swing and in contact, in mm."""
    from sim.run import leg_reach_mm

    worst = {k: "-" if v is None else f"{v:+.0f}" for k, v in leg_reach_mm(sim, t).items()}
    return f"reach from now on: swing {worst['swing']} mm, contact {worst['contact']} mm"


def trace_case(case: dict) -> None:
    """Walk one case tick by tick and print what its replans and its feet did: each replan
    (reason, the filtered DCM and CoM errors it was given before the deadbands, the
    re-anchoring shift, each footstep it moved); each swing foot measured on the ground in the
    second half of its swing, ``EARLY_S`` or more before its planned touchdown (how early, how
    far from its footstep, how high its reference still is); each support foot off the ground
    for 10 ms or more while the plan gives it weight (how long, how high its sole frame rose);
    and each contact of a foot in which it slid by more than 5 mm: the horizontal velocity of
    the foot at its contacts' mean point (MuJoCo's contacts, ``mj_objectVelocity``) integrated
    over the contact (a rolling sole's contact point is at rest)."""
    import mujoco
    import numpy as np

    from planner.phases import phase_index

    sim, t_push, _ = case_simulation(case, records=True)
    rp, m, d = sim.replanner, sim.mj_model, sim.mj_data
    dt = sim.dt
    names = [f.sole_frame for f in sim.robot.feet]
    bodies = [int(m.site_bodyid[m.site(n).id]) for n in names]
    slide = [None, None]  # (start s, integrated horizontal slide (2,)) of a contact
    off = [None, None]  # (start s, sole height at the start, highest) of a support foot lifted
    early_seen = [-1.0, -1.0]  # the planned touchdown already reported, per foot
    vel6 = np.zeros(6)
    what = f"{case['direction']} push of {case['impulse']:g} N s at {t_push:.3f} s"
    print(f"{case['walk']} ({case['scenario']}), {what} for {DURATION_S} s, "
          f"replanning {'on' if rp else 'off'}")  # fmt: skip
    while sim.k < sim.n_ticks and not sim.fell:
        k = sim.k
        why = rp.due(k) if rp is not None else None
        if why is not None:
            dcm, com = rp.dcm_error.copy(), rp.com_error.copy()
            steps0 = [(f.x, f.y) for f in sim.plan.footsteps]
            fails = rp.stats.failures
        rec = sim.step()
        t = k * dt
        if why is not None:
            if rp.stats.failures > fails:
                print(f"{t:7.3f} replan ({why}) failed: {rp.stats.last_error}")
            else:
                motion = rp.last.motion
                moves = []  # every footstep (an early touchdown's landed one too), less the
                for j, xy0 in enumerate(steps0):  # re-anchoring
                    f = sim.plan.footsteps[j]
                    dxy = np.array([f.x, f.y]) - motion.point(np.array(xy0))
                    if np.hypot(*dxy) > 1e-3:
                        moves.append(f"{j}: {_mm(dxy)}")
                print(
                    f"{t:7.3f} replan ({why}): DCM error {_mm(dcm)}, CoM error {_mm(com)}, "
                    f"shift {_mm(motion.shift[:2])}, turn {np.degrees(motion.yaw):+.1f} deg; "
                    f"footsteps moved: {', '.join(moves) or 'none'}; {plan_reach_text(sim, t)}"
                )
        ref = rec.ref
        for i, side in enumerate(("r", "l")):
            touching = getattr(rec, f"contact_{side}_meas")
            if touching and not getattr(ref, f"contact_{side}"):
                ph = sim.plan.phases[int(phase_index(sim.plan.phases, t))]
                lowering = getattr(ref, f"foot_{side}_vel")[2] <= 0.0
                late = 2.0 * t > ph.t_start + ph.t_end
                if late and ph.swing_to is not None and lowering and early_seen[i] != ph.t_end:
                    early_seen[i] = ph.t_end
                    f = sim.plan.footsteps[ph.swing_to]
                    gap = np.array([f.x, f.y]) - d.site(names[i]).xpos[:2]
                    above = getattr(ref, f"foot_{side}_pos")[2] - d.site(names[i]).xpos[2]
                    if ph.t_end - t >= EARLY_S:
                        print(
                            f"{t:7.3f} {names[i]} on the ground {ph.t_end - t:.3f} s before its "
                            f"planned touchdown, {_mm(gap)} from its footstep, its reference "
                            f"{1e3 * above:.0f} mm above it"
                        )
            z = float(d.site(names[i]).xpos[2])
            loaded = getattr(ref, f"contact_{side}") and getattr(ref, f"w_{side}") > 0.2
            if loaded and not touching:
                off[i] = (t, z, z) if off[i] is None else (off[i][0], off[i][1], max(off[i][2], z))
            elif off[i] is not None:
                t0, z0, z1 = off[i]
                off[i] = None
                if t - t0 >= 0.01 - 1e-9:
                    print(
                        f"{t:7.3f} {names[i]} back on the ground after {t - t0:.3f} s off it "
                        f"(from {t0:.3f} s) while the plan gave it weight, its sole frame up to "
                        f"{1e3 * (z1 - z0):.0f} mm higher"
                    )
            pts = [d.contact[c].pos for c in range(d.ncon)
                   if bodies[i] in (m.geom_bodyid[d.contact[c].geom1],
                                    m.geom_bodyid[d.contact[c].geom2])]  # fmt: skip
            if pts:
                mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, bodies[i], vel6, 0)
                r = np.mean(pts, axis=0) - d.xpos[bodies[i]]
                v = vel6[3:] + np.cross(vel6[:3], r)
                if slide[i] is None:
                    slide[i] = (t, np.zeros(2))
                slide[i][1][:] += v[:2] * dt
            elif slide[i] is not None:
                t0, total = slide[i]
                slide[i] = None
                if np.hypot(*total) > 5e-3:
                    print(f"{t:7.3f} {names[i]} slid {_mm(total)} in its contact from {t0:.3f} s")
    print(f"fell at {sim.k * dt:.3f} s" if sim.fell else "walked to the end")


def capture_bounds(walks, impulses) -> None:
    """Print, for each walk and timing, the LIPM's bound on the lateral pushes towards the
    stance foot (of the single support holding the push, or following it): no step can go to
    that side (``min_width`` > 0: the feet do not cross), so only the stance sole holds the
    DCM xi = c + c'/omega. Best case: the CoP on the sole's outer edge from the push's start,
    where xi's distance e beyond that edge grows as e' = omega e + F / (m omega); at the push's
    end (duration T) e = e0 exp(omega T) + F / (m omega^2) (exp(omega T) - 1). e > 0: the
    DCM has left the sole, and only a later step of the stance foot, after the other has
    taken the load, can catch it. e0 is the plan's (offline, unpushed)."""
    import math

    import numpy as np
    import pinocchio as pin

    import models
    import scenarios
    from planner.lipm import G
    from planner.phases import phase_index
    from planner.plan import plan as make_plan
    from planner.scenario import load_scenario
    from sim.run import scenario_robot

    imps = " | ".join(f"{i:g} N s" for i in impulses)
    print("LIPM bound on lateral pushes towards the stance foot: the DCM beyond that sole's outer")
    print("edge with the CoP on the edge from the push's start (mm; > 0: off the sole)\n")
    print(f"| walk | timing | stance foot, push | at the push's start | {imps} |")
    print("| --- | --- | --- | --- |" + " --- |" * len(impulses))
    for w in walks:
        sc = load_scenario(scenarios.resolve(WALKS[w][0]))
        pl = make_plan(sc)
        mass = pin.computeTotalMass(models.build_pinocchio(scenario_robot(sc)))
        omega = math.sqrt(G / sc.planner.com_height)
        grow = math.exp(omega * DURATION_S)
        for tm in TIMINGS:
            t = push_time(pl.phases, WALKS[w][1], tm)
            k = int(phase_index(pl.phases, np.array(t + 1e-9)))
            ssp = next(q for q in pl.phases[k:] if q.kind != "D")
            stance = "left" if ssp.kind == "L" else "right"
            side = 1.0 if stance == "left" else -1.0  # the push's direction along y
            smp = pl.sample(t)
            foot = smp.foot_l_pos if stance == "left" else smp.foot_r_pos
            xi = smp.com[1] + smp.com_vel[1] / omega
            e0 = side * (xi - foot[1]) - 0.5 * sc.sole.width
            cells = []
            for imp in impulses:
                f = imp / DURATION_S
                e = e0 * grow + f / (mass * omega**2) * (grow - 1.0)
                cells.append(f"{1e3 * e:+.0f}")
            direction = "left" if side > 0 else "right"
            print(f"| {w} | {tm} | {stance}, {direction} | {1e3 * e0:+.0f} | " + " | ".join(cells)
                  + " |")  # fmt: skip


def parse_setting(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` of ``--set``: a ReplanParams or ReplanSchedule field and its value, or a
    dotted scenario name and a TOML value (:func:`walks_table.parse_set`)."""
    from dataclasses import fields

    from planner.replan import ReplanParams
    from sim.replan import ReplanSchedule

    name, _, value = text.partition("=")
    if "." in name:
        return walks_table.parse_set(text)
    known = {f.name: f for f in (*fields(ReplanParams), *fields(ReplanSchedule))}
    if name not in known or not value:
        raise SystemExit(
            f"--set: {text!r}; allowed: NAME=VALUE with NAME one of {', '.join(known)}"
        )
    if value.lower() in ("true", "false"):
        return name, value.lower() == "true"
    number = float(value)
    return name, int(number) if number.is_integer() and known[name].type == "int" else number


def parse_trace(text: str, replan: bool, period_s: float, dcm: bool, overrides: dict) -> dict:
    """The case of ``--trace WALK,DIRECTION,TIMING,IMPULSE``."""
    parts = [p.strip() for p in text.split(",")]
    ok = len(parts) == 4 and parts[0] in WALKS and parts[1] in DIRECTIONS and parts[2] in TIMINGS
    try:
        impulse = float(parts[3]) if ok else 0.0
    except ValueError:
        ok = False
    if not ok:
        raise SystemExit(
            f"--trace: {text!r}; allowed: WALK,DIRECTION,TIMING,IMPULSE with WALK one of "
            f"{', '.join(WALKS)}, DIRECTION one of {', '.join(DIRECTIONS)}, TIMING one of "
            f"{', '.join(TIMINGS)}, IMPULSE in N s"
        )
    walk = parts[0]
    return {"walk": walk, "scenario": WALKS[walk][0], "ssp_index": WALKS[walk][1],
            "direction": parts[1], "timing": parts[2], "impulse": impulse, "replan": replan,
            "period_s": period_s, "dcm": dcm, "set": overrides}  # fmt: skip


def cell(r: dict) -> str:
    return "ok" if not r["fell"] else f"fell {r['fall_time_s']:.2f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--walks", nargs="+", default=list(WALKS), choices=list(WALKS))
    ap.add_argument("--directions", nargs="+", default=list(DIRECTIONS), choices=list(DIRECTIONS))
    ap.add_argument("--timings", nargs="+", default=list(TIMINGS), choices=list(TIMINGS))
    ap.add_argument("--impulses", nargs="+", type=float, default=[10.0, 20.0, 40.0, 60.0])
    ap.add_argument("--replan", nargs="+", default=["off", "on"], choices=["off", "on"])
    ap.add_argument("--out", help="write every run (case and summary) to this JSON file")
    ap.add_argument(
        "--period",
        type=float,
        default=0.0,
        help="also replan every this many seconds of single support (s; 0: off)",
    )
    ap.add_argument("--no-dcm", action="store_true", help="no replans on the DCM error")
    ap.add_argument(
        "--set",
        nargs="+",
        default=[],
        metavar="NAME=VALUE",
        help="override a ReplanParams or ReplanSchedule field (a number or true/false), or "
        "a scenario value by its dotted name (a TOML value)",
    )
    ap.add_argument(
        "--trace",
        metavar="WALK,DIRECTION,TIMING,IMPULSE",
        help="walk one case (replanning on, unless --replan off) and print its replans, "
        "early touchdowns and sliding feet, e.g. flat,forward,mid SSP,25",
    )
    ap.add_argument(
        "--capture",
        action="store_true",
        help="print the LIPM's bound on lateral pushes towards the stance foot; walk nothing",
    )
    a = ap.parse_args()
    if a.capture:
        capture_bounds(a.walks, a.impulses)
        return
    overrides = dict(parse_setting(text) for text in a.set)
    dotted = tuple((k, v) for k, v in overrides.items() if "." in k)
    if dotted:
        walks_table.check(tuple(WALKS[w][0] for w in a.walks), dotted)
    cases = [
        {"walk": w, "scenario": WALKS[w][0], "ssp_index": WALKS[w][1], "direction": d,
         "timing": tm, "impulse": imp, "replan": rp == "on", "period_s": a.period,
         "dcm": not a.no_dcm, "set": overrides}
        for w in a.walks for d in a.directions for tm in a.timings for imp in a.impulses
        for rp in a.replan
    ]  # fmt: skip
    if a.trace:
        trace_case(parse_trace(a.trace, a.replan != ["off"], a.period, not a.no_dcm, overrides))
        return
    print(f"command: python benchmarks/push_recovery.py {' '.join(sys.argv[1:])}")
    print(f"{len(cases)} runs, {a.jobs} at a time")
    sys.stdout.flush()
    t0 = time.perf_counter()
    with ProcessPoolExecutor(a.jobs) as pool:
        results = list(pool.map(run_case, cases))
    by = {(r["walk"], r["direction"], r["timing"], r["impulse"], r["replan"]): r for r in results}
    imps = " | ".join(f"{i:g} N s" for i in a.impulses)
    print("\nsurvived (ok) or fell at t s; each cell: without replanning / with replanning\n")
    print(f"| walk | direction | timing | {imps} |")
    print("| --- | --- | --- |" + " --- |" * len(a.impulses))
    for w in a.walks:
        for d in a.directions:
            for tm in a.timings:
                cells = []
                for imp in a.impulses:
                    parts = [cell(by[(w, d, tm, imp, rp == "on")]) for rp in a.replan]
                    cells.append(" / ".join(parts))
                print(f"| {w} | {d} | {tm} | " + " | ".join(cells) + " |")
    for rp in a.replan:
        n = sum(not r["fell"] for r in results if r["replan"] == (rp == "on"))
        tot = sum(r["replan"] == (rp == "on") for r in results)
        target = [r for r in results if r["replan"] == (rp == "on")
                  and r["timing"] == TARGET_TIMING and r["impulse"] == TARGET_IMPULSE]  # fmt: skip
        print(f"replanning {rp}: {n} of {tot} survived", end="")
        if target:
            saved = [f"{r['walk']} {r['direction']}" for r in target if not r["fell"]]
            print(f"; the target's {TARGET_IMPULSE:g} N s pushes in {TARGET_TIMING}: "
                  f"{len(saved)} of {len(target)} ({', '.join(saved) or 'none'})",
                  end="")  # fmt: skip
        print()
    print(f"wall time {time.perf_counter() - t0:.0f} s")
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            json.dump(results, f, indent=1, default=float)


if __name__ == "__main__":
    main()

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

``--set`` overrides a replanning setting (a field of ``planner.replan.ReplanParams`` or of
``sim.replan.ReplanSchedule``) in every case, to compare settings. Prints one row per walk,
direction and timing: survived (``ok``) or the time of the fall, per
impulse, without / with replanning; ``--out`` also writes every run's summary (JSON).
Each run is one process of the pool (``--jobs``, niced by 10).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor

WALKS = {"flat": ("talos_flat", 3), "heeltoe": ("talos_push_heeltoe", 4)}
DIRECTIONS = {"forward": (1.0, 0.0), "backward": (-1.0, 0.0), "left": (0.0, 1.0),
              "right": (0.0, -1.0)}  # fmt: skip
TIMINGS = ("early SSP", "mid SSP", "DSP")
DURATION_S = 0.1


def push_time(phases, ssp_index: int, timing: str) -> float:
    """Start (s) of the push for a timing in the ``ssp_index``-th (1-based) single support."""
    ssp = [p for p in phases if p.kind != "D"][ssp_index - 1]
    if timing == "early SSP":
        return ssp.t_start + 0.05
    if timing == "mid SSP":
        return 0.5 * (ssp.t_start + ssp.t_end) - 0.5 * DURATION_S
    return ssp.t_end  # the double support that follows


def run_case(case: dict) -> dict:
    """One walk with one push (in a worker process)."""
    os.nice(10)
    import scenarios
    from planner.plan import plan as make_plan
    from planner.scenario import Disturbance, load_scenario
    from sim.controller_config import scenario_controller
    from sim.run import scenario_replan, scenario_robot
    from sim.runner import RunOptions, Simulation

    sc = load_scenario(scenarios.resolve(case["scenario"]))
    pl = make_plan(sc)
    t = push_time(pl.phases, case["ssp_index"], case["timing"])
    f = case["impulse"] / DURATION_S
    dx, dy = DIRECTIONS[case["direction"]]
    push = Disturbance("push", None, t, DURATION_S, (f * dx, f * dy, 0.0))
    from dataclasses import fields, replace

    from sim.replan import ReplanSchedule

    schedule = ReplanSchedule(
        period_s=case.get("period_s", 0.0),
        dcm_error_m=ReplanSchedule.dcm_error_m if case.get("dcm", True) else 0.0,
    )
    params = scenario_replan(sc)
    for name, value in case.get("set", {}).items():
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
    )
    wall = time.perf_counter()
    sim = Simulation(pl, scenario_robot(sc), sc.sole, opt)
    summary = sim.run(step_period_s=sc.timing.ssp + sc.timing.dsp)
    return {
        **case,
        "push_t": t,
        "fell": summary["fell"],
        "fall_time_s": summary["fall_time_s"],
        "fall_reason": summary["fall_reason"],
        "wall_s": time.perf_counter() - wall,
        "summary": summary,
    }


def parse_setting(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` of ``--set``: a ReplanParams or ReplanSchedule field and its value."""
    from dataclasses import fields

    from planner.replan import ReplanParams
    from sim.replan import ReplanSchedule

    name, _, value = text.partition("=")
    known = {f.name: f for f in (*fields(ReplanParams), *fields(ReplanSchedule))}
    if name not in known or not value:
        raise SystemExit(
            f"--set: {text!r}; allowed: NAME=VALUE with NAME one of {', '.join(known)}"
        )
    if value.lower() in ("true", "false"):
        return name, value.lower() == "true"
    number = float(value)
    return name, int(number) if number.is_integer() and known[name].type == "int" else number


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
        help="override a ReplanParams or ReplanSchedule field (a number or true/false)",
    )
    a = ap.parse_args()
    overrides = dict(parse_setting(text) for text in a.set)
    cases = [
        {"walk": w, "scenario": WALKS[w][0], "ssp_index": WALKS[w][1], "direction": d,
         "timing": tm, "impulse": imp, "replan": rp == "on", "period_s": a.period,
         "dcm": not a.no_dcm, "set": overrides}
        for w in a.walks for d in a.directions for tm in a.timings for imp in a.impulses
        for rp in a.replan
    ]  # fmt: skip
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
        print(f"replanning {rp}: {n} of {tot} survived")
    print(f"wall time {time.perf_counter() - t0:.0f} s")
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            json.dump(results, f, indent=1, default=float)


if __name__ == "__main__":
    main()

"""Cost of replanning: per replan on the planner alone, and in the 1 kHz loop.

1. The planner alone (``planner.replan.replan``): every phase boundary and the middle of every
   single support of the walk, from the plan's own state and from a state pushed by
   ``--push-mps`` (CoM velocity, forward and sideways), timed ``--repeats`` times each (the
   minimum per case, then median and worst over the cases), beside the offline ``plan()`` of
   the same scenario in the same process.
2. The loop (``sim.runner.Simulation.step``, as ``heeltoe run`` calls it, no push): the walk
   with replanning and without, ``--pairs`` times (fresh simulations). The two walks of a
   pair run interleaved, ``--block`` ticks of one, then of the other, the first of them
   alternating, each block timed: a shared host's speed changes by tens of per cent within
   seconds, and so slows both alike. Per pair: the real-time factor of each (simulated /
   wall time, and / the loop's CPU time), their ratio RTF(replan) / RTF(open loop), the
   replans' count, median and worst wall time, and their share of the loop's time; then the
   medians over the pairs.

    python -W ignore benchmarks/bench_replan.py [--scenario talos_heeltoe] [--pairs 2]
        [--repeats 5] [--push-mps 0.2] [--block 50] [--no-loop]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from dataclasses import replace

import numpy as np

import scenarios
from planner.lipm import G
from planner.plan import plan as make_plan
from planner.replan import plan_state, replan
from planner.scenario import load_scenario
from sim.controller_config import scenario_controller
from sim.run import scenario_replan, scenario_robot
from sim.runner import RunOptions, Simulation


def planner_alone(sc, repeats: int, push: float) -> None:
    t = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        p0 = make_plan(sc)
        t.append(time.perf_counter() - t0)
    print(f"offline plan(): {1e3 * min(t):.2f} ms (min of {repeats})")
    params = scenario_replan(sc)
    omega = math.sqrt(G / sc.planner.com_height)
    times = [float(k) for k in p0.com_zmp.t_knots[1:-2]]
    times += [0.5 * (ph.t_start + ph.t_end) for ph in p0.phases if ph.kind != "D"]
    for label, dv in (("own state", 0.0), (f"pushed {push:g} m/s", push)):
        costs, iters = [], []
        for t0 in times:
            st = plan_state(p0, t0)
            st = replace(st, dcm_error=np.array([dv, 0.5 * dv]) / omega)
            best = np.inf
            for _ in range(repeats):
                r = replan(p0, st, params)
                best = min(best, r.time_s)
            costs.append(1e3 * best)
            iters.append(r.plan.iterations)
        print(
            f"replan, {label:16s}: {len(costs)} cases, median {statistics.median(costs):.2f} ms, "
            f"worst {max(costs):.2f} ms; Gauss-Newton iterations median "
            f"{statistics.median(iters):.0f}, worst {max(iters)}"
        )


def loop_pair(sc, pl, robot, block: int) -> dict[bool, dict]:
    """The walk without and with replanning, interleaved: ``block`` ticks of one, then
    ``block`` of the other (which one goes first alternates), each block timed, until both
    end; a change of the machine's speed then slows both alike."""
    sims = {}
    for with_replan in (False, True):
        opt = RunOptions(
            controller=scenario_controller(sc),
            replan=scenario_replan(sc) if with_replan else None,
        )
        sims[with_replan] = Simulation(pl, robot, sc.sole, opt)
    wall = dict.fromkeys(sims, 0.0)
    cpu = dict.fromkeys(sims, 0.0)
    order = (False, True)
    while any(s.k < s.n_ticks and not s.fell for s in sims.values()):
        for key in order:
            sim = sims[key]
            t0, c0 = time.perf_counter(), time.thread_time()
            for _ in range(block):
                if sim.k >= sim.n_ticks or sim.fell:
                    break
                sim.step()
            wall[key] += time.perf_counter() - t0
            cpu[key] += time.thread_time() - c0
        order = order[::-1]
    out = {}
    for key, sim in sims.items():
        rp = sim.replanner.stats.times_s if sim.replanner is not None else []
        out[key] = {
            "rtf": sim.k * sim.dt / wall[key],
            "rtf_cpu": sim.k * sim.dt / cpu[key],
            "fell": sim.fell,
            "replans": len(rp),
            "replan_ms_median": 1e3 * statistics.median(rp) if rp else 0.0,
            "replan_ms_max": 1e3 * max(rp) if rp else 0.0,
            "share": sum(rp) / wall[key],
        }
    return out


def in_loop(sc, pairs: int, block: int) -> None:
    robot = scenario_robot(sc)
    pl = make_plan(sc)
    runs: dict[bool, list[dict]] = {False: [], True: []}
    ratios = []
    for i in range(pairs):
        pair = loop_pair(sc, pl, robot, block)
        o, r = pair[False], pair[True]
        for key in pair:
            runs[key].append(pair[key])
        ratios.append(r["rtf"] / o["rtf"])
        print(
            f"pair {i + 1}: RTF open loop {o['rtf']:.2f} (CPU {o['rtf_cpu']:.2f}), replanning "
            f"{r['rtf']:.2f} (CPU {r['rtf_cpu']:.2f}), ratio {ratios[-1]:.3f}"
            + (" FELL" if o["fell"] or r["fell"] else "")
            + f"; {r['replans']} replans, median {r['replan_ms_median']:.1f} ms, worst "
            f"{r['replan_ms_max']:.1f} ms, {100 * r['share']:.1f} % of the loop's time"
        )
        sys.stdout.flush()
    med = {k: {f: statistics.median(r[f] for r in v) for f in v[0]} for k, v in runs.items()}
    o, r = med[False], med[True]
    print(
        f"median over {pairs}: RTF open loop {o['rtf']:.2f} (CPU {o['rtf_cpu']:.2f}), "
        f"replanning {r['rtf']:.2f} (CPU {r['rtf_cpu']:.2f}); ratio {statistics.median(ratios):.3f}"
        f" (pairs {min(ratios):.3f}-{max(ratios):.3f}); replans {r['replans']:.0f}, median "
        f"{r['replan_ms_median']:.1f} ms, worst {r['replan_ms_max']:.1f} ms, "
        f"{100 * r['share']:.1f} % of the loop's time"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="talos_heeltoe")
    ap.add_argument("--pairs", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--push-mps", type=float, default=0.2)
    ap.add_argument("--block", type=int, default=50, help="ticks per interleaved block")
    ap.add_argument("--no-loop", action="store_true", help="the planner alone only")
    a = ap.parse_args()
    sc = load_scenario(scenarios.resolve(a.scenario))
    print(f"command: python benchmarks/bench_replan.py {' '.join(sys.argv[1:])}")
    print(f"scenario {sc.name}: {len(sc.footsteps)} footsteps")
    planner_alone(sc, a.repeats, a.push_mps)
    if not a.no_loop:
        in_loop(sc, a.pairs, a.block)


if __name__ == "__main__":
    main()

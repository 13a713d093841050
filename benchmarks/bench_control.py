"""Time per tick of each stage of the 1 kHz loop, and the real-time factor per QP back end.

Times the loop that ``heeltoe run`` runs: :meth:`sim.runner.Simulation.step` (plan sample,
state read, controller, delayed torque + ``mj_step``, contact measurement + run trace + fall
check), called exactly as :meth:`Simulation.run` calls it (no logger, no progress bar). The
walk (default ``scenarios/talos_short.toml``) first runs ``--skip-s`` of simulated time
untimed (the standing start), then ``--seconds`` timed, once per back end. Stage times come
from the timestamps the runner (``Simulation.stage_times_s``) and the controller
(``ControlOutput.stage_times_s``) keep. Prints median and 99th percentile per stage (us), the
tick, the real-time factor (simulated time / wall time of the timed loop), and the ratio of
the median tick to a bare ``mj_step`` (free fall from rest, no contacts) measured in the same
process, a machine-independent figure.

    python -W ignore benchmarks/bench_control.py [--scenario S.toml] [--seconds 3]
        [--skip-s 0.9] [--backends daqp osqp ...] [--repeat N]

With ``--repeat N`` the back ends are timed in turn N times (a fresh simulation each) and a
last line per back end gives the median tick and RTF over the runs: the host is shared, and
single runs vary with the other load.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

import models
from planner.plan import plan as make_plan
from planner.scenario import load_scenario
from sim.controller_config import scenario_controller
from sim.mjmodel import build_mujoco_model
from sim.runner import RunOptions, Simulation

ROOT = Path(__file__).resolve().parents[1]
BACKENDS = ("daqp", "osqp", "qpsolvers:daqp", "qpsolvers:proxqp", "qpsolvers:osqp")
#: stages: the controller's four (ik, dynamics = dynamics terms + desired wrenches, qp =
#: build + solve, pd), the runner's (sample, state read, mj_step incl. the torque write,
#: measure = contact + trace + fall check), mujoco = state + mj_step + measure, the tick
STAGES = ("sample", "ik", "dynamics", "qp", "pd", "state", "mj_step", "measure", "mujoco", "tick")


def run_backend(sc, pl, robot, backend: str, seconds: float, skip_s: float) -> dict:
    """Stage times (s) of ``seconds`` of ticks after ``skip_s`` untimed, real-time factors."""
    cp = replace(scenario_controller(sc), qp_backend=backend)
    sim = Simulation(pl, robot, sc.sole, RunOptions(controller=cp))
    n_skip = min(int(round(skip_s / sim.dt)), sim.n_ticks - 1)
    while sim.k < n_skip and not sim.fell:
        sim.step()
    n = min(int(round(seconds / sim.dt)), sim.n_ticks - sim.k)
    times = {s: np.zeros(n) for s in STAGES}
    clock = time.perf_counter
    t_loop = clock()
    c_loop = time.thread_time()
    k = 0
    while k < n and not sim.fell:
        t0 = clock()
        sim.step()
        t1 = clock()
        sample, state, _, mj, meas = sim.stage_times_s
        ik, dyn, qp, pd = sim.last_output.stage_times_s
        for name, x in zip(
            STAGES,
            (sample, ik, dyn, qp, pd, state, mj, meas, state + mj + meas, t1 - t0),
            strict=True,
        ):
            times[name][k] = x
        k += 1
    wall = clock() - t_loop
    cpu = time.thread_time() - c_loop
    return {
        "times": {s: v[:k] for s, v in times.items()},
        "rtf": k * sim.dt / wall,
        "rtf_cpu": k * sim.dt / cpu,
        "fell": sim.fell,
        "qp_failures": sim.controller.qp.failures,
        "n": k,
    }


def bare_mj_step_us(sc, robot, n: int = 2000) -> float:
    """Median time of mj_step on the model falling from rest, no contacts (baseline)."""
    m = build_mujoco_model(robot, sc.sole)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    ts = np.empty(n)
    for i in range(n):
        t = time.perf_counter()
        mujoco.mj_step(m, d)
        ts[i] = time.perf_counter() - t
    return float(np.median(ts) * 1e6)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "talos_short.toml"))
    ap.add_argument("--seconds", type=float, default=3.0, help="timed simulated s per back end")
    ap.add_argument("--skip-s", type=float, default=0.9, help="untimed standing start (s)")
    ap.add_argument("--backends", nargs="+", default=list(BACKENDS))
    ap.add_argument("--repeat", type=int, default=1, help="runs per back end, interleaved")
    args = ap.parse_args()
    if args.repeat < 1:
        ap.error(f"--repeat: must be >= 1, got {args.repeat}")
    sc = load_scenario(args.scenario)
    pl = make_plan(sc)
    robot = models.get_robot(str(sc.robot.get("name", "talos")))
    base = bare_mj_step_us(sc, robot)
    print("command: python " + " ".join(sys.argv))
    print(
        f"scenario {sc.path}: ticks {args.skip_s} s .. {args.skip_s + args.seconds} s of the "
        f"walk timed, per back end (plan {pl.duration:.2f} s)"
    )
    print(f"baseline: bare mj_step (free fall from rest, no contacts) median {base:.1f} us")
    width = 11
    header = " ".join(f"{s:>{width}s}" for s in STAGES)
    print(f"{'backend':17s} {header}   RTF RTF(cpu) tick/mj_step fell qp_fail")
    runs: dict[str, list[tuple[float, float]]] = {b: [] for b in args.backends}
    for _ in range(args.repeat):
        for b in args.backends:
            r = run_backend(sc, pl, robot, b, args.seconds, args.skip_s)
            cells = []
            for s in STAGES:
                x = r["times"][s] * 1e6
                cells.append(f"{np.median(x):4.0f}/{np.percentile(x, 99):<5.0f}".rjust(width))
            tick = float(np.median(r["times"]["tick"]) * 1e6)
            runs[b].append((tick, r["rtf"]))
            print(
                f"{b:17s} {' '.join(cells)}  {r['rtf']:4.2f}  {r['rtf_cpu']:6.2f}  "
                f"{tick / base:8.1f}     {'yes' if r['fell'] else 'no ':3s}  {r['qp_failures']}",
                flush=True,
            )
    if args.repeat > 1:
        for b, rs in runs.items():
            ticks, rtfs = zip(*rs, strict=True)
            print(
                f"{b:17s} over {args.repeat} runs: median tick {np.median(ticks):.0f} us "
                f"(range {min(ticks):.0f}-{max(ticks):.0f}), median RTF {np.median(rtfs):.2f} "
                f"(range {min(rtfs):.2f}-{max(rtfs):.2f})"
            )
    print(
        "cells: median/p99 us per tick; mujoco = state + mj_step + measure; RTF = simulated "
        "time / wall time of the timed loop; RTF(cpu) = simulated time / CPU time of this "
        "thread (less sensitive to other load); tick/mj_step = median tick / bare mj_step"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

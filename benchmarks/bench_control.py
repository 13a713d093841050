"""Time per tick of each stage of the 1 kHz loop, and the real-time factor per QP back end.

Runs the same walk (default ``scenarios/talos_short.toml``) once per back end, timing every
tick's stages with ``time.perf_counter``: plan sampling, IK, dynamics terms + desired
wrenches, ID QP (build + solve), PD, MuJoCo (state read, mj_step, contact measurement), and
the whole tick. Prints median and 99th percentile per stage (us), the real-time factor
(simulated time / wall time of the loop) and the ratio of the tick to a bare ``mj_step``
measured in the same process (baseline).

    python benchmarks/bench_control.py [--scenario S.toml] [--seconds 3] [--backends daqp osqp ...]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np

import models
from control.controller import ControllerParams
from planner.plan import plan as make_plan
from planner.scenario import load_scenario
from sim.runner import RunOptions, Simulation

ROOT = Path(__file__).resolve().parents[1]
BACKENDS = ("daqp", "osqp", "qpsolvers:daqp", "qpsolvers:proxqp", "qpsolvers:osqp")
STAGES = ("sample", "ik", "dynamics", "qp", "pd", "mujoco", "tick")


def run_backend(sc, pl, robot, backend: str, seconds: float) -> dict:
    cp = replace(ControllerParams(), qp_backend=backend)
    sim = Simulation(pl, robot, sc.sole, RunOptions(controller=cp))
    n = min(int(seconds / sim.dt), sim.n_ticks)
    times = {k: np.zeros(n) for k in STAGES}
    d, m = sim.mj_data, sim.mj_model
    t_loop = time.perf_counter()
    c_loop = time.thread_time()
    k = 0
    for k in range(n):
        t0 = time.perf_counter()
        s = pl.sample(min(k * sim.dt, pl.duration))
        t1 = time.perf_counter()
        q, v, gyro = sim.measure_state()
        t2 = time.perf_counter()
        out = sim.controller.step(s, q, v, gyro, sim._contact_meas)
        t3 = time.perf_counter()
        applied = sim.drive.push(out.tau)
        d.ctrl[:] = sim.jmap.tau_to_ctrl(applied)
        mujoco.mj_step(m, d)
        meas = sim.soles.measure(d)
        sim._contact_meas = (meas[0].in_contact, meas[1].in_contact)
        sim.k += 1
        t4 = time.perf_counter()
        ik, dyn, qp, pd = out.stage_times_s
        times["sample"][k] = t1 - t0
        times["ik"][k] = ik
        times["dynamics"][k] = dyn
        times["qp"][k] = qp
        times["pd"][k] = pd
        times["mujoco"][k] = (t2 - t1) + (t4 - t3)
        times["tick"][k] = t4 - t0
        if q[2] < 0.7:
            break
    wall = time.perf_counter() - t_loop
    cpu = time.thread_time() - c_loop
    n_done = k + 1
    return {
        "times": {s: v[:n_done] for s, v in times.items()},
        "rtf": n_done * sim.dt / wall,
        "rtf_cpu": n_done * sim.dt / cpu,
        "fell": bool(q[2] < 0.7),
        "qp_failures": sim.controller.qp.failures,
        "n": n_done,
    }


def bare_mj_step_us(sc, robot, n: int = 2000) -> float:
    """Median time of mj_step on the standing model (baseline of this process)."""
    from sim.mjmodel import build_mujoco_model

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
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per back end")
    ap.add_argument("--backends", nargs="+", default=list(BACKENDS))
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    pl = make_plan(sc)
    robot = models.get_robot(str(sc.robot.get("name", "talos")))
    base = bare_mj_step_us(sc, robot)
    print(f"scenario {sc.path}, {args.seconds} s simulated per back end")
    print(f"baseline: bare mj_step (free fall from rest) median {base:.1f} us")
    header = "  ".join(f"{s:>14s}" for s in STAGES)
    print(f"{'backend':18s} {header}   RTF  RTF(cpu)  tick/mj_step  fell  qp_fail")
    for b in args.backends:
        r = run_backend(sc, pl, robot, b, args.seconds)
        cells = []
        for s in STAGES:
            x = r["times"][s] * 1e6
            cells.append(f"{np.median(x):6.0f}/{np.percentile(x, 99):6.0f}")
        ratio = np.median(r["times"]["tick"]) * 1e6 / base
        print(
            f"{b:18s} {'  '.join(cells)}   {r['rtf']:4.2f}  {r['rtf_cpu']:6.2f}   "
            f"{ratio:8.1f}      "
            f"{'yes' if r['fell'] else 'no ':3s}  {r['qp_failures']}",
            flush=True,
        )
    print(
        "cells: median/p99 in us per tick; RTF = simulated time / wall time of the loop; "
        "RTF(cpu) = simulated time / CPU time of this thread (less sensitive to other load)"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

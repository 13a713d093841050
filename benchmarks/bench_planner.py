"""Benchmark of planner stage 1 (CoM / per-foot ZMP, planner.com_zmp): banded vs dense solver.

Times ``solve_com_zmp`` (bounds, problem set-up and the Gauss-Newton loop) for the paper's
12-footstep walk (Fig. 8, DSP 0.05 s) and for straight walks of 20, 25, 50, 100 and 200
steps, with the O(N) banded KKT solver and the dense reference solver in the same process.
Prints the median of several runs (and the banded minimum, which shows how much the other
processes on the machine add), the Gauss-Newton iteration count, the ratio banded / dense,
and the growth of the banded median with the number of steps.

BLAS runs single-threaded unless --blas-threads says otherwise (set before numpy loads): on
this shared 2-core machine a multi-threaded OpenBLAS made the dense solve up to 30x slower.

Run:  python benchmarks/bench_planner.py [--repeats 15] [--dense-max-steps 100]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

if __name__ == "__main__":  # thread count must be fixed before numpy is imported
    _n = sys.argv[sys.argv.index("--blas-threads") + 1] if "--blas-threads" in sys.argv else "1"
    for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(_var, _n)

from planner.com_zmp import ComZmpParams, solve_com_zmp
from planner.footsteps import straight_walk
from planner.phases import make_phases
from planner.sole import make_sole

PAPER_STEPS = [0.3, 0.4, 0.5, 0.6, 0.7, 0.6, 0.5, 0.4, 0.3, 0.0]
SOLE = make_sole("clothoid", l_heel=0.04, l_toe=0.04, kappa_heel=180.0, kappa_toe=180.0, width=0.12)


def walk_steps(n: int) -> list[float]:
    """n step lengths: speed up to 0.5 m steps, cruise, slow down, feet together."""
    if n < 4:
        return [0.3] * (n - 1) + [0.0]
    return [0.3, 0.4] + [0.5] * (n - 4) + [0.4, 0.0]


def time_solve(
    steps: list[float], dsp: float, solver: str, repeats: int
) -> tuple[float, float, int]:
    fs = straight_walk(steps, 0.205, "right")
    ph = make_phases(fs, 0.5, dsp, 1.0, 1.0)
    params = ComZmpParams()
    times = []
    tr = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        tr = solve_com_zmp(fs, ph, SOLE, params, 0.98, solver)
        times.append(time.perf_counter() - t0)
    assert tr is not None and tr.converged, f"{solver} did not converge on {len(steps)} steps"
    return statistics.median(times), min(times), tr.iterations


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15, help="runs per case (banded)")
    ap.add_argument("--dense-repeats", type=int, default=3, help="runs per case (dense)")
    ap.add_argument("--dense-max-steps", type=int, default=100, help="skip dense above this")
    ap.add_argument("--blas-threads", default="1", help="BLAS threads (default 1)")
    args = ap.parse_args(argv)
    print("command: python " + " ".join(sys.argv))
    print(f"BLAS threads: OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    cases = [("paper fig8 (12 footsteps)", PAPER_STEPS)] + [
        (f"{n}-step walk", walk_steps(n)) for n in (20, 25, 50, 100, 200)
    ]
    print(f"{'case':28s} {'phases':>6s} {'banded ms':>10s} {'(min)':>7s} {'it':>3s} "
          f"{'dense ms':>10s} {'it':>3s} {'banded/dense':>12s}")  # fmt: skip
    banded_ms: dict[int, float] = {}
    for name, steps in cases:
        n_phases = 2 * (len(steps) + 2) - 1
        tb, tb_min, itb = time_solve(steps, 0.05, "banded", args.repeats)
        banded_ms[len(steps)] = tb * 1e3
        if len(steps) <= args.dense_max_steps:
            td, _, itd = time_solve(steps, 0.05, "dense", args.dense_repeats)
            dense = f"{td * 1e3:10.2f} {itd:3d} {tb / td:12.4f}"
        else:
            dense = f"{'-':>10s} {'-':>3s} {'-':>12s}"
        print(f"{name:28s} {n_phases:6d} {tb * 1e3:10.2f} {tb_min * 1e3:7.2f} {itb:3d} {dense}")
    r = banded_ms[200] / banded_ms[20]
    print(f"banded growth: 200-step / 20-step median = {r:.2f} (10 = linear in the step count)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

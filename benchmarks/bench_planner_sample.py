"""Cost of reading the plan: ``Plan.sample(t)`` (called by the controller every 1 ms).

Run:  python benchmarks/bench_planner_sample.py [--scenario scenarios/paper_fig8.toml]

Prints medians over several repeats, in the same process:
1. ``plan(scenario)``: both stages (stage 1 and stage 2 separately);
2. the one-off table behind ``sample`` (the plan evaluated on the 1 ms grid);
3. ``sample(t)`` on the 1 ms grid (what the controller calls), and off the grid (exact
   evaluation of both stages at one time);
4. ``to_arrays(1e-3)`` (the npz of ``heeltoe plan --out``), per sample;
5. a baseline: building a plain dict of the same 29 fields from a cached row, so that the
   ratio sample / baseline is comparable across machines.

BLAS runs single-threaded (as in bench_planner.py): the planner's matrices are small, and a
multi-threaded OpenBLAS only adds contention on this shared 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # before numpy is imported

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from planner import load_scenario, plan  # noqa: E402
from planner.plan import Plan, PlanSample  # noqa: E402


def median_time(fn, repeats: int, number: int = 1) -> float:
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return statistics.median(out)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper_fig8.toml"))
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)

    plans = [plan(sc) for _ in range(args.repeats)]
    s1 = statistics.median(p.stage1_time_s for p in plans)
    s2 = statistics.median(p.stage2_time_s for p in plans)
    t_plan = median_time(lambda: plan(sc), args.repeats)
    p = plans[0]
    print(f"scenario {sc.path}: {len(p.footsteps)} footsteps, {p.duration:.2f} s")
    print(f"plan (both stages)      median {t_plan * 1e3:8.2f} ms "
          f"(stage 1 {s1 * 1e3:.2f} ms, stage 2 {s2 * 1e3:.2f} ms)")  # fmt: skip

    def build() -> None:
        q = Plan(p.scenario, p.com_zmp, p.feet)
        q.sample(0.0)

    t_table = median_time(build, max(3, args.repeats // 3))
    print(f"sample table (1 ms grid) median {t_table * 1e3:7.2f} ms (once per plan)")

    p.sample(0.0)
    grid = (np.arange(int(p.duration / 1e-3)) * 1e-3).tolist()
    off = [t + 3.7e-4 for t in grid[::50]]
    n_grid = len(grid)

    def on_grid() -> None:
        for t in grid:
            p.sample(t)

    def off_grid() -> None:
        for t in off:
            p.sample(t)

    t_on = median_time(on_grid, args.repeats) / n_grid
    t_off = median_time(off_grid, max(3, args.repeats // 3)) / len(off)

    s = p.sample(1.0)
    row = {k: getattr(s, k) for k in PlanSample.__slots__}
    keys = list(row)

    def baseline() -> None:
        for _ in range(n_grid):
            {k: row[k] for k in keys}

    t_base = median_time(baseline, args.repeats) / n_grid
    t_arr = median_time(lambda: p.to_arrays(1e-3), max(3, args.repeats // 3))
    print(f"sample(t) on the grid   median {t_on * 1e6:8.2f} us  "
          f"(ratio to baseline {t_on / t_base:.1f})")  # fmt: skip
    print(f"sample(t) off the grid  median {t_off * 1e6:8.2f} us  (exact evaluation)")
    print(f"baseline dict of fields median {t_base * 1e6:8.2f} us")
    print(f"to_arrays(1e-3)         median {t_arr * 1e3:8.2f} ms  "
          f"({t_arr / (n_grid + 1) * 1e6:.2f} us per sample)")  # fmt: skip
    print("command: python benchmarks/bench_planner_sample.py")
    return 0


if __name__ == "__main__":
    sys.exit(main())

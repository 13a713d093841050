"""Throughput of ``heeltoe sweep``: 8 short Talos walks on 2 workers against running them serially.

Run: ``python benchmarks/bench_sweep.py [--repeat 1] [--workers 2]``

The sweep: ``talos_short`` cut to one step and back (2.9-3.3 s simulated each), SSP 0.6 / 0.7 s
x four step lengths (0.1-0.25 m) = 8 runs. Measured in the same process, one after another:

1. baseline: ``heeltoe run`` of each of the 8 scenarios (written by ``--write-scenarios``) in
   a new process each, one after another: the way a user runs variants by hand;
2. the sweep on 1 worker (one process: imports, first-run compile and models once);
3. the sweep on ``--workers`` workers (default 2).

Before each pass it measures what the host can give: two busy loops in two processes against
the same loops one after the other (0.5 on two free cores, 1.0 when other work holds them).
Prints each wall time, the ratios 3 / 1 and 3 / 2 (the issue's target: 3 / 1 <= 0.6), the
rows' set-up time (plan, dynamics filter, models: the run's wall time minus its 1 ms loop)
beside the simulated and the loop time, for a worker's first run and its later ones, and how
many times each worker built its models (once per worker and sole: ``sim.model_cache``).
With ``--repeat N`` the three are measured N times in turn and the medians printed. The machine
is shared: it prints the load average before and after.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SWEEP = """\
description = "8 short walks: one step and back"
base = "talos_short"
[set]
"walk.initial_dsp" = 0.5
"walk.final_dsp" = 0.4
[grid]
"walk.ssp" = [0.6, 0.7]
"walk.step_lengths" = [[0.1, 0.0], [0.15, 0.0], [0.2, 0.0], [0.25, 0.0]]
"""


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _spin(n: int) -> int:
    x = 0
    for k in range(n):
        x += k * k % 7
    return x


def host_parallelism(n: int = 6_000_000) -> float:
    """Wall time of two busy loops in two processes over that of the same two loops one after
    the other in one process: 0.5 on two free cores, 1.0 when the host has no core to spare."""
    import multiprocessing as mp

    t0 = time.perf_counter()
    _spin(n)
    _spin(n)
    serial = time.perf_counter() - t0
    ctx = mp.get_context("fork")
    t0 = time.perf_counter()
    ps = [ctx.Process(target=_spin, args=(n,)) for _ in range(2)]
    for p in ps:
        p.start()
    for p in ps:
        p.join()
    return (time.perf_counter() - t0) / serial


def serial_heeltoe_run(scenario_dir: Path) -> float:
    files = sorted(scenario_dir.glob("run*.toml"))
    t0 = time.perf_counter()
    for f in files:
        subprocess.run(
            [sys.executable, "-m", "sim.cli", "run", str(f), "--no-progress"],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    return time.perf_counter() - t0


def sweep_wall(sweep_path: Path, out: Path, workers: int) -> tuple[float, object]:
    from sim.sweep import load_sweep, run_sweep

    sweep = load_sweep(sweep_path)
    t0 = time.perf_counter()
    outcome = run_sweep(sweep, out, workers=workers, overwrite=True, progress=False)
    wall = time.perf_counter() - t0
    assert outcome.counts == {"completed": len(sweep.runs)}, outcome.counts
    return wall, outcome


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    from sim.cli import main as cli_main
    from sim.sweep.table import read_rows

    tmp = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    sweep_path = tmp / "eight.toml"
    sweep_path.write_text(SWEEP)
    with contextlib.redirect_stdout(io.StringIO()):
        assert cli_main(["sweep", str(sweep_path), "--write-scenarios", str(tmp / "runs")]) == 0
    print(f"load average before: {_load()}  (cores: {os.cpu_count()})")
    serial, one, many, par = [], [], [], []
    rows_many = []
    stats = []
    for k in range(args.repeat):
        par.append(host_parallelism())
        serial.append(serial_heeltoe_run(tmp / "runs"))
        w1, _ = sweep_wall(sweep_path, tmp / "one.csv", 1)
        one.append(w1)
        wn, outcome = sweep_wall(sweep_path, tmp / "many.csv", args.workers)
        many.append(wn)
        rows_many = read_rows(tmp / "many.csv")
        stats = outcome.stats
        print(
            f"pass {k + 1}: 8 x heeltoe run {serial[-1]:6.1f} s   sweep 1 worker {w1:6.1f} s   "
            f"sweep {args.workers} workers {wn:6.1f} s   (host: 2 busy loops in parallel "
            f"{par[-1]:.2f} of serial)"
        )
    s, o, m = (statistics.median(x) for x in (serial, one, many))
    print(f"median of {args.repeat}: serial heeltoe run {s:.1f} s, 1 worker {o:.1f} s, "
          f"{args.workers} workers {m:.1f} s")  # fmt: skip
    print(f"ratio {args.workers} workers / serial heeltoe run: {m / s:.2f}  (target <= 0.6)")
    print(f"ratio {args.workers} workers / 1-worker sweep:    {m / o:.2f}  (the host's own ratio "
          f"for two busy loops: {statistics.median(par):.2f}; 0.5 on two free cores)")  # fmt: skip
    # per-run set-up beside simulated and loop time (last pass, the many-worker sweep)
    first_pid_run: dict[int, int] = {}
    order = sorted(zip(rows_many, stats, strict=True), key=lambda x: x[0]["run"])
    for r, st in order:
        first_pid_run.setdefault(st["pid"], r["run"])
    print("per run (last pass, the many-worker sweep):")
    print("  run  worker  first  setup_s  loop_s  simulated_s  wall_s")
    for r, st in order:
        loop = r["duration_s"] / r["real_time_factor"]
        first = "yes" if first_pid_run[st["pid"]] == r["run"] else ""
        print(f"  {r['run']:3d}  {st['pid']:6d}  {first:5s}  {r['setup_s']:7.2f}  {loop:6.2f}  "
              f"{r['duration_s']:11.2f}  {r['wall_s']:6.2f}")  # fmt: skip
    firsts = [r["setup_s"] for r, st in order if first_pid_run[st["pid"]] == r["run"]]
    later = [r["setup_s"] for r, st in order if first_pid_run[st["pid"]] != r["run"]]
    print(f"set-up, a worker's first run: median {statistics.median(firsts):.2f} s; "
          f"later runs: median {statistics.median(later):.2f} s")  # fmt: skip
    builds = {}
    for st in stats:
        builds[st["pid"]] = max(builds.get(st["pid"], 0), st["model_builds"])
    print(f"model builds per worker (one robot, one sole): {sorted(builds.values())}")
    print(f"load average after: {_load()}")


if __name__ == "__main__":
    main()

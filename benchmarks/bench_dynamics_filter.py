"""Cost of the dynamics filter (``control.dynamics_filter.filter_plan``) before a run.

For each scenario: the median wall time of ``filter_plan`` (default passes), of one IK replay
of the plan (the baseline, measured in the same process: the filter is passes + 1 replays
plus O(N) arithmetic), their ratio, the time per second of plan, and the smoothed whole-body
ZMP error after each pass.

    python benchmarks/bench_dynamics_filter.py [--scenarios a.toml b.toml] [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import models
from control.controller import ControllerParams
from control.dynamics_filter import DynamicsFilterParams, filter_plan, replay
from control.ik import WholeBodyIk
from control.joints import robot_ik
from planner.plan import plan as make_plan
from planner.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ("talos_short_heeltoe.toml", "talos_heeltoe.toml")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = [str(ROOT / "scenarios" / s) for s in DEFAULT]
    ap.add_argument("--scenarios", nargs="*", default=default)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    robot = models.get_robot("talos")
    model = models.build_pinocchio(robot)
    q0 = models.reference_configuration(robot, model)
    cp = ControllerParams()

    def make_ik() -> WholeBodyIk:
        return robot_ik(model, robot, q0, 1e-3, cp)

    params = DynamicsFilterParams()
    print(f"python benchmarks/bench_dynamics_filter.py  (passes {params.iterations})")
    for path in args.scenarios:
        pl = make_plan(load_scenario(path))
        t_rep, t_fil, rms = [], [], []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            replay(make_ik(), pl, 1e-3)
            t_rep.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            _, rms = filter_plan(pl, make_ik, params)
            t_fil.append(time.perf_counter() - t0)
        rep, fil = float(np.median(t_rep)), float(np.median(t_fil))
        print(
            f"{Path(path).name}: plan {pl.duration:.2f} s; filter median {fil:.2f} s "
            f"({fil / pl.duration:.2f} s per plan second); one replay (baseline) {rep:.2f} s; "
            f"filter / replay = {fil / rep:.2f}; whole-body ZMP error per pass (mm): "
            + " -> ".join(f"{1e3 * e:.1f}" for e in rms)
        )


if __name__ == "__main__":
    main()

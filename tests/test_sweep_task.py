"""One run of a sweep in this process: run options, time limit and errors become the row."""

from __future__ import annotations

import json

import pytest

from sim.cli import main as cli_main
from sim.sweep.spec import load_sweep
from sim.sweep.task import Task, run_task

SHORT_SET = (
    'base = "talos_short"\n[set]\n"walk.step_lengths" = [0.15, 0.0]\n'
    '"walk.initial_dsp" = 0.5\n"walk.final_dsp" = 0.4\n'
)


def test_run_options_are_heeltoe_runs_flags(tmp_path):
    p = tmp_path / "o.toml"
    p.write_text(SHORT_SET + '[grid]\n"options.qp" = ["osqp"]\n"options.filter_passes" = [0]\n')
    (run,) = load_sweep(p).runs
    assert run.options == (("qp", "osqp"), ("filter_passes", 0))
    result = run_task(Task(run.index, run.text, run.label, options=run.options))
    assert result["status"] == "completed" and result["summary"]["qp_backend"] == "osqp"
    assert result["summary"]["dynamics_filter_mm"] == []
    scenario = tmp_path / "run.toml"
    scenario.write_text(run.text)
    js = tmp_path / "s.json"
    argv = ["run", str(scenario), "--qp", "osqp", "--dynamics-filter", "0", "--no-progress"]
    assert cli_main([*argv, "--summary", str(js)]) == 0
    ref = json.loads(js.read_text())
    for k in ("zmp_rms_mm", "zmp_peak_mm", "weight_rms", "distance_m", "peak_speed_kmh"):
        assert result["summary"][k] == ref[k], k


@pytest.mark.parametrize(
    ("grid", "problem"),
    [
        ('"options.qp" = ["nope"]', "unknown QP back end 'nope'"),
        ('"options.filter_passes" = [-1]', "must be an integer >= 0, got -1"),
        ('"options.filter_passes" = [true]', "must be an integer >= 0, got True"),
        ('"options.colour" = [1]', "unknown run option; allowed: options.qp"),
    ],
)
def test_bad_run_options(tmp_path, grid, problem):
    from planner.errors import ScenarioError

    p = tmp_path / "o.toml"
    p.write_text(SHORT_SET + "[grid]\n" + grid + "\n")
    with pytest.raises(ScenarioError) as e:
        load_sweep(p)
    assert e.value.field.startswith('grid."options.') and problem in e.value.problem


def test_time_limit_and_errors_are_statuses(tmp_path):
    p = tmp_path / "o.toml"
    p.write_text(SHORT_SET + '[grid]\n"planner.zmp_margin_y" = [0.03, 0.07]\n')
    ok, bad = load_sweep(p).runs
    slow = run_task(Task(0, ok.text, ok.label, timeout_s=0.5))
    assert slow["status"] == "timeout" and slow["reason"] == "no result within 0.5 s"
    assert slow["summary"] is None and 0.5 <= slow["wall_s"]
    err = run_task(Task(1, bad.text, bad.label))
    assert err["status"] == "error" and err["reason"].startswith("PlannerError: ZMP bounds")
    assert "\n" not in err["reason"] and err["stats"]["model_builds"] >= 0


COMPILED = """
import sys
from numba.core.registry import CPUDispatcher
from sim.sweep.task import compile_kernels
compile_kernels()
loop = ("control", "sim", "planner", "models")
found = [(m, v) for m, mod in list(sys.modules.items()) if m.split(".")[0] in loop
         for v in vars(mod).values() if isinstance(v, CPUDispatcher) and v.__module__ == m]
# a kernel that only others call is compiled into its callers: count the ones called from Python
print(len(found), sum(1 for _, v in found if v.overloads or v._cache_hits or v._cache_misses))
"""


def test_a_workers_warm_up_compiles_every_kernel_the_loop_calls(tmp_path):
    # a fresh numba cache: every kernel compiles in the warm-up, none later under a time limit
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    out = subprocess.run([sys.executable, "-W", "ignore", "-c", COMPILED], env=env,
                         capture_output=True, text=True, check=True).stdout.split()  # fmt: skip
    total, compiled = map(int, out)
    assert total >= 30 and compiled == total

"""The local process pool: rows equal to ``heeltoe run``, failures as rows, kill and resume."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from sweep_fixtures import assert_rows_are_the_runs, write_sweep

from sim.cli import main as cli_main
from sim.sweep.spec import load_sweep
from sim.sweep.table import read_rows


def test_killed_half_way_and_resumed_every_row_once_equal_to_heeltoe_run(tmp_path):
    sweep = write_sweep(tmp_path)
    out = tmp_path / "rows.csv"
    cmd = [sys.executable, "-m", "sim.cli", "sweep", str(sweep), "--out", str(out)]
    proc = subprocess.Popen(
        [*cmd, "--workers", "1", "--no-progress"],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if out.exists() and len(read_rows(out)) >= 1:
                break
            time.sleep(0.05)
        assert proc.poll() is None, proc.stderr.read().decode()
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and everything it started
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    kept = read_rows(out)
    assert 1 <= len(kept) < 4
    assert all(r["status"] == "completed" for r in kept)
    # without --resume an existing table is not overwritten
    assert cli_main(["sweep", str(sweep), "--out", str(out), "--no-progress"]) == 2
    assert read_rows(out) == kept
    assert cli_main(["sweep", str(sweep), "--out", str(out), "--resume", "--workers", "2",
                     "--no-progress"]) == 0  # fmt: skip
    rows = read_rows(out)
    assert [r for r in rows if r["run"] in {k["run"] for k in kept}] == kept  # not re-run
    assert_rows_are_the_runs(rows)
    # resuming a complete table runs nothing
    assert cli_main(["sweep", str(sweep), "--out", str(out), "--resume", "--no-progress"]) == 0
    assert read_rows(out) == rows


FAILING = """\
base = "talos_short"
[set]
"walk.initial_dsp" = 0.5
"walk.final_dsp" = 0.4
[[runs]]
"walk.step_lengths" = [0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2,
                       0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2,
                       0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2,
                       0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2,
                       0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2,
                       0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2,
                       0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.0]
                                                # 82 s simulated: far past the time limit
[[runs]]
"walk.step_lengths" = [0.15, 0.0]               # walks
[[runs]]
"planner.zmp_margin_y" = 0.07                   # wider than half the sole: the planner fails
[[runs]]
"planner.l_flat" = 2.0                          # a 0.9 m flat-footed step: falls
"walk.step_lengths" = [0.9, 0.0]
[[runs]]
"walk.step_lengths" = [0.2, 0.0]                # walks
"""


def test_failed_fallen_and_timed_out_runs_are_rows_the_others_intact(tmp_path, capsys):
    # one worker: the long walk comes first and takes the worker's first-run costs; the short
    # walks after it took at most 7.5 s on a loaded host, the long one needs over 18 s idle
    sweep = write_sweep(tmp_path, FAILING, "failing.toml")
    out = tmp_path / "rows.csv"
    code = cli_main(["sweep", str(sweep), "--out", str(out), "--workers", "1", "--timeout", "15",
                     "--no-progress"])  # fmt: skip
    assert code == 0
    assert "5 of 5 rows" in capsys.readouterr().out
    rows = read_rows(out)
    assert [r["run"] for r in rows] == [0, 1, 2, 3, 4]
    slow, ok1, err, fell, ok4 = rows
    assert err["status"] == "error" and err["reason"].startswith("PlannerError: ZMP bounds")
    assert err["ended"] is None and err["zmp_rms_mm.all"] is None
    assert fell["status"] == "fell" and fell["fell"] is True
    assert fell["reason"] == fell["fall_reason"] and fell["reason"]
    assert slow["status"] == "timeout" and slow["reason"] == "no result within 15 s"
    assert slow["ended"] is None and slow["wall_s"] >= 15
    for r in (ok1, ok4):
        assert r["status"] == "completed" and r["fell"] is False and r["zmp_rms_mm.all"] > 0
    assert ok1["longest_step_m"] == 0.15 and ok4["longest_step_m"] == 0.2
    assert len(load_sweep(sweep).runs) == 5


def test_a_worker_that_dies_is_a_crashed_row_and_is_replaced(tmp_path):
    import multiprocessing as mp

    from sim.sweep.pool import run_pool
    from sim.sweep.task import Task

    p = write_sweep(
        tmp_path,
        'base = "talos_short"\n[[runs]]\n"walk.step_lengths" = [0.15, 0.0]\n'
        '[[runs]]\n"walk.ssp" = 0.7\n'  # the whole talos_short: 5.4 s simulated, still running
        '[[runs]]\n"walk.step_lengths" = [0.2, 0.0]\n',
        "three.toml",
    )
    runs = load_sweep(p).runs
    results = {}

    def on_result(task, result):
        if not results:  # the first short run is done: kill every worker (the long run's too)
            for child in mp.active_children():
                child.kill()
        results[task.index] = result

    run_pool([Task(r.index, r.text, r.label) for r in runs], on_result, workers=2)
    assert results[0]["status"] == "completed"
    assert results[1]["status"] == "crashed"
    assert results[1]["reason"] == "worker died (signal SIGKILL)"
    assert results[2]["status"] == "completed"  # on a new worker
    assert results[2]["stats"]["pid"] not in {results[0]["stats"]["pid"]}

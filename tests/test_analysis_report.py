"""The results report from a sweep table made by hand: its table and its stated differences."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from sim.analysis.report import ReportError, write_report
from sim.sweep.spec import load_sweep
from sim.sweep.table import ResultTable

SWEEPS = Path(__file__).resolve().parents[1] / "scenarios" / "sweeps"


def fake_result(walked: bool, peak: float) -> dict:
    summary = {"robot": "talos", "ended": "completed" if walked else "fell", "fell": not walked,
               "fall_time_s": None if walked else 4.25, "peak_speed_kmh": peak,
               "longest_step_m": 0.0}  # fmt: skip
    return {"status": "completed" if walked else "fell", "reason": "" if walked else "tilt",
            "wall_s": 30.0, "setup_s": 2.0, "log": None, "summary": summary}  # fmt: skip


def test_reach_section_from_known_rows(tmp_path):
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    shutil.copy(SWEEPS / "reach_talos.toml", sweeps)
    sweep = load_sweep(sweeps / "reach_talos.toml")
    table = ResultTable(tmp_path / "docs" / "results" / "reach_talos.csv", sweep)
    # flat contact walks up to 0.45 m, heel-to-toe up to 0.70 m; peak = 6 x held step (km/h)
    for run in sweep.runs:
        o = dict(run.overrides)
        held = max(o["walk.step_lengths"])
        flat = o["planner.l_flat"] == 2.0
        walked = held <= (0.45 if flat else 0.70) + 1e-9
        table.add(run.index, fake_result(walked, 6.0 * held))
    doc = write_report(sweeps, tmp_path / "docs", only=("reach_talos",)).read_text()
    assert "| 0.45 | walks, 2.70 km/h | walks, 2.70 km/h |" in doc
    assert "| 0.50 | falls at 4.25 s | walks, 3.00 km/h |" in doc
    assert "| 0.75 | falls at 4.25 s | falls at 4.25 s |" in doc
    assert (
        "flat contact walks held steps up to 0.45 m (peak 2.70 km/h), first fails at 0.50 m" in doc
    )
    assert (
        "heel-to-toe walks held steps up to 0.70 m (peak 4.20 km/h), first fails at 0.75 m" in doc
    )
    assert "Flat contact walks -0.02 m beyond the paper's failure" in doc
    assert "Heel-to-toe reaches -0.10 m against the paper's reach and -0.40 km/h" in doc
    assert "Heel-to-toe adds +0.25 m of held step over flat contact" in doc
    assert "(22 runs of `talos_fast.toml`; 11.0 min of run time in total)" in doc
    assert (tmp_path / "docs" / "figures" / "results_reach_talos.png").stat().st_size < 300_000
    assert "figures/results_reach_talos.png" in doc
    # the experiments without a sweep file here are listed as not measured
    assert "- 2. Gait types (Talos): no sweep file `gait_types.toml` yet." in doc


def test_missing_rows_of_a_chosen_experiment_are_an_error(tmp_path):
    with pytest.raises(ReportError, match=r"no rows for reach_talos; --run runs its sweep"):
        write_report(SWEEPS, tmp_path / "docs", only=("reach_talos",))
    with pytest.raises(ReportError, match=r"--only nope: no such experiment; allowed: reach_talos"):
        write_report(SWEEPS, tmp_path / "docs", only=("nope",))
    assert not (tmp_path / "docs" / "results.md").exists()

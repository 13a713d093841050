"""The results report from a sweep table made by hand: its table and its stated differences."""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import pytest

from sim.analysis.report import ReportError, write_report
from sim.sweep.spec import load_sweep
from sim.sweep.table import ResultTable

SWEEPS = Path(__file__).resolve().parents[1] / "scenarios" / "sweeps"


def fake_result(walked: bool, peak: float, reach_mm: float | None = None) -> dict:
    summary = {"robot": "talos", "ended": "completed" if walked else "fell", "fell": not walked,
               "fall_time_s": None if walked else 4.25, "peak_speed_kmh": peak,
               "longest_step_m": 0.0}  # fmt: skip
    if reach_mm is not None:
        summary["leg_reach_mm"] = {"swing": reach_mm, "contact": reach_mm - 30.0}
    return {"status": "completed" if walked else "fell", "reason": "" if walked else "tilt",
            "wall_s": 30.0, "setup_s": 2.0, "log": None, "summary": summary}  # fmt: skip


def test_reach_section_from_known_rows(tmp_path):
    sweeps = tmp_path / "sweeps"
    sweeps.mkdir()
    shutil.copy(SWEEPS / "reach_talos.toml", sweeps)
    sweep = load_sweep(sweeps / "reach_talos.toml")
    table = ResultTable(tmp_path / "docs" / "results" / "reach_talos.csv", sweep)
    # flat contact walks up to 0.45 m, heel-to-toe up to 0.70 m; peak = 6 x held step (km/h);
    # the plans' reach excess 200 x (held step - 0.6) mm, flat-contact plans 15 mm more
    for run in sweep.runs:
        o = dict(run.overrides)
        held = max(o["walk.step_lengths"])
        flat = o["planner.l_flat"] == 2.0
        walked = held <= (0.45 if flat else 0.70) + 1e-9
        reach = 200.0 * (held - 0.6) + (15.0 if flat else 0.0)
        table.add(run.index, fake_result(walked, 6.0 * held, reach))
    doc = write_report(sweeps, tmp_path / "docs", only=("reach_talos",)).read_text()
    assert "| 0.45 | walks, 2.70 km/h; reach -15 mm | walks, 2.70 km/h; reach -30 mm |" in doc
    assert "| 0.50 | falls at 4.25 s; reach -5 mm | walks, 3.00 km/h; reach -20 mm |" in doc
    assert "| 0.75 | falls at 4.25 s; reach +45 mm | falls at 4.25 s; reach +30 mm |" in doc
    assert (
        "flat contact plans leave the legs' reach from 0.55 m on; heel-to-toe plans leave the "
        "legs' reach from 0.65 m on." in doc
    )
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


def test_push_section_from_known_rows(tmp_path):
    """Largest survived impulse per direction and phase, by gait and loop, from made rows."""
    import scenarios
    from sim.analysis.report import Context, analyse_pushes, gait_phase
    from sim.sweep.spec import Run, Sweep
    from sim.sweep.toml_write import dumps

    base = tomllib.loads(scenarios.path("talos_short").read_text())
    runs, rows = [], []
    # talos_short's plan: double support to 0.9 s, then SSP 0.7 s: 0.5 s DSP, 1.25 s mid-SSP
    limit = {("flat", False): 10, ("flat", True): 20, ("ht", False): 20, ("ht", True): 30}
    for t in (0.5, 1.25):
        for axis in (0, 1):
            for newton in (100.0, 200.0, 300.0):
                for gait, l_flat in (("flat", 2.0), ("ht", 0.1)):
                    for replan in (False, True):
                        force = [0.0, 0.0, 0.0]
                        force[axis] = newton
                        doc = {**base, "planner": {**base["planner"], "l_flat": l_flat}}
                        doc["disturbances"] = [{"kind": "push", "t": t, "duration": 0.1,
                                                "force": force}]  # fmt: skip
                        i = len(runs)
                        runs.append(Run(i, (), dumps(doc), f"p#{i}"))
                        walked = newton * 0.1 <= limit[(gait, replan)] + 1e-9
                        status = "completed" if walked else "fell"
                        rows.append({"run": i, "status": status, "planner.l_flat": l_flat,
                                     "options.replan": replan, "longest_step_m": 0.2,
                                     "wall_s": 6.0, "commit": "abc"})  # fmt: skip
    sweep = Sweep("p.toml", "talos_short.toml", "pushes", (), tuple(runs))
    ctx = Context("pushes", sweep, rows, tmp_path / "logs", tmp_path / "figures")
    s = analyse_pushes(ctx)
    assert s.table.splitlines()[0] == (
        "| push | phase | flat contact, open loop | flat contact, replanning | "
        "heel-to-toe, open loop | heel-to-toe, replanning |"
    )
    assert ("| forward | double support | 10 N s (falls at 20, 30) | 20 N s (falls at 30) | "
            "20 N s (falls at 30) | 30 N s |") in s.table  # fmt: skip
    assert "| left | single support, 50 % |" in s.table
    assert "flat contact: replanning survives a larger push in 4 of 4 cases (median change +10" in (
        s.difference
    )
    assert "open loop: heel-to-toe against flat contact, median +10 N s" in s.difference
    assert s.figure.exists() and s.figure.stat().st_size < 300_000
    from planner.plan import plan
    from planner.scenario import load_scenario

    p = plan(load_scenario(scenarios.path("talos_short")))
    assert gait_phase(p, 0.5) == "double support"
    assert gait_phase(p, 1.25) == "single support, 50 %"


def test_every_shipped_sweep_validates_or_waits_for_what_it_needs():
    from planner.errors import ScenarioError
    from sim.analysis.report import EXPERIMENTS

    names = {p.stem for p in SWEEPS.glob("*.toml")}
    assert {e.name for e in EXPERIMENTS} == names  # one sweep file per experiment
    for e in EXPERIMENTS:
        try:
            sweep = load_sweep(SWEEPS / f"{e.name}.toml")
        except ScenarioError:
            assert e.requires, e.name  # only an experiment that says what it waits for
            continue
        assert sweep.runs and sweep.description

"""The results CSV: flattened summaries, exact cells, atomic rewrites, --resume checks."""

from __future__ import annotations

import csv
import math

import pytest

from sim.sweep.spec import load_sweep
from sim.sweep.table import ResultTable, TableError, cell, flatten, parse_cell, read_rows


@pytest.fixture()
def sweep(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(
        'base = "talos_short"\n[grid]\n"walk.ssp" = [0.6, 0.7]\n'
        '"walk.step_lengths" = [[0.2, 0.0], [0.3, 0.0]]\n'
    )
    return load_sweep(p)


SUMMARY = {
    "ended": "completed",
    "fell": False,
    "fall_time_s": None,
    "fall_reason": "",
    "zmp_rms_mm": {"right": 1.0 / 3.0, "left": None, "all": 2e-17},
    "dynamics_filter_mm": [16.27, 1.93],
}


def result(**kw):
    return {"status": "completed", "reason": "", "wall_s": 1.5, "setup_s": 0.5, "log": None,
            "summary": SUMMARY, **kw}  # fmt: skip


def test_flatten_by_dotted_name():
    assert flatten(SUMMARY) == {
        "ended": "completed",
        "fell": False,
        "fall_time_s": None,
        "fall_reason": "",
        "zmp_rms_mm.right": 1.0 / 3.0,
        "zmp_rms_mm.left": None,
        "zmp_rms_mm.all": 2e-17,
        "dynamics_filter_mm": [16.27, 1.93],
    }


@pytest.mark.parametrize("v", [1.0 / 3.0, -2.5e-300, 0.1 + 0.2, 7, True, [0.2, 0.0], "a, b"])
def test_cells_read_back_exactly(v):
    assert parse_cell(cell(v)) == v
    assert cell(None) == "" and parse_cell("") is None


def test_rows_sorted_columns_and_exact_values(sweep, tmp_path):
    out = tmp_path / "r.csv"
    t = ResultTable(out, sweep)
    t.add(2, result())
    t.add(0, result(status="error", reason="PlannerError: x", summary=None, wall_s=0.1))
    assert not (tmp_path / "r.csv.tmp").exists()
    with out.open() as f:
        header = next(csv.reader(f))
    assert header[:9] == ["run", "walk.ssp", "walk.step_lengths", "status", "reason", "wall_s",
                          "setup_s", "log", "commit"]  # fmt: skip
    assert header[9:] == list(flatten(SUMMARY))
    rows = read_rows(out)
    assert [r["run"] for r in rows] == [0, 2]
    assert rows[0]["status"] == "error" and rows[0]["zmp_rms_mm.right"] is None
    r = rows[1]
    assert r["walk.ssp"] == 0.7 and r["walk.step_lengths"] == [0.2, 0.0]
    assert r["zmp_rms_mm.right"] == 1.0 / 3.0 and r["zmp_rms_mm.all"] == 2e-17
    assert r["fell"] is False and r["dynamics_filter_mm"] == [16.27, 1.93]
    assert math.isclose(r["wall_s"], 1.5)


def test_an_existing_file_needs_resume_or_overwrite(sweep, tmp_path):
    out = tmp_path / "r.csv"
    ResultTable(out, sweep).add(1, result())
    with pytest.raises(TableError, match="exists; --resume continues it"):
        ResultTable(out, sweep)
    assert ResultTable(out, sweep, overwrite=True).done() == set()
    t = ResultTable(out, sweep, resume=True)
    assert t.done() == {1}
    t.add(3, result())
    assert [r["run"] for r in read_rows(out)] == [1, 3]


def test_resume_refuses_another_sweeps_rows(sweep, tmp_path):
    out = tmp_path / "r.csv"
    ResultTable(out, sweep).add(1, result())
    text = out.read_text()
    out.write_text(text.replace("\n1,0.6,", "\n1,0.65,"))
    with pytest.raises(TableError, match=r"run 1 has walk.ssp = 0.65, the sweep 0.6"):
        ResultTable(out, sweep, resume=True)
    out.write_text(text.replace("run,walk.ssp", "run,walk.dsp"))
    with pytest.raises(TableError, match="not this sweep's"):
        ResultTable(out, sweep, resume=True)
    lines = text.splitlines()
    out.write_text("\n".join([*lines, lines[1]]) + "\n")
    with pytest.raises(TableError, match="run 1 appears twice"):
        ResultTable(out, sweep, resume=True)
    out.write_text(text.replace("\n1,", "\n9,"))
    with pytest.raises(TableError, match="run '9' is not in this sweep"):
        ResultTable(out, sweep, resume=True)


def test_an_unwritable_table_is_an_error_before_any_run(sweep, tmp_path, capsys):
    from sim.cli import main as cli_main

    (tmp_path / "file").write_text("")
    out = tmp_path / "file" / "rows.csv"  # its directory is a file
    with pytest.raises(TableError, match="cannot be written"):
        ResultTable(out, sweep).check_writable()
    assert cli_main(["sweep", sweep.path, "--out", str(out), "--no-progress"]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert err.startswith(f"heeltoe sweep: error: {out}: cannot be written")

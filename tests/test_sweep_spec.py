"""Sweep files: dotted-name overrides, the grid and run expansion, and one-line errors."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

import scenarios
from planner.errors import ScenarioError
from planner.scenario import load_scenario, parse_scenario
from sim.cli import main as cli_main
from sim.sweep.spec import apply_override, load_sweep, parse_name

SHORT = scenarios.path("talos_short")
CIRCULAR = scenarios.path("talos_short_circular")


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_parse_name():
    assert parse_name("walk.ssp") == ("walk", "ssp")
    assert parse_name("footsteps[3].x") == ("footsteps", 3, "x")
    assert parse_name("a.b[1][2]") == ("a", "b", 1, 2)
    for bad in ("", "walk..ssp", ".walk", "walk.", "walk[x]", "walk ssp", "walk[-1]"):
        with pytest.raises(ValueError):
            parse_name(bad)


def test_apply_override_sets_creates_and_indexes():
    doc = {"walk": {"ssp": 0.7, "step_lengths": [0.2, 0.2]}, "footsteps": [{"x": 0}, {"x": 1}]}
    apply_override(doc, "walk.ssp", 0.6)
    apply_override(doc, "walk.step_lengths[1]", 0.3)
    apply_override(doc, "footsteps[1].x", 2.0)
    apply_override(doc, "controller.ik.w", 5.0)  # missing tables are created
    assert doc == {
        "walk": {"ssp": 0.6, "step_lengths": [0.2, 0.3]},
        "footsteps": [{"x": 0}, {"x": 2.0}],
        "controller": {"ik": {"w": 5.0}},
    }
    with pytest.raises(ValueError, match=r"walk.ssp is a number, not a table"):
        apply_override(doc, "walk.ssp.x", 1)
    with pytest.raises(ValueError, match=r"walk.step_lengths has 2 elements: no \[5\]"):
        apply_override(doc, "walk.step_lengths[5]", 1)
    with pytest.raises(ValueError, match=r"walk is a table, not an array"):
        apply_override(doc, "walk[0]", 1)


def test_grid_expands_in_order_last_name_fastest(tmp_path):
    p = write(
        tmp_path,
        'base = "talos_short"\n[grid]\n"walk.ssp" = [0.6, 0.7, 0.8]\n'
        '"planner.com_height" = [0.86, 0.88]\n',
    )
    sw = load_sweep(p)
    assert sw.names == ("walk.ssp", "planner.com_height")
    assert sw.base == str(SHORT)
    got = [dict(r.overrides) for r in sw.runs]
    assert got == [
        {"walk.ssp": s, "planner.com_height": h} for s in (0.6, 0.7, 0.8) for h in (0.86, 0.88)
    ]
    assert [r.index for r in sw.runs] == list(range(6))
    assert sw.runs[3].label == "sweep.toml#3"
    for r in sw.runs:
        sc = parse_scenario(r.text, r.label)
        o = dict(r.overrides)
        assert sc.timing.ssp == o["walk.ssp"] and sc.planner.com_height == o["planner.com_height"]


def test_an_override_gives_the_scenario_edited_by_hand(tmp_path):
    sw = load_sweep(write(tmp_path, 'base = "talos_short"\n[grid]\n"walk.ssp" = [0.65]\n'))
    text = SHORT.read_text()
    assert "ssp = 0.7 " in text
    by_hand = parse_scenario(text.replace("ssp = 0.7 ", "ssp = 0.65 "), "x")
    via_sweep = parse_scenario(sw.runs[0].text, "x")
    assert tomllib.loads(sw.runs[0].text) == tomllib.loads(by_hand.text)
    assert via_sweep.footsteps == by_hand.footsteps and via_sweep.timing == by_hand.timing


def test_runs_times_grid_and_set(tmp_path):
    p = write(
        tmp_path,
        'base = "talos_short"\n[set]\n"walk.dsp" = 0.15\n'
        '[grid]\n"walk.ssp" = [0.6, 0.7]\n'
        '[[runs]]\n"walk.step_lengths" = [0.2, 0.0]\n'
        '[[runs]]\n"walk.step_lengths" = [0.25, 0.25, 0.0]\n"planner.l_flat" = 0.2\n',
    )
    sw = load_sweep(p)
    assert sw.names == ("walk.step_lengths", "planner.l_flat", "walk.ssp")
    assert len(sw.runs) == 4
    assert dict(sw.runs[0].overrides) == {"walk.step_lengths": [0.2, 0.0], "walk.ssp": 0.6}
    assert dict(sw.runs[3].overrides) == {
        "walk.step_lengths": [0.25, 0.25, 0.0],
        "planner.l_flat": 0.2,
        "walk.ssp": 0.7,
    }
    for r in sw.runs:
        sc = parse_scenario(r.text, r.label)
        assert sc.timing.dsp == 0.15  # [set] reaches every run but is no column
        assert sc.walk.step_lengths == tuple(dict(r.overrides)["walk.step_lengths"])


def test_a_whole_table_is_swapped(tmp_path):
    sole = tomllib.loads(CIRCULAR.read_text())["sole"]
    inline = ", ".join(f"{k} = {v!r}".replace("'", '"') for k, v in sole.items())
    p = write(tmp_path, f'base = "talos_short"\n[grid]\n"sole" = [{{ {inline} }}]\n')
    sc = parse_scenario(load_sweep(p).runs[0].text, "x")
    assert sc.sole == load_scenario(CIRCULAR).sole and sc.sole.kind == "circular"


def test_footstep_fields_by_index(tmp_path):
    base = write(
        tmp_path,
        "[planner]\ncom_height = 0.88\nl_flat = 0.3\nk_heel_deg_per_m = 40.0\n"
        "k_toe_deg_per_m = 120.0\nh_lift = 0.04\n"
        + SHORT.read_text().split("[sole]")[1].split("[walk]")[0].join(["[sole]", ""])
        + '[[footsteps]]\nfoot = "right"\nx = 0.0\ny = -0.085\n'
        '[[footsteps]]\nfoot = "left"\nx = 0.0\ny = 0.085\n'
        '[[footsteps]]\nfoot = "right"\nx = 0.2\ny = -0.085\n'
        '[[footsteps]]\nfoot = "left"\nx = 0.2\ny = 0.085\n'
        "[timing]\nssp = 0.7\ndsp = 0.1\ninitial_dsp = 0.8\nfinal_dsp = 0.8\n"
        '[robot]\nname = "talos"\n',
        "steps.toml",
    )
    assert load_scenario(base).footsteps[2].x == 0.2
    p = write(tmp_path, 'base = "steps.toml"\n[grid]\n"footsteps[2].x" = [0.1, 0.15]\n')
    got = [parse_scenario(r.text, "x").footsteps[2].x for r in load_sweep(p).runs]
    assert got == [0.1, 0.15]


def test_base_next_to_the_sweep_file_wins_over_a_shipped_name(tmp_path):
    (tmp_path / "talos_short.toml").write_text(
        SHORT.read_text().replace("ssp = 0.7 ", "ssp = 0.9 ")
    )
    p = write(tmp_path, 'base = "talos_short.toml"\n[grid]\n"walk.dsp" = [0.1]\n')
    sw = load_sweep(p)
    assert Path(sw.base) == tmp_path / "talos_short.toml"
    assert parse_scenario(sw.runs[0].text, "x").timing.ssp == 0.9


GRID = '[grid]\n"walk.ssp" = [0.6]\n'
BAD = [
    ("bad toml", 'base = "talos_short"\n[grid\n', "toml", "not valid TOML"),
    ("missing base", GRID, "base", "missing"),
    ("base not found", 'base = "nope.toml"\n' + GRID, "base", "neither a file"),
    ("base wrong type", "base = 3\n" + GRID, "base", "must be a scenario file name"),
    ("unknown top-level key", 'base = "talos_short"\ngird = 1\n' + GRID, "gird", "unknown key"),
    ("no grid, no runs", 'base = "talos_short"\n', "grid", "missing"),
    ("empty grid", 'base = "talos_short"\n[grid]\n', "grid", "empty"),
    ("empty value list", 'base = "talos_short"\n[grid]\n"walk.ssp" = []\n', 'grid."walk.ssp"',
     "non-empty list"),
    ("grid value not a list", 'base = "talos_short"\n[grid]\n"walk.ssp" = 0.6\n',
     'grid."walk.ssp"', "non-empty list"),
    ("unknown field", 'base = "talos_short"\n[grid]\n"walk.sssp" = [0.6]\n', 'grid."walk.sssp"',
     "unknown key in walk; allowed: step_lengths"),
    ("unknown table", 'base = "talos_short"\n[grid]\n"wlak.ssp" = [0.6]\n', 'grid."wlak.ssp"',
     "unknown key in top level"),
    ("wrong type", 'base = "talos_short"\n[grid]\n"walk.ssp" = ["fast"]\n', 'grid."walk.ssp"',
     "must be a finite number > 0 (s), got 'fast'"),
    ("out of range", 'base = "talos_short"\n[set]\n"walk.ssp" = -1.0\n[grid]\n"walk.dsp" = [0.1]\n',
     'set."walk.ssp"', "got -1"),
    ("bad dotted name", 'base = "talos_short"\n[grid]\n"walk..ssp" = [0.6]\n', 'grid."walk..ssp"',
     "not a dotted name"),
    ("index out of range", 'base = "talos_short"\n[grid]\n"walk.step_lengths[7]" = [0.1]\n',
     'grid."walk.step_lengths[7]"', "4 elements"),
    ("given twice", 'base = "talos_short"\n[set]\n"walk.ssp" = 0.6\n' + GRID, 'grid."walk.ssp"',
     "also in [set]"),
    ("runs not tables", 'base = "talos_short"\nruns = [1, 2]\n', "runs", "array of tables"),
    ("unknown robot", 'base = "talos_short"\n[grid]\n"robot.name" = ["asimo"]\n',
     'grid."robot.name"', "unknown robot 'asimo'"),
    ("unknown QP back end", 'base = "talos_short"\n[grid]\n"controller.qp_backend" = ["qq"]\n',
     'grid."controller.qp_backend"', "unknown QP back end"),
    ("a combination the sole cannot reach", 'base = "talos_short"\n'
     '[grid]\n"walk.step_lengths" = [[0.3, 0.9, 0.0]]\n', "run 0",
     "planner.k_toe_deg_per_m: the toe pitch limit"),
]  # fmt: skip


@pytest.mark.parametrize(("case", "text", "field", "problem"), BAD, ids=[b[0] for b in BAD])
def test_every_bad_sweep_file_is_one_line_and_runs_nothing(
    tmp_path, capsys, case, text, field, problem
):
    p = write(tmp_path, text)
    with pytest.raises(ScenarioError) as e:
        load_sweep(p)
    assert e.value.path == str(p) and e.value.field == field, case
    assert problem in e.value.problem, case
    out = tmp_path / "rows.csv"
    assert cli_main(["sweep", str(p), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"heeltoe sweep: error: {p}: {field}: {e.value.problem}"]
    assert not out.exists() and not p.with_suffix(".csv").exists()


def test_missing_sweep_file(tmp_path, capsys):
    p = tmp_path / "none.toml"
    assert cli_main(["sweep", str(p)]) == 2
    assert capsys.readouterr().err.strip() == f"heeltoe sweep: error: {p}: file: not found"


def test_list_and_write_scenarios_run_nothing(tmp_path, capsys):
    p = write(tmp_path, 'base = "talos_short"\n[grid]\n"walk.ssp" = [0.6, 0.7]\n')
    assert cli_main(["sweep", str(p), "--list", "--write-scenarios", str(tmp_path / "v")]) == 0
    out = capsys.readouterr().out
    assert "2 runs of" in out and "run 1: walk.ssp = 0.7" in out
    files = sorted((tmp_path / "v").glob("*.toml"))
    assert [f.name for f in files] == ["run000.toml", "run001.toml"]
    assert load_scenario(files[1]).timing.ssp == 0.7
    assert not p.with_suffix(".csv").exists()

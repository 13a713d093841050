"""Scenario loading: the paper scenarios as written, and one clear error per bad input."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from planner.errors import ScenarioError
from planner.scenario import com_zmp_params, load_scenario, parse_scenario
from planner.sole import CircularSole, ClothoidSole

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
FIG8 = (SCENARIOS / "paper_fig8.toml").read_text()

FOOTSTEPS_TEXT = """
[planner]
com_height = 0.9
l_flat = 0.3
k_heel_deg_per_m = 40.0
k_toe_deg_per_m = 120.0
h_lift = 0.05
swing_pitch_order = 3

[sole]
kind = "circular"
l_heel = 0.07
l_toe = 0.07
width = 0.12
r_heel = 0.08
r_toe = 0.09

[[footsteps]]
foot = "left"
x = 0.0
y = 0.1

[[footsteps]]
foot = "right"
x = 0.0
y = -0.1

[[footsteps]]
foot = "left"
x = 0.4
y = 0.12
yaw = 0.2

[timing]
ssp = 0.6
dsp = 0.1
initial_dsp = 1.5
final_dsp = 1.2
"""


def test_paper_fig8_as_in_the_paper():
    sc = load_scenario(SCENARIOS / "paper_fig8.toml")
    assert sc.name == "paper_fig8"
    assert sc.text == FIG8
    assert sc.planner.com_height == 0.98 and sc.planner.h_lift == 0.03
    assert (sc.planner.l_flat, sc.planner.k_heel_deg_per_m, sc.planner.k_toe_deg_per_m) == (
        0.3,
        40.0,
        120.0,
    )
    assert isinstance(sc.sole, ClothoidSole)
    assert (sc.sole.l_heel, sc.sole.l_toe, sc.sole.kappa_heel, sc.sole.kappa_toe) == (
        0.04,
        0.04,
        180.0,
        180.0,
    )
    assert sc.timing.ssp == 0.5 and sc.timing.dsp == 0.05
    assert sc.walk.step_lengths == (0.3, 0.4, 0.5, 0.6, 0.7, 0.6, 0.5, 0.4, 0.3, 0.0)
    assert len(sc.footsteps) == 12  # the paper's 12 footsteps
    xs = [f.x for f in sc.footsteps]
    assert xs[-1] == pytest.approx(sum(sc.walk.step_lengths)) and xs[-1] == xs[-2]
    ys = sorted({round(f.y, 6) for f in sc.footsteps})
    assert ys == [-0.1025, 0.1025]
    assert sc.robot == {}  # the paper's robot: planner only, no [robot] table
    # the 0.7 m step needs 48 deg of toe pitch (eq. (19)); the sole's tip reaches 60 deg
    assert math.degrees(sc.sole.max_pitch_toe) == pytest.approx(60.0)


def test_fig9b_and_circular_differ_only_where_they_should():
    a = load_scenario(SCENARIOS / "paper_fig8.toml")
    b = load_scenario(SCENARIOS / "paper_fig9b.toml")
    c = load_scenario(SCENARIOS / "paper_circular.toml")
    assert b.timing.dsp == 0.2 and b.timing.ssp == a.timing.ssp
    assert b.footsteps == a.footsteps and b.sole == a.sole and b.planner == a.planner
    assert isinstance(c.sole, CircularSole)
    assert (c.sole.l_heel, c.sole.l_toe, c.sole.r_heel, c.sole.r_toe) == (0.07, 0.07, 0.08, 0.09)
    assert c.footsteps == a.footsteps and c.timing == a.timing


def test_explicit_footsteps_and_frozen():
    sc = parse_scenario(FOOTSTEPS_TEXT, "inline.toml")
    assert [f.foot for f in sc.footsteps] == ["left", "right", "left"]
    assert sc.footsteps[0].yaw == 0.0 and sc.footsteps[2].yaw == 0.2
    assert sc.walk is None and sc.timing.initial_dsp == 1.5
    assert sc.planner.swing_pitch_order == 3 and sc.robot == {}
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.planner = None  # type: ignore[misc]


def test_replan_overrides():
    sc = parse_scenario(FIG8 + "\n[replan]\nadjust_steps = 3\nmax_width = 0.35\n")
    assert sc.replan == (("adjust_steps", 3), ("max_width", 0.35))
    assert parse_scenario(FIG8).replan == ()


def test_cost_weights_reach_stage_1():
    text = FIG8.replace("swing_pitch_order = 5", "swing_pitch_order = 5\nreg_zmp = 0.003\n"
                        "max_iterations = 7")  # fmt: skip
    sc = parse_scenario(text)
    params = com_zmp_params(sc.planner)
    assert params.reg_zmp == 0.003 and params.max_iterations == 7
    assert params.l_flat == 0.3 and params.k_toe_deg_per_m == 120.0


def _sub(old: str, new: str, text: str = FIG8) -> str:
    assert old in text, old
    return text.replace(old, new, 1)


BAD = {
    "unknown table": (FIG8 + "\n[simulation]\nkp = 1\n", "simulation"),
    "unknown planner key": (_sub("h_lift = 0.03", "h_lift = 0.03\nswing_height = 0.1"),
                            "planner.swing_height"),
    "missing com_height": (_sub("com_height = 0.98 ", "# "), "planner.com_height"),
    "negative duration": (_sub("dsp = 0.05", "dsp = -0.05"), "walk.dsp"),
    "zero duration": (_sub("ssp = 0.5", "ssp = 0"), "walk.ssp"),
    "missing duration": (_sub("final_dsp = 1.0", ""), "walk.final_dsp"),
    "unknown sole kind": (_sub('kind = "clothoid"', 'kind = "elliptic"'), "sole.kind"),
    "circular key on clothoid": (_sub("kappa_toe = 180.0", "kappa_toe = 180.0\nr_toe = 0.09"),
                                 "sole.r_toe"),
    "nan height": (_sub("com_height = 0.98", "com_height = nan"), "planner.com_height"),
    "inf step": (_sub("0.3, 0.4, 0.5", "0.3, inf, 0.5"), "walk.step_lengths[1]"),
    "string number": (_sub("h_lift = 0.03", 'h_lift = "3 cm"'), "planner.h_lift"),
    "bool number": (_sub("l_flat = 0.3", "l_flat = true"), "planner.l_flat"),
    "bad order": (_sub("swing_pitch_order = 5", "swing_pitch_order = 4"),
                  "planner.swing_pitch_order"),
    "ramp above the cycloid": (_sub("swing_pitch_order = 5", "swing_pitch_order = 5\n"
                                    "swing_ramp_fraction = 0.6"), "planner.swing_ramp_fraction"),
    "zero ramp": (_sub("swing_pitch_order = 5", "swing_pitch_order = 5\nswing_ramp_fraction = 0"),
                  "planner.swing_ramp_fraction"),
    "negative pivot blend": (_sub("swing_pitch_order = 5", "swing_pitch_order = 5\n"
                                  "swing_pivot_blend_s = -0.01"), "planner.swing_pivot_blend_s"),
    "bad first foot": (_sub('first_foot = "right"', 'first_foot = "middle"'), "walk.first_foot"),
    "empty steps": (_sub("[0.3, 0.4, 0.5, 0.6, 0.7, 0.6, 0.5, 0.4, 0.3, 0.0]", "[]"),
                    "walk.step_lengths"),
    "zero width": (_sub("width = 0.13", "width = 0.0"), "sole.width"),
    "negative flat": (_sub("l_toe = 0.04", "l_toe = -0.04"), "sole.l_toe"),
    "unreachable toe pitch": (_sub("k_toe_deg_per_m = 120.0", "k_toe_deg_per_m = 200.0"),
                              "planner.k_toe_deg_per_m"),
    "unreachable heel pitch": (_sub("k_heel_deg_per_m = 40.0", "k_heel_deg_per_m = 400.0"),
                               "planner.k_heel_deg_per_m"),
    "short toe arc": (_sub("kappa_toe = 180.0", "kappa_toe = 180.0\ntoe_arc_length = 0.05"),
                      "planner.k_toe_deg_per_m"),
    "bad cost type": (_sub("h_lift = 0.03", "h_lift = 0.03\nmax_iterations = 2.5"),
                      "planner.max_iterations"),
    "negative cost": (_sub("h_lift = 0.03", "h_lift = 0.03\npenalty_weight = -1.0"),
                      "planner.penalty_weight"),
    "walk and footsteps": (FIG8 + '\n[[footsteps]]\nfoot = "right"\nx = 0\ny = 0\n',
                           "footsteps/walk"),
    "no walk": (FIG8.split("[walk]")[0], "footsteps/walk"),
    "walk with timing": (FIG8 + "\n[timing]\nssp = 1\n", "timing"),
    "robot not a table": (FIG8.split("[robot]")[0].replace('description', 'robot = "talos"\n'
                          'description'), "robot"),  # fmt: skip
    "not toml": ("[planner\ncom_height = 1", "toml"),
    "twice in a row": (_sub('foot = "right"\nx = 0.0\ny = -0.1', 'foot = "left"\nx = 0.0\n'
                            'y = -0.1', FOOTSTEPS_TEXT), "footsteps[1].foot"),
    "footsteps without timing": (FOOTSTEPS_TEXT.split("[timing]")[0], "timing"),
    "footstep unknown key": (_sub("yaw = 0.2", "yaw = 0.2\nz = 0.1", FOOTSTEPS_TEXT),
                             "footsteps[2].z"),
    "footstep missing x": (_sub("x = 0.4\n", "", FOOTSTEPS_TEXT), "footsteps[2].x"),
    "two footsteps": (_sub('[[footsteps]]\nfoot = "left"\nx = 0.4\ny = 0.12\nyaw = 0.2', "",
                           FOOTSTEPS_TEXT), "footsteps"),
    "timing unknown key": (_sub("ssp = 0.6", "ssp = 0.6\ntsp = 0.1", FOOTSTEPS_TEXT),
                           "timing.tsp"),
    "unknown replan key": (FIG8 + "\n[replan]\nstep_weigth = 3\n", "replan.step_weigth"),
    "negative replan value": (FIG8 + "\n[replan]\nblend_s = -0.1\n", "replan.blend_s"),
    "move_lead of 1": (FIG8 + "\n[replan]\nmove_lead = 1.0\n", "replan.move_lead"),
    "fractional adjust_steps": (FIG8 + "\n[replan]\nadjust_steps = 1.5\n",
                                "replan.adjust_steps"),
    "number switch": (FIG8 + "\n[replan]\nanchor_landing = 1\n", "replan.anchor_landing"),
    "replan not a table": (FIG8.split("[robot]")[0].replace('description', 'replan = true\n'
                           'description'), "replan"),  # fmt: skip
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_file_and_field(case):
    text, field = BAD[case]
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(text, "bad_scenario.toml")
    msg = str(exc.value)
    assert exc.value.field == field, msg
    assert msg.startswith(f"bad_scenario.toml: {field}: "), msg
    assert "\n" not in msg and len(msg) < 400


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioError) as exc:
        load_scenario(tmp_path / "nope.toml")
    assert str(exc.value).endswith("nope.toml: file: not found")


def test_docs_document_every_key_and_default():
    from planner.scenario import (
        FOOTSTEP_KEYS,
        PLANNER_REQUIRED,
        SOLE_COMMON_REQUIRED,
        SOLE_KIND_REQUIRED,
        SOLE_OPTIONAL,
        TIMING_KEYS,
        TOP_LEVEL_KEYS,
        WALK_KEYS,
        cost_keys,
    )

    readme = (SCENARIOS.parent / "docs" / "scenarios.md").read_text()
    keys = [*PLANNER_REQUIRED, "swing_pitch_order", "swing_ramp_fraction", "swing_pivot_blend_s",
            *SOLE_COMMON_REQUIRED,
            *SOLE_OPTIONAL, *WALK_KEYS, *TIMING_KEYS, *FOOTSTEP_KEYS, "description",
            "kind"]  # fmt: skip
    for kind_keys in SOLE_KIND_REQUIRED.values():
        keys += kind_keys
    for key in keys:
        assert f"`{key}`" in readme, key
    for table in set(TOP_LEVEL_KEYS) - {"description"}:
        assert f"`[{table}]`" in readme or f"`[[{table}]]`" in readme, table
    rows = {
        line.split("|")[1].strip(): [c.strip() for c in line.strip().strip("|").split("|")]
        for line in readme.splitlines()
        if line.startswith("| `")
    }
    for key, default in cost_keys().items():
        assert float(rows[f"`{key}`"][2]) == float(default), key
    from planner.scenario import replan_keys

    for key, default in replan_keys().items():
        cell = rows[f"`{key}`"][2]
        if isinstance(default, bool):
            assert cell == str(default).lower(), key
        else:
            assert float(cell) == float(default), key


@pytest.mark.parametrize(
    ("old", "new", "field", "at"),
    [
        ("k_toe_deg_per_m = 120.0", "k_toe_deg_per_m = 300.0", "planner.k_toe_deg_per_m", 1),
        ("k_heel_deg_per_m = 40.0", "k_heel_deg_per_m = 300.0", "planner.k_heel_deg_per_m", 2),
    ],
)
def test_unreachable_pitch_names_the_footstep(old, new, field, at):
    """The eq. (19) limit is largest around the longest step: toe-off at the footstep it
    starts from, heel strike at the one it lands on."""
    with pytest.raises(ScenarioError) as e:
        parse_scenario(FIG8.replace(old, new, 1), "fig8.toml")
    assert e.value.field == field and "\n" not in str(e.value)
    lengths = load_scenario(SCENARIOS / "paper_fig8.toml").walk.step_lengths
    j = max(range(len(lengths)), key=lambda i: lengths[i])  # step j: footstep j+1 -> j+2
    foot = load_scenario(SCENARIOS / "paper_fig8.toml").footsteps[j + at].foot
    assert f"at footstep {j + at} ({foot}: " in e.value.problem
    assert f"{lengths[j]:.2f} m step" in e.value.problem

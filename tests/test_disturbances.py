"""[[disturbances]] in scenario files: parsed as given, every bad value a one-line error."""

from __future__ import annotations

from pathlib import Path

import pytest

from planner.errors import ScenarioError
from planner.scenario import DEFAULT_PUSH_DURATION_S, parse_scenario, walk_duration

FLAT = (Path(__file__).resolve().parents[1] / "scenarios" / "talos_flat.toml").read_text()
PUSH = """
[[disturbances]]
kind = "push"
body = "torso_2_link"
t = 2.5
duration = 0.1
force = [0.0, 150.0, 0.0]
"""


def test_pushes_are_parsed_as_given() -> None:
    sc = parse_scenario(FLAT + PUSH + '\n[[disturbances]]\nkind = "push"\nt = 3\n'
                        "force = [-400, 0, 10.5]\n")  # fmt: skip
    a, b = sc.disturbances
    assert (a.kind, a.body, a.t, a.duration, a.force) == ("push", "torso_2_link", 2.5, 0.1,
                                                          (0.0, 150.0, 0.0))  # fmt: skip
    assert a.impulse == pytest.approx((0.0, 15.0, 0.0))
    assert (b.body, b.t, b.duration, b.force) == (None, 3.0, DEFAULT_PUSH_DURATION_S,
                                                  (-400.0, 0.0, 10.5))  # fmt: skip
    assert parse_scenario(FLAT).disturbances == ()


END = walk_duration(parse_scenario(FLAT).footsteps, parse_scenario(FLAT).timing)

BAD = {
    "unknown kind": ('kind = "push"', 'kind = "kick"', "disturbances[0].kind"),
    "unknown key": ("duration = 0.1", "duration = 0.1\npoint = [0, 0, 1]", "disturbances[0].point"),
    "missing force": ("force = [0.0, 150.0, 0.0]", "", "disturbances[0].force"),
    "missing t": ("t = 2.5", "", "disturbances[0].t"),
    "negative duration": ("duration = 0.1", "duration = -0.1", "disturbances[0].duration"),
    "zero duration": ("duration = 0.1", "duration = 0", "disturbances[0].duration"),
    "negative t": ("t = 2.5", "t = -1.0", "disturbances[0].t"),
    "t past the end": ("t = 2.5", f"t = {END + 0.01}", "disturbances[0].t"),
    "nan force": ("force = [0.0, 150.0, 0.0]", "force = [0.0, nan, 0.0]",
                  "disturbances[0].force[1]"),
    "inf force": ("force = [0.0, 150.0, 0.0]", "force = [inf, 0.0, 0.0]",
                  "disturbances[0].force[0]"),
    "short force": ("force = [0.0, 150.0, 0.0]", "force = [0.0, 150.0]", "disturbances[0].force"),
    "string force": ("force = [0.0, 150.0, 0.0]", 'force = [0.0, "150", 0.0]',
                     "disturbances[0].force[1]"),
    "empty body": ('body = "torso_2_link"', 'body = ""', "disturbances[0].body"),
    "number body": ('body = "torso_2_link"', "body = 3", "disturbances[0].body"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_disturbances_name_file_and_field(case: str) -> None:
    old, new, field = BAD[case]
    text = (FLAT + PUSH).replace(old, new, 1)
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(text, "pushed.toml")
    msg = str(exc.value)
    assert exc.value.field == field, msg
    assert msg.startswith(f"pushed.toml: {field}: ") and "\n" not in msg, msg


def test_disturbances_must_be_an_array_of_tables() -> None:
    with pytest.raises(ScenarioError) as exc:
        parse_scenario('disturbances = "push"\n' + FLAT, "pushed.toml")
    assert exc.value.field == "disturbances"


def test_second_push_is_named_by_its_index() -> None:
    text = FLAT + PUSH + PUSH.replace("duration = 0.1", "duration = -2")
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(text, "pushed.toml")
    assert exc.value.field == "disturbances[1].duration"


def test_unknown_body_is_one_line_where_the_model_is_known(tmp_path, capsys) -> None:
    """heeltoe check builds the robot's MuJoCo model to check the pushed bodies; heeltoe run's
    --push names its own field."""
    from sim.cli import main

    short = FLAT.replace('step_lengths = [0.2, 0.3, 0.3, 0.3, 0.3, 0.2, 0.0]',
                         'step_lengths = [0.2, 0.0]')  # fmt: skip
    path = tmp_path / "pushed.toml"
    path.write_text(short + PUSH.replace("torso_2_link", "torso_3_link").replace("2.5", "1.0"))
    assert main(["check", str(path)]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert f"{path}: disturbances[0].body: unknown body 'torso_3_link'; allowed: " in line
    assert "torso_2_link" in line and "base_link" in line
    path.write_text(short)
    assert main(["run", str(path), "--no-progress", "--push", "1.0,100,0,0,0.1,nobody"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "--push: unknown body 'nobody'; allowed: " in line


def test_push_argument() -> None:
    from planner.errors import HeeltoeError
    from sim.disturbance import parse_push

    p = parse_push("2.5,0,150")
    assert (p.kind, p.body, p.t, p.duration, p.force) == ("push", None, 2.5, 0.1, (0.0, 150.0, 0.0))
    p = parse_push("1, -400, 0, 20, 0.05, arm_left_1_link")
    assert (p.body, p.duration, p.force) == ("arm_left_1_link", 0.05, (-400.0, 0.0, 20.0))
    for bad in ("2.5,0", "a,0,0", "1,2,3,4,5,6,7", "-1,0,0", "1,0,0,0,0", "1,0,0,0,0.1,",
                "1,nan,0"):  # fmt: skip
        with pytest.raises(HeeltoeError) as e:
            parse_push(bad)
        assert str(e.value).startswith("--push: ") and "\n" not in str(e.value)

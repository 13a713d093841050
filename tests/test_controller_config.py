"""The scenario's ``[controller]`` table: overrides reach the controller, mistakes are one line."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from control.controller import ControllerParams
from planner.errors import ScenarioError
from planner.scenario import parse_scenario
from sim.cli import main as cli_main
from sim.controller_config import scenario_controller

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "scenarios" / "talos_short.toml"


def with_controller(table: str) -> str:
    return SHORT.read_text() + "\n" + table


def test_overrides_nested_and_top_level_fields():
    sc = parse_scenario(
        with_controller(
            "[controller]\npd_gains = { arms = [100, 3.5] }\n"
            "qp_torque_limits = { legs = 1.0, arms = 2 }\n"
            "[controller.accel]\nff_filter_s = { arms = 0.01 }\n"
            "[controller.contact]\nearly_touchdown = false\n"
            "[controller.ik]\nw_am = 0.01\nacc_limits = { arms = 50.0, torso = 80 }\n"
            "posture_weights = { arms = 1.0 }\n"
            'locked_joints = ["head_1_joint", "head_2_joint"]\n'
        ),
        "inline.toml",
    )
    cp = scenario_controller(sc)
    default = ControllerParams()
    assert cp.pd_gains == (("arms", 100.0, 3.5),) and cp.contact.early_touchdown is False
    assert cp.ik.locked_joints == ("head_1_joint", "head_2_joint")
    assert cp.ik.w_am == 0.01
    assert cp.ik.acc_limits == (("arms", 50.0), ("torso", 80.0))
    assert cp.ik.posture_weights == (("arms", 1.0),)
    assert cp.qp_torque_limits == (("legs", 1.0), ("arms", 2.0))
    assert cp.accel.ff_filter_s == (("arms", 0.01),)
    assert cp.accel.kp_joint == default.accel.kp_joint
    # everything else keeps its default
    changed = {"pd_gains", "contact", "ik", "qp_torque_limits", "accel"}
    for f in fields(ControllerParams):
        if f.name not in changed:
            assert getattr(cp, f.name) == getattr(default, f.name), f.name
    assert cp.ik.w_com == default.ik.w_com and cp.qp == default.qp
    assert cp.contact.rolling_pitch_rad == default.contact.rolling_pitch_rad


def test_no_table_gives_the_defaults():
    assert scenario_controller(parse_scenario(SHORT.read_text())) == ControllerParams()


@pytest.mark.parametrize(
    ("table", "field_name", "allowed"),
    [
        ("[controller]\nkp_arm = 1\n", "controller.kp_arm", "accel, balance, com"),
        ("[controller]\npd_gains = { arm = [1, 2] }\n", "controller.pd_gains.arm",
         "allowed: ankles, arms, grippers, head, legs, torso"),
        ("[controller]\npd_gains = { arms = [1] }\n", "controller.pd_gains.arms", "[kp, kd]"),
        ("[controller]\npd_gains = { arms = [1, -2] }\n", "controller.pd_gains.arms", ">= 0"),
        ("[controller.ik]\nacc_limits = { ankles = 3 }\n", "controller.ik.acc_limits.ankles",
         "allowed: arms, grippers, head, legs, torso"),
        ("[controller.ik]\nlocked_joints = [\"neck\"]\n", "controller.ik.locked_joints",
         "no joint 'neck'"),
        ("[controller.ik]\nw_angular = 1\n", "controller.ik.w_angular", "w_am"),
        ("[controller.ik]\nw_am = -0.1\n", "controller.ik.w_am", ">= 0"),
        ('[controller.ik]\nw_am = "low"\n', "controller.ik.w_am", ">= 0"),
        ("[controller.balance]\nk_yaw = true\n", "controller.balance.k_yaw", ">= 0"),
        ("[controller]\nik = 3\n", "controller.ik", "table"),
        ("[controller.ik]\nacc_limits = 50\n", "controller.ik.acc_limits", "by joint group"),
        ("[controller.ik]\nacc_limits = { arms = inf }\n", "controller.ik.acc_limits.arms",
         ">= 0"),
        ("[controller.ik]\nlocked_joints = \"head_1_joint\"\n", "controller.ik.locked_joints",
         "list of joint names"),
        ("[controller.contact]\nearly_touchdown = 1\n", "controller.contact.early_touchdown",
         "true or false"),
        ("[controller]\nqp_backend = 3\n", "controller.qp_backend", "string"),
        ("[controller]\nqp_torque_limits = { ankles = 1 }\n",
         "controller.qp_torque_limits.ankles", "allowed: arms, grippers, head, legs, torso"),
        ("[controller]\nqp_torque_limits = { legs = -1 }\n", "controller.qp_torque_limits.legs",
         ">= 0"),
        ("[controller.ik]\nposture_weights = { ankles = 1 }\n",
         "controller.ik.posture_weights.ankles", "allowed: arms, grippers, head, legs, torso"),
        ("[controller.ik]\nposture_weights = { arms = -1 }\n",
         "controller.ik.posture_weights.arms", ">= 0"),
        ("[controller.accel]\nff_filter_s = { ankles = 0.01 }\n",
         "controller.accel.ff_filter_s.ankles", "allowed: arms, grippers, head, legs, torso"),
        ("[controller.accel]\nff_filter_s = { arms = -0.01 }\n",
         "controller.accel.ff_filter_s.arms", ">= 0"),
        ("[controller.accel]\nff_filter_s = 0.01\n", "controller.accel.ff_filter_s",
         "by joint group"),
        ("[controller.reach]\nmax_drop_m = -0.05\n", "controller.reach.max_drop_m", ">= 0"),
        ("[controller.reach]\ndrop_m = 0.05\n", "controller.reach.drop_m",
         "allowed: margin_m, max_drop_m, smooth_s"),
    ],
)  # fmt: skip
def test_mistakes_name_the_file_the_key_and_what_is_allowed(table, field_name, allowed):
    sc = parse_scenario(with_controller(table), "bad.toml")
    with pytest.raises(ScenarioError) as e:
        scenario_controller(sc)
    msg = str(e.value)
    assert msg.startswith(f"bad.toml: {field_name}: ") and allowed in msg and "\n" not in msg


def test_controller_table_must_be_a_table():
    with pytest.raises(ScenarioError, match="controller: must be a table"):
        parse_scenario('controller = "fast"\n' + SHORT.read_text(), "bad.toml")


def test_heeltoe_run_applies_the_table_before_planning(tmp_path, capsys):
    """The scenario's back end reaches ``heeltoe run``: an unknown one is the one-line error of
    ``--qp``, raised before anything is planned or written."""
    bad = tmp_path / "bad.toml"
    bad.write_text(with_controller('[controller]\nqp_backend = "nope"\n'))
    out = tmp_path / "summary.json"
    assert cli_main(["run", str(bad), "--summary", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert "nope" in err and "allowed" in err and "\n" not in err
    assert not out.exists()
    # a wrong key is a one-line error naming the file and the key
    bad.write_text(with_controller("[controller.ik]\nw_amm = 1\n"))
    assert cli_main(["run", str(bad), "--summary", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{bad}: controller.ik.w_amm: unknown key; allowed:" in err[0]
    assert not out.exists()

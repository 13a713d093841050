"""The legs' reach against a plan (control.leg_reach, ``heeltoe torques``).

Checked against geometry derived separately: the stretched length is the sum of the thigh's and
the shank's hip-knee and knee-ankle distances (Talos's hip, knee and ankle centres align at
the straight knee), the excess at the standing posture is its own forward kinematics, a yaw of
the whole robot leaves it unchanged, and the plan's footsteps decide its sign.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import models
from control.kernels import yaw_rotation
from control.leg_reach import leg_geometry, reach_excess
from planner.plan import plan as make_plan
from planner.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def talos():
    robot = models.get_robot("talos")
    model = models.build_pinocchio(robot)
    return robot, model, models.reference_configuration(robot, model)


def _centres(model, q, legs):
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    return [data.oMi[model.getJointId(n)].translation.copy() for n in legs]


def test_stretched_length_is_thigh_plus_shank(talos):
    robot, model, q_ref = talos
    for foot in robot.feet:
        geo = leg_geometry(model, q_ref, foot.leg_joints, foot.sole_frame)
        hip, knee, ankle = _centres(model, q_ref, foot.leg_joints[2:5])
        thigh_shank = np.linalg.norm(knee - hip) + np.linalg.norm(ankle - knee)
        assert geo.length == pytest.approx(thigh_shank, abs=1e-4)
        assert geo.length > np.linalg.norm(ankle - hip)  # the standing knee is bent
        iq = model.joints[model.getJointId(foot.leg_joints[3])].idx_q
        assert model.lowerPositionLimit[iq] <= geo.knee_at_length <= model.upperPositionLimit[iq]


def test_excess_at_the_standing_posture_is_its_own_kinematics_whatever_the_yaw(talos):
    robot, model, q_ref = talos
    data = model.createData()
    for yaw in (0.0, 0.7, -2.0):
        q = q_ref.copy()
        q[3:7] = pin.Quaternion(yaw_rotation(yaw)).coeffs()
        com = pin.centerOfMass(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        soles = [data.oMf[model.getFrameId(f.sole_frame)] for f in robot.feet]
        rots = [np.array([s.rotation]) for s in soles]
        for foot, sole in zip(robot.feet, soles, strict=True):
            geo = leg_geometry(model, q_ref, foot.leg_joints, foot.sole_frame)
            hip, ankle = _centres(model, q, (foot.leg_joints[2], foot.leg_joints[4]))
            ex = reach_excess(geo, com[None], sole.translation[None], sole.rotation[None], *rots)
            assert ex[0] == pytest.approx(np.linalg.norm(hip - ankle) - geo.length, abs=1e-9)


def test_long_steps_leave_the_reach_and_short_steps_stay_within(talos):
    """The excess follows the footsteps: talos_flat's 0.3 m steps stay within reach, the same
    walk with 0.7 m steps does not, and most in swing, when the swing foot reaches for a
    foothold still far ahead of the hip."""
    robot, model, q_ref = talos
    geos = [leg_geometry(model, q_ref, f.leg_joints, f.sole_frame) for f in robot.feet]
    sc = load_scenario(ROOT / "scenarios" / "talos_flat.toml")
    steps = "step_lengths = [0.3, 0.5, 0.7, 0.7, 0.5, 0.3, 0.0]"
    text = re.sub(r"(?m)^step_lengths = .*$", steps, sc.text)
    long = parse_scenario(text, "long.toml")
    worst = {}
    for name, scenario in (("short", sc), ("long", long)):
        pl = make_plan(scenario)
        arr = pl.evaluate(np.arange(0.0, pl.duration, 5e-3))
        ex = np.stack([
            reach_excess(g, arr["com"], arr[f"foot_{s}_pos"], arr[f"foot_{s}_rot"],
                         arr["foot_r_rot"], arr["foot_l_rot"])
            for g, s in zip(geos, "rl", strict=True)
        ], axis=1)  # fmt: skip
        swing = ~np.stack([arr["contact_r"], arr["contact_l"]], axis=1)
        worst[name] = (ex[swing].max(), ex[~swing].max())
    assert max(worst["short"]) < 0.0
    assert worst["long"][0] > 0.0
    assert worst["long"][0] > worst["long"][1]


def test_a_leg_needs_six_joints(talos):
    robot, model, q_ref = talos
    with pytest.raises(ValueError, match="6 joints"):
        leg_geometry(model, q_ref, robot.feet[0].leg_joints[:5], robot.feet[0].sole_frame)


def test_the_hip_centre_is_the_hip_pitch_joint():
    """The G1's three hip joints are apart (pitch, roll, yaw down the thigh): the hip centre is
    its hip pitch joint's origin, the stretched length is measured from there, and its flat
    0.2 m walk stays within reach."""
    robot = models.get_robot("g1")
    model = models.build_pinocchio(robot)
    q_ref = models.reference_configuration(robot, model)
    data = model.createData()
    com = pin.centerOfMass(model, data, q_ref)
    for foot in robot.feet:
        geo = leg_geometry(model, q_ref, foot.leg_joints, foot.sole_frame)
        pitch = next(n for n in foot.leg_joints if n.endswith("hip_pitch_joint"))
        (hip,) = _centres(model, q_ref, (pitch,))
        np.testing.assert_allclose(com + geo.hip_from_com, hip, atol=1e-12)
        (ankle,) = _centres(model, q_ref, (foot.leg_joints[4],))
        assert geo.length > np.linalg.norm(ankle - hip)  # the standing knee is bent
        q = q_ref.copy()
        q[model.joints[model.getJointId(foot.leg_joints[3])].idx_q] = geo.knee_at_length
        hip_s, ankle_s = _centres(model, q, (pitch, foot.leg_joints[4]))
        assert geo.length == pytest.approx(np.linalg.norm(ankle_s - hip_s), abs=1e-12)
    pl = make_plan(load_scenario(ROOT / "scenarios" / "sweeps" / "bases" / "g1_flat.toml"))
    arr = pl.evaluate(np.arange(0.0, pl.duration, 5e-3))
    for side, foot in zip("rl", robot.feet, strict=True):
        geo = leg_geometry(model, q_ref, foot.leg_joints, foot.sole_frame)
        ex = reach_excess(geo, arr["com"], arr[f"foot_{side}_pos"], arr[f"foot_{side}_rot"],
                          arr["foot_r_rot"], arr["foot_l_rot"])  # fmt: skip
        assert ex.max() < 0.0

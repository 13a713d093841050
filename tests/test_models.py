"""Robot descriptions and the Pinocchio model, checked against the URDF/SRDF read independently."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import models
from models import g1, talos
from planner.errors import HeeltoeError


@pytest.fixture(scope="module")
def robot():
    return models.get_robot("talos")


@pytest.fixture(scope="module")
def pin_model(robot):
    return models.build_pinocchio(robot)


def _urdf_root(robot):
    return ET.parse(str(robot.urdf)).getroot()


def test_list_and_files(robot):
    assert {"talos", "g1"} <= set(models.list_robots())
    assert robot.urdf.is_file() and robot.urdf.name == "talos_reduced.urdf"
    assert robot.srdf.is_file()
    # resolved through the installed distribution, not a path in the repo
    assert "example-robot-data" in str(robot.urdf)
    assert all(p.is_dir() for p in robot.package_dirs)


def test_unknown_robot_lists_available():
    with pytest.raises(models.UnknownRobotError) as exc:
        models.get_robot("no_such_robot")
    assert isinstance(exc.value, HeeltoeError)
    msg = str(exc.value)
    assert "no_such_robot" in msg and "talos" in msg


@pytest.mark.parametrize("module", [talos, g1])
def test_missing_urdf_names_the_path(tmp_path, module):
    with pytest.raises(models.RobotFileError) as exc:
        module.describe(robots_dir=tmp_path)
    assert isinstance(exc.value, HeeltoeError)
    assert str(tmp_path.joinpath(*module.URDF_RELPATH)) in str(exc.value)
    assert "URDF" in str(exc.value)


@pytest.mark.parametrize("name, n_joints", [("talos", 32), ("g1", 29)])
def test_joint_groups_cover_urdf_actuated_joints(name, n_joints):
    robot = models.get_robot(name)
    root = _urdf_root(robot)
    movable = {j.get("name") for j in root.findall("joint") if j.get("type") != "fixed"}
    grouped = robot.legs + robot.torso + robot.arms + robot.grippers + robot.head
    assert len(grouped) == len(set(grouped)) == n_joints
    assert set(grouped) == movable
    assert robot.actuated_joints == grouped
    for f in robot.feet:
        assert set(f.leg_joints) <= set(robot.legs)
        assert set(f.ankle_joints) <= set(f.leg_joints) and len(f.ankle_joints) == 2
        assert f.side in f.sole_link and f.side in f.sole_frame
    # the gain groups partition the joints too, the ankles in their own
    gain = [j for joints in robot.gain_groups.values() for j in joints]
    assert sorted(gain) == sorted(grouped)
    assert set(robot.gain_groups["ankles"]) == set(robot.ankle_joints)
    assert set(robot.ik_locked) <= movable
    assert set(robot.acc_limits) <= set(robot.joint_groups)


def test_pinocchio_model_matches_urdf(robot, pin_model):
    root = _urdf_root(robot)
    mass = sum(
        float(link.find("inertial/mass").get("value"))
        for link in root.iter("link")
        if link.find("inertial") is not None
    )
    assert pin_model.nq == 39 and pin_model.nv == 38
    assert pin_model.njoints - 2 == 32
    assert math.isclose(pin.computeTotalMass(pin_model), mass, rel_tol=1e-12)
    limits = {
        j.get("name"): j.find("limit") for j in root.findall("joint") if j.get("type") == "revolute"
    }
    for jid in range(2, pin_model.njoints):
        name = pin_model.names[jid]
        iq, iv = pin_model.joints[jid].idx_q, pin_model.joints[jid].idx_v
        lim = limits[name]
        assert pin_model.lowerPositionLimit[iq] == pytest.approx(float(lim.get("lower")))
        assert pin_model.upperPositionLimit[iq] == pytest.approx(float(lim.get("upper")))
        assert pin_model.effortLimit[iv] == pytest.approx(float(lim.get("effort")))
        assert pin_model.armature[iv] == pytest.approx(robot.armature(name))


def test_reference_configuration_from_srdf(robot, pin_model):
    q = models.reference_configuration(robot, pin_model)
    srdf = ET.parse(str(robot.srdf)).getroot()
    state = next(g for g in srdf.iter("group_state") if g.get("name") == "half_sitting")
    values = {
        j.get("name"): [float(x) for x in j.get("value").split()] for j in state.iter("joint")
    }
    neutral = pin.neutral(pin_model)
    for jid in range(2, pin_model.njoints):
        name = pin_model.names[jid]
        iq = pin_model.joints[jid].idx_q
        expected = values[name][0] if name in values else neutral[iq]  # grippers: not listed
        assert q[iq] == pytest.approx(expected, abs=1e-12)
    assert len(values) == 31  # root + 30 joints
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, q)
    soles = [data.oMf[pin_model.getFrameId(f.sole_frame)] for f in robot.feet]
    # soles on z = 0 and flat (the SRDF rolls the ankles by 0.0017 rad), CoM 0.877 m above
    for s in soles:
        assert s.translation[2] == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(s.rotation, np.eye(3), atol=2e-3)
    com = pin.centerOfMass(pin_model, data, q)
    assert com[2] == pytest.approx(0.877, abs=0.002)
    assert abs(com[2] - robot.com_height_m) < 0.01
    spacing = soles[1].translation[1] - soles[0].translation[1]
    assert spacing == pytest.approx(robot.lateral_spacing_m, abs=0.002)


def test_sole_frame_is_sole_link_plus_offset(robot, pin_model):
    data = pin_model.createData()
    q = pin.randomConfiguration(pin_model, -np.ones(pin_model.nq), np.ones(pin_model.nq))
    pin.framesForwardKinematics(pin_model, data, q)
    for f in robot.feet:
        link = data.oMf[pin_model.getFrameId(f.sole_link)]
        frame = data.oMf[pin_model.getFrameId(f.sole_frame)]
        assert np.allclose(frame.translation, link.act(robot.sole_offset_array()), atol=1e-12)
        assert np.allclose(frame.rotation, link.rotation, atol=1e-12)
        ankle = data.oMf[pin_model.getFrameId(f.ankle_link)]
        # the sole surface is 0.107 m below the ankle along the foot's z
        assert np.allclose(ankle.actInv(link.translation), [0, 0, -0.107], atol=1e-9)


#: x extent of each robot's original foot in its sole frame (URDF meshes, measured)
FOOT_X = {"talos": (-0.116, 0.105), "g1": (-0.104, 0.104)}


@pytest.mark.parametrize("kind", ["circular", "clothoid"])
@pytest.mark.parametrize("name", ["talos", "g1"])
def test_default_soles_fit_the_foot(name, kind):
    robot = models.get_robot(name)
    sole = robot.default_sole(kind)
    assert sole.kind == kind
    assert sole.width == pytest.approx(robot.foot_width_m)
    # fits the robot's foot (Talos 0.22 m x 0.13 m; G1 0.21 m x 0.076 m)
    heel_tip, toe_tip = sole.contact_point(np.array([sole.d_min, sole.d_max]))
    lo, hi = FOOT_X[name]
    assert lo - 0.005 <= heel_tip[0] < lo + 0.03 and hi - 0.03 < toe_tip[0] <= hi + 0.005
    assert sole.length == pytest.approx(robot.foot_length_m, abs=0.01)
    # generous tip pitch: covers the scenarios' toe and heel limits
    assert math.degrees(sole.max_pitch_toe) >= 45.0
    assert math.degrees(sole.max_pitch_heel) >= 30.0
    # the sole frame origin is the middle of the flat section
    assert sole.l_heel == pytest.approx(sole.l_toe)
    assert robot.sole_thickness_m > max(heel_tip[1], toe_tip[1])


def test_unknown_sole_kind(robot):
    with pytest.raises(HeeltoeError, match="circular, clothoid"):
        robot.default_sole("square")


def test_g1_without_srdf_uses_its_standing_posture():
    robot = models.get_robot("g1")
    assert robot.srdf is None
    pm = models.build_pinocchio(robot)
    q = models.reference_configuration(robot, pm)
    for name, value in robot.reference_joints.items():
        assert q[pm.joints[pm.getJointId(name)].idx_q] == value
    data = pm.createData()
    pin.framesForwardKinematics(pm, data, q)
    soles = [data.oMf[pm.getFrameId(f.sole_frame)] for f in robot.feet]
    for s in soles:  # hips + knees + ankles sum to 0: the soles are flat, on z = 0
        assert s.translation[2] == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(s.rotation, np.eye(3), atol=1e-9)
    com = pin.centerOfMass(pm, data, q)
    assert abs(com[2] - robot.com_height_m) < 0.01
    assert abs(com[0] - soles[0].translation[0]) < robot.default_sole("clothoid").l_toe
    # the sole frame: on the bottom of the ankle roll link's foot mesh, mid-length
    assert robot.foot("left").sole_link == robot.foot("left").ankle_link
    assert soles[1].translation[1] - soles[0].translation[1] == pytest.approx(
        robot.lateral_spacing_m, abs=0.002
    )


def test_descriptions_are_hashable_values():
    a, b = models.get_robot("talos"), models.get_robot("talos")
    assert a == b and hash(a) == hash(b)  # usable as a cache key
    assert a != models.get_robot("g1")

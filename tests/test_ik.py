"""The whole-body IK fed a real plan kinematically (no dynamics) tracks CoM and sole poses.

The errors are measured independently of the IK's own bookkeeping: Pinocchio forward
kinematics and centre of mass on the IK's integrated configuration, compared with the plan
sample at every tick, for a flat-contact plan and a heel-to-toe plan (pitched soles).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import models
from control.ik import WholeBodyIk
from planner.plan import plan as make_plan
from planner.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
LOCKED = ("gripper_", "head_")

HEELTOE = (
    (ROOT / "scenarios" / "talos_short.toml")
    .read_text()
    .replace("step_lengths = [0.2, 0.2, 0.2, 0.0]", "step_lengths = [0.3, 0.5, 0.6, 0.0]")
)


@pytest.fixture(scope="module")
def talos():
    robot = models.get_robot("talos")
    model = models.build_pinocchio(robot)
    q0 = models.reference_configuration(robot, model)
    return robot, model, q0


def run_ik(robot, model, q0, pl):
    feet = tuple(f.sole_frame for f in robot.feet)
    locked = tuple(n for n in model.names[2:] if n.startswith(LOCKED))
    ik = WholeBodyIk(model, feet, robot.base_link, q0, 1e-3, locked=locked)
    ik.reset(q0)
    ik.converge(pl.sample(0.0), 300)
    data = model.createData()
    fids = [model.getFrameId(f) for f in feet]
    n = int(pl.duration / 1e-3)
    worst = np.zeros(3)  # com (m), foot position (m), foot rotation (rad)
    max_pitch = 0.0
    lo, hi = model.lowerPositionLimit[7:], model.upperPositionLimit[7:]
    vmax = model.velocityLimit[6:]
    for k in range(1, n + 1):
        s = pl.sample(k * 1e-3)
        q, v, _ = ik.step(s)
        pin.framesForwardKinematics(model, data, q)
        com = pin.centerOfMass(model, data, q, False)
        worst[0] = max(worst[0], np.abs(com - s.com).max())
        for fid, pos, rot in (
            (fids[0], s.foot_r_pos, s.foot_r_rot),
            (fids[1], s.foot_l_pos, s.foot_l_rot),
        ):
            M = data.oMf[fid]
            worst[1] = max(worst[1], np.abs(M.translation - pos).max())
            worst[2] = max(worst[2], np.linalg.norm(pin.log3(rot.T @ M.rotation)))
        max_pitch = max(max_pitch, abs(s.pitch_r), abs(s.pitch_l))
        assert np.all(q[7:] >= lo - 1e-9) and np.all(q[7:] <= hi + 1e-9)
        assert np.all(np.abs(v[6:]) <= vmax + 1e-9)
    return worst, max_pitch


@pytest.mark.parametrize("which", ["flat", "heeltoe"])
def test_ik_reproduces_plan(talos, which):
    robot, model, q0 = talos
    if which == "flat":
        sc = load_scenario(ROOT / "scenarios" / "talos_short.toml")
    else:
        sc = parse_scenario(HEELTOE, "heeltoe-test")
    pl = make_plan(sc)
    worst, max_pitch = run_ik(robot, model, q0, pl)
    assert worst[0] < 1e-3, f"CoM error {worst[0] * 1e3:.2f} mm"
    assert worst[1] < 1e-3, f"foot position error {worst[1] * 1e3:.2f} mm"
    assert worst[2] < 0.01, f"foot rotation error {worst[2]:.4f} rad"
    if which == "heeltoe":
        assert max_pitch > np.radians(10.0)  # the plan really pitches the soles


def arm_accelerations(robot, model, q0, pl, a_max=None):
    """Largest finite-difference acceleration (rad/s^2) of the arm joints over the IK's replay
    of ``pl`` (arms limited to ``a_max``, None: no limit), and the worst CoM and sole position
    errors (m) against the plan."""
    feet = tuple(f.sole_frame for f in robot.feet)
    locked = tuple(n for n in model.names[2:] if n.startswith(LOCKED))
    acc = np.array([a_max if n in robot.arms and a_max else np.inf for n in model.names[2:]])
    ik = WholeBodyIk(model, feet, robot.base_link, q0, 1e-3, locked=locked, acc_limit=acc)
    ik.reset(q0)
    ik.converge(pl.sample(0.0), 300)
    arms = [model.joints[j].idx_v for j in range(2, model.njoints)
            if model.names[j] in robot.arms]  # fmt: skip
    data = model.createData()
    fids = [model.getFrameId(f) for f in feet]
    v_prev, acc, err = ik.v[arms].copy(), 0.0, 0.0
    for k in range(1, int(pl.duration / 1e-3) + 1):
        s = pl.sample(k * 1e-3)
        q, v, _ = ik.step(s)
        acc = max(acc, float(np.abs(v[arms] - v_prev).max()) / 1e-3)
        v_prev = v[arms].copy()
        pin.framesForwardKinematics(model, data, q)
        err = max(err, float(np.abs(pin.centerOfMass(model, data, q, False) - s.com).max()))
        for fid, pos in ((fids[0], s.foot_r_pos), (fids[1], s.foot_l_pos)):
            err = max(err, float(np.abs(data.oMf[fid].translation - pos).max()))
    return acc, err


def test_ik_acceleration_limit_bounds_the_arms(talos):
    """With an acceleration limit the arms' velocity changes by at most a_max dt per tick
    (measured on the returned velocities), while the legs still track CoM and soles within
    1 mm; without any limit the same plan moves them faster (the limit is really active)."""
    robot, model, q0 = talos
    pl = make_plan(parse_scenario(HEELTOE, "heeltoe-test"))
    a_max = 20.0
    free, _ = arm_accelerations(robot, model, q0, pl)
    limited, err = arm_accelerations(robot, model, q0, pl, a_max)
    assert free > 2.0 * a_max
    assert limited <= a_max * (1.0 + 1e-9)
    assert err < 1e-3, f"tracking error {err * 1e3:.2f} mm"


def test_bounded_marks_the_ticks_whose_bounds_change_the_velocity(talos):
    """``WholeBodyIk.bounded`` (logged as ``ik_bounded``): with the arms limited to 20 rad/s^2
    some ticks are bounded, and in each of them an arm joint's velocity changed by exactly its
    a_max dt (read off the returned velocities); the slow flat walk with no acceleration limit
    has no bounded tick and no joint at its velocity limit."""
    robot, model, q0 = talos
    feet = tuple(f.sole_frame for f in robot.feet)
    locked = tuple(n for n in model.names[2:] if n.startswith(LOCKED))
    arms = np.array([n in robot.arms for n in model.names[2:]])
    a_max = 20.0
    vmax = model.velocityLimit[6:]
    for scenario, acc in (
        (parse_scenario(HEELTOE, "heeltoe-test"), np.where(arms, a_max, np.inf)),
        (load_scenario(ROOT / "scenarios" / "talos_short.toml"), None),
    ):
        pl = make_plan(scenario)
        ik = WholeBodyIk(model, feet, robot.base_link, q0, 1e-3, locked=locked, acc_limit=acc)
        ik.reset(q0)
        ik.converge(pl.sample(0.0), 300)
        v_prev, flagged, at_velocity_limit = ik.v[6:].copy(), 0, 0
        for k in range(1, int(pl.duration / 1e-3) + 1):
            _, v, _ = ik.step(pl.sample(k * 1e-3))
            change = np.abs(v[6:] - v_prev)[arms]
            at_velocity_limit += int(np.any(np.abs(v[6:]) >= vmax * (1.0 - 1e-9)))
            if ik.bounded:
                flagged += 1
                assert change.max() >= a_max * 1e-3 * (1.0 - 1e-6), k
            v_prev = v[6:].copy()
        if acc is None:
            assert flagged == 0 and at_velocity_limit == 0
        else:
            assert flagged > 0


def test_move_takes_the_configuration_with_a_moved_reference(talos):
    """A reference moved rigidly (turned by 0.12 rad about a point and translated), and the
    IK moved by the same: the joint targets and the velocity (the base's in its own frame)
    are those of the unmoved IK on the unmoved reference."""
    from dataclasses import replace

    from planner.footsteps import GroundMotion, rot_z

    robot, model, q0 = talos
    pl = make_plan(load_scenario(ROOT / "scenarios" / "talos_short.toml"))
    feet = tuple(f.sole_frame for f in robot.feet)
    a = WholeBodyIk(model, feet, robot.base_link, q0, 1e-3)
    a.reset(q0)
    a.converge(pl.sample(0.0), 300)
    for k in range(1, 1200):
        a.step(pl.sample(k * 1e-3))
    b = a.fresh()
    b.reset(a.q)
    b.v[:], b.v_prev[:] = a.v, a.v_prev
    motion = GroundMotion(np.array([0.031, -0.017, 0.0]), 0.12, np.array([0.4, 0.1, 0.0]))
    b.move(motion)
    np.testing.assert_allclose(b.q[:3], motion.point(a.q[:3]))
    turn = rot_z(0.12)
    for k in range(1200, 1300):
        s = pl.sample(k * 1e-3)
        moved = replace(
            s,
            com=motion.point(s.com),
            com_vel=motion.vector(s.com_vel),
            foot_r_pos=motion.point(s.foot_r_pos),
            foot_l_pos=motion.point(s.foot_l_pos),
            foot_r_rot=turn @ s.foot_r_rot,
            foot_l_rot=turn @ s.foot_l_rot,
            foot_r_vel=motion.vector(s.foot_r_vel),
            foot_l_vel=motion.vector(s.foot_l_vel),
            foot_r_angvel=motion.vector(s.foot_r_angvel),
            foot_l_angvel=motion.vector(s.foot_l_angvel),
        )
        qa, va, _ = a.step(s)
        qb, vb, _ = b.step(moved)
        np.testing.assert_allclose(qb[7:], qa[7:], atol=1e-9)
        np.testing.assert_allclose(vb, va, atol=1e-7)


def test_a_stiffer_posture_moves_a_group_less_and_the_others_meet_the_com(talos):
    """The CoM target moved 1 mm sideways: with the arms' posture weight 100 times the
    default, one solve moves the arms' joints less than a tenth as fast, the CoM velocity
    (J_com v, Pinocchio) still meets its row's target, and a per-joint weight equal to
    ``w_posture`` everywhere gives the default's velocity exactly."""
    from dataclasses import replace

    from control.controller import ControllerParams
    from control.ik import IkParams
    from control.joints import joint_setup

    robot, model, q0 = talos
    pl = make_plan(load_scenario(ROOT / "scenarios" / "talos_short.toml"))
    feet = tuple(f.sole_frame for f in robot.feet)
    p = IkParams()
    setup = joint_setup(
        model, robot, ControllerParams(ik=replace(p, posture_weights=(("arms", 1.0),)))
    )
    arms = np.array([robot.joint_group(n) == "arms" for n in setup.names])
    np.testing.assert_array_equal(setup.posture_weight, np.where(arms, 1.0, p.w_posture))
    s0 = pl.sample(0.0)
    s = replace(s0, com=s0.com + np.array([0.0, 0.001, 0.0]))
    velocities = {}
    for key, weight in (
        ("default", None),
        ("uniform", np.full(model.nv - 6, p.w_posture)),
        ("stiff arms", setup.posture_weight),
    ):
        ik = WholeBodyIk(model, feet, robot.base_link, q0, 1e-3, posture_weight=weight)
        ik.reset(q0)
        ik.converge(s0, 300)
        v = ik.solve_velocity(s)
        data = model.createData()
        com = pin.centerOfMass(model, data, ik.q, False)
        j_com = pin.jacobianCenterOfMass(model, data, ik.q, False)
        target = s.com_vel + p.k_com * (s.com - com)
        np.testing.assert_allclose(j_com @ v, target, atol=0.02 * np.linalg.norm(target))
        velocities[key] = v
    np.testing.assert_array_equal(velocities["uniform"], velocities["default"])
    iv = np.flatnonzero(arms) + 6
    free, stiff = (np.linalg.norm(velocities[k][iv]) for k in ("default", "stiff arms"))
    assert free > 0.0 and stiff < 0.1 * free
    with pytest.raises(ValueError, match="posture_weight"):
        WholeBodyIk(model, feet, robot.base_link, q0, 1e-3, posture_weight=-np.ones(model.nv - 6))


def test_a_free_base_yaw_turns_the_pelvis_towards_a_long_step(talos):
    """The right sole's target 0.8 m ahead of the left, the CoM midway at the plan's
    height: the converged IK meets both (Pinocchio forward kinematics and CoM) by lowering
    the pelvis and lifting the arms to hold the CoM up. With the base's yaw row weighted 0.01
    instead of ``w_base``, it turns the pelvis so that the right hip leads (positive yaw,
    from the base quaternion), and the pelvis stays higher, both knees more bent and the
    arms nearer their posture than with the default, whose pelvis stays square."""
    from dataclasses import replace

    from control.ik import IkParams
    from control.kernels import rotation_yaw

    robot, model, q0 = talos
    pl = make_plan(load_scenario(ROOT / "scenarios" / "talos_short.toml"))
    feet = tuple(f.sole_frame for f in robot.feet)
    s0 = pl.sample(0.0)
    target = s0.foot_l_pos + np.array([0.8, s0.foot_r_pos[1] - s0.foot_l_pos[1], 0.0])
    com = 0.5 * (target + s0.foot_l_pos)
    com[2] = s0.com[2]
    s = replace(s0, foot_r_pos=target, com=com)
    knees = [
        model.joints[model.getJointId(f"leg_{side}_4_joint")].idx_q for side in ("right", "left")
    ]
    arms = [
        model.joints[j].idx_q for j in range(2, model.njoints) if model.names[j].startswith("arm_")
    ]
    out = {}
    for w_yaw in (IkParams().w_base_yaw, 0.01):
        ik = WholeBodyIk(model, feet, robot.base_link, q0, 1e-3, IkParams(w_base_yaw=w_yaw))
        ik.reset(q0)
        ik.converge(s0, 300)
        ik.converge(s, 3000)
        q = ik.q
        data = model.createData()
        pin.framesForwardKinematics(model, data, q)
        assert np.linalg.norm(data.oMf[model.getFrameId(feet[0])].translation - target) < 1e-3
        assert np.linalg.norm(pin.centerOfMass(model, data, q) - com) < 1e-3
        out[w_yaw] = (
            np.degrees(rotation_yaw(pin.XYZQUATToSE3(q[:7]).rotation)),
            q[2],
            q[knees],
            np.linalg.norm(q[arms] - q0[arms]),
        )
    (yaw_sq, z_sq, knees_sq, arms_sq), (yaw, z, knees_free, arms_free) = out[10.0], out[0.01]
    assert abs(yaw_sq) < 1.0 and yaw > 5.0
    assert z > z_sq + 0.005 and np.all(knees_free > knees_sq + np.radians(0.5))
    assert arms_free < 0.95 * arms_sq

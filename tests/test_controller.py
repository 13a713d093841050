"""The controller in the MuJoCo loop: one-period torque delay, motor limits, wrench and balance
laws checked against independent computations."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

import models
from control.balance import BalanceParams, balance_moment
from control.pd import DelayedDrive
from control.wrench import cop_in_sole, desired_wrench, plan_force
from planner.plan import plan as make_plan
from planner.scenario import load_scenario
from sim.contact import cop_on_plane
from sim.runner import RunOptions, Simulation

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sim():
    sc = load_scenario(ROOT / "scenarios" / "talos_short.toml")
    return Simulation(make_plan(sc), models.get_robot("talos"), sc.sole, RunOptions())


def test_delayed_drive_returns_previous_command():
    d = DelayedDrive(2, initial=np.array([1.0, 2.0]))
    np.testing.assert_array_equal(d.push(np.array([3.0, 4.0])), [1.0, 2.0])
    np.testing.assert_array_equal(d.push(np.array([5.0, 6.0])), [3.0, 4.0])
    np.testing.assert_array_equal(d.pending, [5.0, 6.0])


def test_applied_torque_is_previous_output_within_limits(sim):
    """Through 1.5 s of walking (lift-off included): what MuJoCo applies at step k+1 is what
    the controller computed at step k, and never exceeds the actuators' ctrlrange."""
    m, d = sim.mj_model, sim.mj_data
    lim = np.array([m.actuator_ctrlrange[a, 1] for a in sim.jmap.ctrl_index])
    prev = None
    saturated = 0
    for _ in range(1500):
        sim.step()
        applied = sim.jmap.ctrl_to_tau(d.ctrl)
        # MuJoCo's own actuator force (motor, gear 1) is the torque that acted on the joints
        force = d.actuator_force[sim.jmap.ctrl_index]
        np.testing.assert_allclose(force, applied, rtol=0, atol=1e-9)
        if prev is not None:
            np.testing.assert_array_equal(applied, prev)
        out = sim.last_output.tau
        assert np.all(np.abs(out) <= lim + 1e-12)
        assert np.all(np.abs(applied) <= lim + 1e-12)
        saturated += int(np.any(np.abs(out) >= lim - 1e-9))
        prev = out.copy()
    assert not sim.fell


def test_balance_moment_opposes_base_rate():
    p = BalanceParams(k_roll=10.0, k_pitch=20.0, k_yaw=0.0)
    # base yawed by 90 deg: a body-x rate is a world-y rate
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    n = balance_moment(p, R, np.array([0.5, 0.0, 0.0]))
    np.testing.assert_allclose(n, [0.0, -10.0, 0.0], atol=1e-12)


def test_desired_wrenches_sum_and_centres_of_pressure():
    """Per-foot wrenches: forces add up to the LIPM force through the CoM, each foot's CoP
    (recovered by sim.contact.cop_on_plane) is its reference ZMP."""
    mass = 90.0
    com = np.array([0.05, 0.02, 0.88])
    zmp = np.array([0.03, -0.01, 0.0])
    # a LIPM reference through this state (eq. (1) with the vertical acceleration 0.3)
    acc_ref = (9.81 + 0.3) / com[2] * (com - zmp)
    acc_ref[2] = 0.3
    f_tot = plan_force(mass, com, com, acc_ref, 0.0, np.zeros(3), 0.3)
    # the force points from the ZMP to the CoM: no moment about the CoM
    np.testing.assert_allclose(np.cross(zmp - com, f_tot), 0.0, atol=1e-9)
    assert f_tot[2] == pytest.approx(mass * (9.81 + 0.3))
    # a DCM shift moves the ZMP the force points from
    shift = np.array([0.01, -0.02, 0.0])
    f_shift = plan_force(mass, com, com, acc_ref, 0.0, shift, 0.3)
    np.testing.assert_allclose(np.cross(zmp + shift - com, f_shift), 0.0, atol=1e-9)
    feet = [
        (0.3, np.array([0.0, -0.085, 0.0]), np.array([0.02, -0.09, 0.0])),
        (0.7, np.array([0.1, 0.085, 0.0]), np.array([0.12, 0.07, 0.0])),
    ]
    rot = np.eye(3)
    total = np.zeros(3)
    for w, pos, zmp_i in feet:
        wr = desired_wrench(w, f_tot, cop_in_sole(zmp_i, pos, rot), rot, np.zeros(3))
        total += wr[:3]
        cop = cop_on_plane(wr[:3], wr[3:], pos, 0.0)
        np.testing.assert_allclose(cop, zmp_i, atol=1e-12)
    np.testing.assert_allclose(total, f_tot, atol=1e-9)


def test_imu_state_matches_simulator(sim):
    """Base orientation and rate from the torso IMU (through the encoders) equal MuJoCo's
    free-joint state. (``mj_step`` evaluates the sensors before integrating, so in the loop
    the IMU reading is one step older than the encoders; ``mj_forward`` aligns them here.)"""
    d = sim.mj_data
    mujoco.mj_forward(sim.mj_model, d)
    q, v, gyro = sim.measure_state()
    quat_mj = d.qpos[3:7]
    quat_est = np.array([q[6], q[3], q[4], q[5]])
    assert min(np.abs(quat_mj - quat_est).max(), np.abs(quat_mj + quat_est).max()) < 1e-6
    np.testing.assert_allclose(gyro, d.qvel[3:6], atol=1e-6)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat_mj)
    np.testing.assert_allclose(R.reshape(3, 3) @ v[:3], d.qvel[:3], atol=1e-9)


@pytest.mark.parametrize("name", models.list_robots())
def test_every_joint_gets_its_groups_gains(name):
    """A controller built for each robot in models/: every actuated joint's PD gains are those
    of its gain group in the robot's description (the ankles their own), its IK acceleration
    limit that of its joint group, the robot's locked joints held; and the description gives
    gains to every group it has."""
    from control.controller import SoleRegion, WholeBodyController

    robot = models.get_robot(name)
    model = models.build_pinocchio(robot)
    q0 = models.reference_configuration(robot, model)
    ctrl = WholeBodyController(
        model, robot, q0, SoleRegion(-0.04, 0.04, 0.03), model.effortLimit[6:].copy()
    )
    assert set(robot.gain_groups) <= set(robot.pd_gains)
    names = list(model.names[2:])
    assert sorted(names) == sorted(robot.actuated_joints)
    ankles = {j for f in robot.feet for j in f.ankle_joints}
    assert len(ankles) == 4 and ankles <= set(robot.legs)
    for i, joint in enumerate(names):
        group = "ankles" if joint in ankles else robot.joint_group(joint)
        g = robot.pd_gains[group]
        assert (ctrl.gains.kp[i], ctrl.gains.kd[i]) == (g.kp, g.kd), joint
        acc = robot.acc_limits.get(robot.joint_group(joint), np.inf)
        assert ctrl.ik._acc_j[i] == acc, joint
    locked_v = {model.joints[model.getJointId(j)].idx_v for j in robot.ik_locked}
    assert set(ctrl.ik.locked.tolist()) == locked_v
    assert np.all(ctrl.ik.v_max[sorted(locked_v)] == 0.0)


def test_scenario_gains_replace_the_robots_for_one_group():
    from dataclasses import replace

    from control.controller import ControllerParams, SoleRegion, WholeBodyController
    from planner.errors import HeeltoeError

    robot = models.get_robot("talos")
    model = models.build_pinocchio(robot)
    q0 = models.reference_configuration(robot, model)
    lim = model.effortLimit[6:].copy()
    cp = replace(ControllerParams(), pd_gains=(("arms", 99.0, 1.5),))
    ctrl = WholeBodyController(model, robot, q0, SoleRegion(-0.04, 0.04, 0.03), lim, params=cp)
    for i, joint in enumerate(model.names[2:]):
        g = robot.pd_gains[robot.gain_group(joint)]
        want = (99.0, 1.5) if joint in robot.arms else (g.kp, g.kd)
        assert (ctrl.gains.kp[i], ctrl.gains.kd[i]) == want, joint
    bad = replace(ControllerParams(), pd_gains=(("hands", 1.0, 1.0),))
    with pytest.raises(HeeltoeError, match="controller.pd_gains.hands: .*allowed: ankles, arms"):
        WholeBodyController(model, robot, q0, SoleRegion(-0.04, 0.04, 0.03), lim, params=bad)

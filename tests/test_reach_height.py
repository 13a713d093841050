"""The CoM lowered where the plan takes a leg beyond its reach (control.reach_height).

Checked on the planner's plans alone (no simulation) against the legs' reach computed as
``heeltoe torques`` computes it (control.leg_reach.plan_reach, itself checked against the
robot's kinematics in tests/test_leg_reach.py): the lowered plan is within every leg's length
less the margin wherever the drop is not clipped, the drop is smooth (its acceleration
changes by little from tick to tick) and zero where the walk stands, and the dynamics filter
keeps it while it corrects the CoM horizontally.
"""

from __future__ import annotations

import numpy as np
import pytest

import models
import scenarios
from control.controller import ControllerParams
from control.dynamics_filter import DynamicsFilterParams, filter_plan
from control.ik import WholeBodyIk
from control.joints import robot_ik
from control.leg_reach import plan_reach
from control.reach_height import ReachHeightParams, reach_height_offset
from planner.plan import plan as make_plan
from planner.scenario import load_scenario

DT = 1e-3


@pytest.fixture(scope="module")
def talos():
    robot = models.get_robot("talos")
    model = models.build_pinocchio(robot)
    return robot, model, models.reference_configuration(robot, model)


@pytest.fixture(scope="module")
def heeltoe_plan():
    return make_plan(load_scenario(str(scenarios.path("talos_heeltoe"))))


def _reach(talos, plan):
    robot, model, q_ref = talos
    t = np.arange(int(round(plan.duration / DT)) + 1) * DT
    return plan_reach(model, q_ref, robot.feet, t, plan.evaluate(t))


def _lowered(talos, plan, params):
    robot, model, q_ref = talos
    offset = reach_height_offset(model, q_ref, robot.feet, plan, DT, params)
    assert offset is not None
    return plan.with_com_offset(offset), -offset.pos[:, 2]


def test_the_lowered_plan_is_within_reach_less_the_margin(talos, heeltoe_plan):
    before = _reach(talos, heeltoe_plan)
    assert max(r.swing_max_m for r in before) > 0.04  # talos_heeltoe: 54 mm beyond, in swing
    params = ReachHeightParams(max_drop_m=0.2, margin_m=0.02, smooth_s=0.3)
    lowered, drop = _lowered(talos, heeltoe_plan, params)
    for r in _reach(talos, lowered):
        assert r.swing_max_m <= -params.margin_m + 1e-6
        assert r.contact_max_m <= -params.margin_m + 1e-6
    assert 0.05 < drop.max() < params.max_drop_m  # not clipped
    assert np.all(drop >= 0.0)
    # the walk starts and ends standing within reach: no drop there
    assert drop[0] == 0.0 and drop[-1] == 0.0
    # only the CoM's height changes
    t = np.linspace(0.0, heeltoe_plan.duration, 500)
    a, b = heeltoe_plan.evaluate(t), lowered.evaluate(t)
    assert np.allclose(a["com"][:, :2], b["com"][:, :2], atol=1e-12)
    assert np.allclose(a["com"][:, 2] - b["com"][:, 2], np.interp(t, np.arange(len(drop)) * DT,
                       drop), atol=1e-9)  # fmt: skip
    for key in ("zmp", "zmp_r", "zmp_l", "foot_r_pos", "foot_l_pos", "w_r"):
        assert np.array_equal(a[key], b[key]), key


def test_the_drop_is_smooth_and_clipped(talos, heeltoe_plan):
    params = ReachHeightParams(max_drop_m=0.03, margin_m=0.02, smooth_s=0.5)
    lowered, drop = _lowered(talos, heeltoe_plan, params)
    assert drop.max() == pytest.approx(params.max_drop_m, abs=1e-9)
    t = np.arange(len(drop)) * DT
    s = lowered.evaluate(t)
    acc = s["com_acc"][:, 2]
    # three box filters of 0.5 s: the acceleration stays near max_drop / smooth_s^2 and
    # changes by a small fraction of it per tick (no steps)
    scale = params.max_drop_m / params.smooth_s**2
    assert np.abs(acc).max() < 4.0 * scale
    assert np.abs(np.diff(acc)).max() < 0.05 * scale
    # velocity and acceleration are those of the position (central differences, inside)
    z = s["com"][:, 2]
    assert np.allclose(np.gradient(z, DT)[1:-1], s["com_vel"][1:-1, 2], atol=1e-9)


def test_off_or_within_reach_leaves_the_plan_alone(talos, heeltoe_plan):
    robot, model, q_ref = talos
    assert reach_height_offset(model, q_ref, robot.feet, heeltoe_plan, DT,
                               ReachHeightParams()) is None  # fmt: skip
    flat = make_plan(load_scenario(str(scenarios.path("talos_flat"))))
    assert max(r.swing_max_m for r in _reach(talos, flat)) < -0.02
    assert reach_height_offset(model, q_ref, robot.feet, flat, DT,
                               ReachHeightParams(max_drop_m=0.08)) is None  # fmt: skip


def test_the_dynamics_filter_keeps_the_drop(talos):
    robot, model, q_ref = talos
    short = make_plan(load_scenario(str(scenarios.path("talos_short"))))
    # a margin beyond the standing knee's bend: the CoM is lowered throughout
    params = ReachHeightParams(max_drop_m=0.03, margin_m=0.15, smooth_s=0.2)
    lowered, drop = _lowered(talos, short, params)
    assert drop.min() > 0.0

    def make_ik() -> WholeBodyIk:
        return robot_ik(model, robot, q_ref, DT, ControllerParams())

    filtered, rms = filter_plan(lowered, make_ik, DynamicsFilterParams(iterations=1), DT)
    t = np.linspace(0.0, short.duration, 300)
    a, b = lowered.evaluate(t), filtered.evaluate(t)
    assert np.allclose(a["com"][:, 2], b["com"][:, 2], atol=1e-12)  # the height kept
    assert np.abs(a["com"][:, :2] - b["com"][:, :2]).max() > 1e-4  # corrected horizontally
    assert len(rms) == 2

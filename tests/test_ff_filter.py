"""The feed-forward low-pass: its step response against the first-order system's closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.controller import AccelerationParams, ControllerParams
from control.ff_filter import FeedForwardFilter
from control.joints import joint_setup
from models import build_pinocchio, get_robot

DT = 1e-3


def test_a_step_follows_the_backward_euler_first_order_response() -> None:
    """Joints 0 and 2 filtered (tau 10 and 40 ms), joint 1 not, the base never: after a unit
    step at the second call each filtered joint is at 1 - (tau / (tau + dt))^n after n ticks,
    within 0.02 of 1 - exp(-t / tau); the others pass at once."""
    tau = np.array([0.01, 0.0, 0.04])
    f = FeedForwardFilter(tau, DT)
    assert f.active
    np.testing.assert_array_equal(f(np.zeros(9)), np.zeros(9))  # the first call starts there
    step = np.ones(9)
    for n in range(1, 101):
        out = f(step)
        np.testing.assert_array_equal(out[[0, 1, 2, 3, 4, 5, 7]], 1.0)
        for j in (0, 2):
            exact = 1.0 - (tau[j] / (tau[j] + DT)) ** n
            assert out[6 + j] == pytest.approx(exact, rel=1e-12)
            assert out[6 + j] == pytest.approx(1.0 - math.exp(-n * DT / tau[j]), abs=0.02)
    assert step.tolist() == [1.0] * 9  # the input is not written


def test_the_first_call_and_a_reset_pass_the_input() -> None:
    f = FeedForwardFilter(np.array([0.02]), DT)
    a = np.array([0.0] * 6 + [5.0])
    assert f(a)[6] == 5.0
    assert f(np.zeros(7))[6] == pytest.approx(5.0 * 0.02 / 0.021)
    f.reset()
    assert f(np.zeros(7))[6] == 0.0


def test_none_listed_is_the_identity_and_bad_constants_are_refused() -> None:
    f = FeedForwardFilter(np.zeros(3), DT)
    assert not f.active
    a = np.arange(9.0)
    np.testing.assert_array_equal(f(a), a)
    for bad in (np.array([-0.01]), np.array([np.inf]), np.zeros((2, 2))):
        with pytest.raises(ValueError, match="tau"):
            FeedForwardFilter(bad, DT)


def test_the_groups_reach_their_joints() -> None:
    """``ff_filter_s = { arms = 0.01 }`` filters exactly Talos's arm joints."""
    robot = get_robot("talos")
    pm = build_pinocchio(robot)
    params = ControllerParams(accel=AccelerationParams(ff_filter_s=(("arms", 0.01),)))
    setup = joint_setup(pm, robot, params)
    arms = np.array([robot.joint_group(n) == "arms" for n in setup.names])
    assert arms.sum() >= 14
    np.testing.assert_array_equal(setup.ff_filter_s, np.where(arms, 0.01, 0.0))
    assert not joint_setup(pm, robot, ControllerParams()).ff_filter_s.any()

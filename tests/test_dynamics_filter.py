"""control.dynamics_filter: the multibody ZMP against Pinocchio's RNEA, the LIPM offset against
a finite-difference boundary-value solve, and the filter against the whole-body ZMP it is
meant to fix (measured by RNEA on the IK's replay, not by the filter's own formula)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import solve_banded
from scipy.ndimage import uniform_filter1d

import models
from control.controller import ControllerParams
from control.dynamics_filter import (
    DynamicsFilterParams,
    filter_plan,
    lipm_offset,
    multibody_zmp,
    replay,
)
from control.joints import robot_ik
from planner.plan import ComOffset
from planner.plan import plan as make_plan
from planner.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def talos():
    robot = models.get_robot("talos")
    return robot, models.build_pinocchio(robot)


def rnea_zmp(model, data, q, v, a) -> np.ndarray:
    """(2,) ZMP on z = 0 of the external wrench that RNEA says the base must receive."""
    tau = pin.rnea(model, data, q, v, a)
    pin.forwardKinematics(model, data, q)  # rnea works in local frames: base placement
    w = data.oMi[1].act(pin.Force(tau[:6]))  # world axes, about the world origin
    f, n = w.linear, w.angular
    return np.array([-n[1] / f[2], n[0] / f[2]])


def test_multibody_zmp_matches_rnea(talos):
    """The centroidal formula (CoM acceleration and angular momentum rate from Pinocchio's
    centroidal dynamics) gives the ZMP of the total wrench of the recursive Newton-Euler
    algorithm, for random states and accelerations."""
    robot, model = talos
    data = model.createData()
    mass = pin.computeTotalMass(model)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = pin.randomConfiguration(model)
        q[:3] = rng.uniform(-0.5, 0.5, 3) + (0.0, 0.0, 1.0)
        v = rng.normal(0.0, 0.5, model.nv)
        a = rng.normal(0.0, 1.0, model.nv)
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, a)
        com_acc = data.dhg.linear / mass
        p = multibody_zmp(data.com[0], com_acc, data.dhg.angular.copy(), mass)
        np.testing.assert_allclose(p, rnea_zmp(model, data, q, v, a), atol=1e-9)


def test_multibody_zmp_of_a_point_mass_is_the_lipm_zmp():
    """No angular momentum: p = c - c_z c''_xy / (c''_z + g), eq. (1) rearranged."""
    c = np.array([0.1, -0.05, 0.9])
    acc = np.array([0.8, -0.3, 0.0])
    p = multibody_zmp(c, acc, np.zeros(3), 50.0)
    np.testing.assert_allclose(p, c[:2] - 0.9 / 9.81 * acc[:2], atol=1e-12)


def test_lipm_offset_solves_the_boundary_value_problem():
    """x - x'' / omega^2 = e: the convolution against a finite-difference solve with x = 0
    far outside the support of e (tridiagonal system), and the ODE residual itself."""
    dt, omega = 1e-3, 3.4
    t = np.arange(-8.0, 12.0, dt)
    e = np.stack(
        (0.05 * np.exp(-(((t - 1.0) / 0.3) ** 2)), 0.02 * np.sin(9.0 * t) * (np.abs(t - 2) < 1)),
        axis=1,
    )
    x = lipm_offset(e, omega, dt)
    n = len(t)
    k = 1.0 / (omega * dt) ** 2
    ab = np.zeros((3, n))
    ab[0, 1:] = -k
    ab[1, :] = 1.0 + 2.0 * k
    ab[2, :-1] = -k
    x_fd = solve_banded((1, 1), ab, e)
    scale = np.abs(x_fd).max(axis=0)
    assert np.all(np.abs(x - x_fd).max(axis=0) < 2e-3 * scale)
    xdd = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / dt**2
    residual = x[1:-1] - xdd / omega**2 - e[1:-1]
    assert np.abs(residual).max() < 2e-3 * np.abs(e).max()
    # a constant right-hand side gives the constant itself, far from the ends
    np.testing.assert_allclose(lipm_offset(np.ones((20000, 1)), omega, dt)[10000], 1.0, rtol=1e-9)


def test_com_offset_is_added_to_the_plan_only():
    """Plan.with_com_offset: CoM terms shifted (interpolated between grid points, on and off
    the sampling grid and in to_arrays), everything else untouched."""
    pl = make_plan(load_scenario(ROOT / "scenarios" / "talos_short.toml"))
    dt = 2e-3
    n = int(np.ceil(pl.duration / dt)) + 1  # the grid covers the plan
    tt = np.arange(n) * dt
    pos = np.stack((0.01 * np.sin(tt), 0.02 * np.cos(tt), np.zeros(n)), axis=1)
    vel, acc = 2.0 * pos, 3.0 * pos
    shifted = pl.with_com_offset(ComOffset(dt, pos, vel, acc))
    for t in (0.0, 0.5, 1.2345, pl.duration):
        a, b = pl.sample(t), shifted.sample(t)
        expect = 0.01 * np.sin(t), 0.02 * np.cos(t)
        np.testing.assert_allclose((b.com - a.com)[:2], expect, atol=1e-6)
        np.testing.assert_allclose((b.com_vel - a.com_vel)[:2], 2 * np.array(expect), atol=2e-6)
        np.testing.assert_allclose((b.com_acc - a.com_acc)[:2], 3 * np.array(expect), atol=3e-6)
        assert b.com[2] == a.com[2]
        for name in ("zmp", "zmp_r", "zmp_l", "foot_r_pos", "foot_l_pos", "foot_r_rot"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert (a.w_r, a.pitch_r, a.contact_l) == (b.w_r, b.pitch_r, b.contact_l)
    arr_a, arr_b = pl.to_arrays(), shifted.to_arrays()
    np.testing.assert_allclose(
        arr_b["com"][:, 0] - arr_a["com"][:, 0], 0.01 * np.sin(arr_a["t"]), atol=1e-6
    )
    np.testing.assert_array_equal(arr_a["zmp"], arr_b["zmp"])
    # turned (a replan re-anchored on a turned foot): each offset turned about z
    turned = ComOffset(dt, pos, vel, acc, yaw_rad=0.3)
    c, s = np.cos(0.3), np.sin(0.3)
    for got, v in zip(turned.at(tt[:50]), (pos, vel, acc), strict=True):
        np.testing.assert_allclose(got[:, 0], c * v[:50, 0] - s * v[:50, 1], atol=1e-15)
        np.testing.assert_allclose(got[:, 1], s * v[:50, 0] + c * v[:50, 1], atol=1e-15)
        np.testing.assert_array_equal(got[:, 2], v[:50, 2])


def test_filter_brings_the_whole_body_zmp_to_the_plan(talos):
    """On the heel-to-toe short walk, the ZMP of the IK's whole-body motion (measured with
    RNEA on the replayed q, v and the accelerations of v, not with the filter's formula)
    moves towards the plan's ZMP after filtering; the ZMPs, weights and feet stay planned."""
    robot, model = talos
    sc = load_scenario(ROOT / "scenarios" / "talos_short_heeltoe.toml")
    pl = make_plan(sc)
    q0 = models.reference_configuration(robot, model)
    cp = ControllerParams()

    def make_ik():
        return robot_ik(model, robot, q0, 1e-3, cp)

    filtered, rms = filter_plan(pl, make_ik, DynamicsFilterParams(iterations=3))
    assert rms[-1] < 0.5 * rms[0]

    data = model.createData()

    def rnea_error(p) -> float:
        res = replay(make_ik(), p, 1e-3)
        a = np.gradient(res.v, 1e-3, axis=0)
        ks = np.arange(5, len(res.t) - 5)
        err = np.array(
            [rnea_zmp(model, data, res.q[k], res.v[k], a[k]) - res.zmp_ref[k, :2] for k in ks]
        )
        err = uniform_filter1d(err, 20, axis=0)
        return float(np.sqrt(np.mean(np.sum(err**2, axis=1))))

    before, after = rnea_error(pl), rnea_error(filtered)
    assert after < 0.6 * before, (before, after)
    s0, s1 = pl.sample(1.0), filtered.sample(1.0)
    np.testing.assert_array_equal(s0.zmp_r, s1.zmp_r)
    np.testing.assert_array_equal(s0.foot_l_pos, s1.foot_l_pos)
    assert s0.w_r == s1.w_r and s0.com[2] == s1.com[2]


def test_a_diverging_filter_keeps_its_best_pass(talos):
    """0.8 m steps at TALOS's CoM 0.86 m (beyond the legs' reach) make the passes diverge:
    the last replay errs more than the uncorrected plan's. The plan returned is then the pass
    of the smallest error, which a fresh replay of it confirms."""
    import re

    from planner.scenario import parse_scenario

    robot, model = talos
    text = (ROOT / "scenarios" / "talos_paper_timing.toml").read_text()
    text = re.sub(r"(?m)^step_lengths = .*$", "step_lengths = [0.5, 0.8, 0.8, 0.4, 0.0]", text)
    pl = make_plan(parse_scenario(text, "long.toml"))
    q0 = models.reference_configuration(robot, model)
    cp = ControllerParams()

    def make_ik():
        return robot_ik(model, robot, q0, 1e-3, cp)

    params = DynamicsFilterParams(iterations=3)
    filtered, rms = filter_plan(pl, make_ik, params)
    assert rms[-1] > rms[0]  # the case this test is about
    res = replay(make_ik(), filtered, 1e-3, params.ik_converge_iterations)
    width = int(round(params.smooth_s / 1e-3))
    e = uniform_filter1d(res.error, width, axis=0, mode="nearest")
    again = float(np.sqrt(np.mean(np.sum(e**2, axis=1))))
    assert again == pytest.approx(min(rms), rel=1e-9)

"""Closed-form LIPM (eqs. (1)-(10)) against a numerical integration of eq. (1)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from planner.footsteps import straight_walk
from planner.lipm import G, evaluate, time_constant, transition
from planner.phases import make_phases

H = 0.98
T = time_constant(H)


def _random_phase(rng: np.random.Generator):
    x = np.concatenate(
        [
            [0.1, -0.05, H],  # CoM at height h
            rng.normal(size=3) * [0.5, 0.3, 0.0],  # v_com, no vertical velocity
            np.append(rng.normal(size=2) * 0.2, 0.0),  # right ZMP on the ground
            np.append(rng.normal(size=2) * 0.2, 0.0),
        ]
    )
    u = np.concatenate([np.append(rng.normal(size=2), 0.0), np.append(rng.normal(size=2), 0.0)])
    w_r0, w_r1 = rng.uniform(0, 1, size=2)
    tau = rng.uniform(0.05, 1.0)
    return x, u, np.array([w_r0, 1 - w_r0]), np.array([w_r1, 1 - w_r1]), tau


def _zmp_direct(x, u, w0, w1, tau, t):
    """ZMP of eqs. (2)-(4) written directly: weighted average of the two foot ZMPs."""
    w_r = (1 - t / tau) * w0[0] + (t / tau) * w1[0]
    w_l = (1 - t / tau) * w0[1] + (t / tau) * w1[1]
    return w_r * (x[6:9] + u[0:3] * t) + w_l * (x[9:12] + u[3:6] * t)


@pytest.mark.parametrize("seed", range(5))
def test_closed_form_matches_integration(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x, u, w0, w1, tau = _random_phase(rng)
    g = np.array([0.0, 0.0, G])

    def rhs(t, y):  # eq. (1)
        return np.concatenate([y[3:], (y[:3] - _zmp_direct(x, u, w0, w1, tau, t)) / T**2 - g])

    ts = np.linspace(0.0, tau, 9)
    sol = solve_ivp(rhs, (0.0, tau), x[:6], t_eval=ts, rtol=1e-12, atol=1e-13, method="DOP853")
    s = evaluate(
        np.broadcast_to(x, (9, 12)),
        np.broadcast_to(u, (9, 6)),
        np.broadcast_to(w0, (9, 2)),
        np.broadcast_to(w1, (9, 2)),
        np.full(9, tau),
        ts,
        T,
    )
    np.testing.assert_allclose(s.com, sol.y[:3].T, atol=1e-9)
    np.testing.assert_allclose(s.com_vel, sol.y[3:].T, atol=1e-9)
    # eq. (5) quadratic ZMP equals the weighted average of eq. (3)
    direct = np.array([_zmp_direct(x, u, w0, w1, tau, t) for t in ts])
    np.testing.assert_allclose(s.zmp, direct, atol=1e-14)
    np.testing.assert_allclose(s.w_r + s.w_l, 1.0, atol=1e-15)
    np.testing.assert_allclose(
        s.zmp, s.w_r[:, None] * s.zmp_r + s.w_l[:, None] * s.zmp_l, atol=1e-14
    )
    # CoM acceleration of eq. (1) vs a finite difference of the closed-form velocity
    dt = 1e-6
    tt = np.clip(ts, dt, tau - dt)
    args = [np.broadcast_to(a, (9, *np.shape(a))) for a in (x, u, w0, w1)]
    vp = evaluate(*args, np.full(9, tau), tt + dt, T).com_vel
    vm = evaluate(*args, np.full(9, tau), tt - dt, T).com_vel
    acc = evaluate(*args, np.full(9, tau), tt, T).com_acc
    np.testing.assert_allclose(acc, (vp - vm) / (2 * dt), atol=1e-6)
    # on level ground the CoM stays at height h
    np.testing.assert_allclose(s.com[:, 2], H, atol=1e-12)


def test_transition_is_the_closed_form_at_phase_end() -> None:
    """x_{k+1} = A x_k + B u_k + c (eqs. (8)-(10)) vs integrating eq. (1) over each phase."""
    fs = straight_walk([0.3, 0.4, 0.0], 0.2, "left")
    ph = make_phases(fs, 0.5, 0.1, 0.8, 0.8)
    A, B, c = transition(ph, T)
    assert A.shape == (len(ph), 12, 12) and B.shape == (len(ph), 12, 6) and c.shape == (len(ph), 12)
    rng = np.random.default_rng(7)
    g = np.array([0.0, 0.0, G])
    for k, p in enumerate(ph):
        x, u, _, _, _ = _random_phase(rng)
        w0 = np.array([p.w_r_start, p.w_l_start])
        w1 = np.array([p.w_r_end, p.w_l_end])
        tau = p.duration

        def rhs(t, y, x=x, u=u, w0=w0, w1=w1, tau=tau):
            return np.concatenate([y[3:], (y[:3] - _zmp_direct(x, u, w0, w1, tau, t)) / T**2 - g])

        sol = solve_ivp(rhs, (0.0, tau), x[:6], rtol=1e-12, atol=1e-13, method="DOP853")
        x1 = A[k] @ x + B[k] @ u + c[k]
        np.testing.assert_allclose(x1[:6], sol.y[:, -1], atol=1e-9)
        # eq. (10): each foot's ZMP moves at its constant velocity
        np.testing.assert_allclose(x1[6:9], x[6:9] + u[0:3] * tau, atol=1e-15)
        np.testing.assert_allclose(x1[9:12], x[9:12] + u[3:6] * tau, atol=1e-15)

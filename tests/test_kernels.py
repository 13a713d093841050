"""control.kernels: the compiled arithmetic against independent numpy / Pinocchio forms."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from control.kernels import cholesky_solve, ik_velocity, log3_mul_t, matrix_quat, mean_foot_yaw


@pytest.mark.parametrize("angle", [0.0, 1e-9, 1e-6, 1e-3, 0.3, 2.0, np.pi - 0.02, np.pi - 1e-3])
def test_log3_mul_t_matches_pinocchio(angle):
    """log3_mul_t(A, B) against pinocchio.log3(A @ B.T) on random rotations whose relative
    rotation has the given angle (small, generic, and near pi, where the axis comes from
    the symmetric part)."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        A = pin.exp3(rng.normal(size=3))
        w = rng.normal(size=3)
        w *= angle / np.linalg.norm(w)
        B = pin.exp3(w) @ A  # A B^T = exp(-w)
        ref = pin.log3(A @ B.T)
        got = np.array(log3_mul_t(A, B))
        # near pi theta = acos((tr - 1) / 2) amplifies the rounding of the trace (another
        # summation order than Pinocchio's product) by 1 / sin(theta)
        np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-13 / max(np.sin(angle), 1e-3))
        np.testing.assert_allclose(got, -w, rtol=0.0, atol=1e-9)
        # layouts: a transposed (Fortran-ordered) argument gives the same numbers
        np.testing.assert_array_equal(np.array(log3_mul_t(A.T.copy().T, B)), got)


def test_matrix_quat_matches_pinocchio():
    """Random rotations, and rotations by pi about each axis (every branch: trace <= 0 with
    each diagonal entry the largest), against pinocchio.Quaternion(R) (sign-free)."""
    rng = np.random.default_rng(4)
    Rs = [pin.exp3(rng.normal(size=3) * 2.0) for _ in range(300)]
    Rs += [pin.exp3(np.pi * e + 1e-3 * rng.normal(size=3)) for e in np.eye(3)]
    for R in Rs:
        got = np.array(matrix_quat(R))
        ref = pin.Quaternion(R).coeffs()  # x y z w
        assert min(np.abs(got - ref).max(), np.abs(got + ref).max()) < 1e-12
        assert abs(np.linalg.norm(got) - 1.0) < 1e-15
        np.testing.assert_allclose(pin.Quaternion(got).matrix(), R, atol=1e-12)


def test_cholesky_solve():
    rng = np.random.default_rng(3)
    X = rng.normal(size=(21, 38))
    H = X.T @ X + 1e-3 * np.eye(38)
    g = rng.normal(size=38)
    x = np.empty(38)
    assert cholesky_solve(H.copy(), g, x)
    np.testing.assert_allclose(x, np.linalg.solve(H, g), rtol=1e-9, atol=1e-9)
    indefinite = H.copy()
    indefinite[5, 5] = -1.0
    assert not cholesky_solve(indefinite, g, x)


def _rot(rng):
    return pin.exp3(rng.normal(size=3) * 0.3)


def _problem(rng, nj=4, acc=np.inf, v_max=50.0, q=None, v_prev=None, dt=1e-3, gain=0.5):
    """Arguments of ik_velocity for a random robot with nv = 6 + nj, and the pieces the
    independent reference needs."""
    nv = 6 + nj
    P = dict(
        A6=rng.normal(size=(6, nv)),
        inv_mass=1.0 / 30.0,
        Jr=rng.normal(size=(6, nv)),
        Jl=rng.normal(size=(6, nv)),
        Jb=rng.normal(size=(6, nv)),
        com_vel_ref=rng.normal(size=3) * 0.1,
        com_ref=rng.normal(size=3),
        com=rng.normal(size=3),
        pr_ref=rng.normal(size=3),
        Rr_ref=_rot(rng),
        vr_ref=rng.normal(size=3) * 0.1,
        wr_ref=rng.normal(size=3) * 0.1,
        pr=rng.normal(size=3),
        Rr=_rot(rng),
        pl_ref=rng.normal(size=3),
        Rl_ref=_rot(rng),
        vl_ref=rng.normal(size=3) * 0.1,
        wl_ref=rng.normal(size=3) * 0.1,
        pl=rng.normal(size=3),
        Rl=_rot(rng),
        Rb=_rot(rng),
    )
    k = np.array((200.0, 150.0, 20.0))
    w = np.concatenate(([1e4] * 3, [1e4] * 12, [10.0] * 3, [0.0, 0.0, 0.05]))
    sqrt_w = np.sqrt(w)
    w_post, k_post, w_damp = 1e-2, 2.0, 1e-6
    h_diag = np.full(nv, w_damp)
    h_diag[6:] += w_post
    q_j = rng.uniform(-0.5, 0.5, nj) if q is None else np.asarray(q, float)
    q_post = rng.uniform(-0.5, 0.5, nj)
    q_up, q_lo = np.full(nj, 1.0), np.full(nj, -1.0)
    tg = np.empty((3, nj))
    tg[0] = w_post * k_post
    tg[1:] = gain / dt
    args = (
        *P.values(),
        k,
        sqrt_w,
        np.ones(nv),
        h_diag,
        q_j,
        np.zeros(nj) if v_prev is None else np.asarray(v_prev, float),
        np.stack((q_post, q_up, q_lo)),
        tg,
        np.full(nj, v_max),
        np.full(nj, acc),
        dt,
        np.empty((21, nv)),
        np.empty((nv, nv)),
        np.empty(nv),
        np.empty((2, nv)),
        np.empty(nv),
    )
    ref = dict(P, k=k, w=w, w_post=w_post, k_post=k_post, w_damp=w_damp, q_post=q_post)
    return args, ref


def _dense_reference(a, r):
    """The IK's least squares (control.ik docstring) stacked and solved by lstsq."""
    nv = a[0].shape[1]
    nj = nv - 6
    k_com, k_foot, k_base = r["k"]
    yaw = mean_foot_yaw(r["Rr_ref"], r["Rl_ref"])
    R_base_ref = pin.exp3(np.array([0.0, 0.0, yaw]))
    J = np.vstack((r["A6"][:3] * r["inv_mass"], r["Jr"], r["Jl"], r["Jb"][3:], r["A6"][3:]))
    b = np.concatenate(
        (
            r["com_vel_ref"] + k_com * (r["com_ref"] - r["com"]),
            r["vr_ref"] + k_foot * (r["pr_ref"] - r["pr"]),
            r["wr_ref"] + k_foot * pin.log3(r["Rr_ref"] @ r["Rr"].T),
            r["vl_ref"] + k_foot * (r["pl_ref"] - r["pl"]),
            r["wl_ref"] + k_foot * pin.log3(r["Rl_ref"] @ r["Rl"].T),
            k_base * pin.log3(R_base_ref @ r["Rb"].T),
            np.zeros(3),
        )
    )
    sw = np.sqrt(r["w"])[:, None]
    S = np.zeros((nj, nv))
    S[:, 6:] = np.eye(nj)
    q_j = a[25]
    A = np.vstack((sw * J, np.sqrt(r["w_post"]) * S, np.sqrt(r["w_damp"]) * np.eye(nv)))
    rhs = np.concatenate(
        (
            sw[:, 0] * b,
            np.sqrt(r["w_post"]) * r["k_post"] * (r["q_post"] - q_j),
            np.zeros(nv),
        )
    )
    return np.linalg.lstsq(A, rhs, rcond=None)[0]


def test_ik_velocity_is_the_weighted_least_squares_solution():
    rng = np.random.default_rng(11)
    for _ in range(20):
        args, ref = _problem(rng, v_max=1e6)
        violation = ik_velocity(*args)
        v = args[-1]
        expect = _dense_reference(args, ref)
        np.testing.assert_allclose(v, expect, rtol=1e-7, atol=1e-9 * np.abs(expect).max())
        assert violation < 0.0  # nothing clipped


def test_ik_velocity_clips_to_velocity_and_position_bounds():
    rng = np.random.default_rng(5)
    for _ in range(20):
        args, ref = _problem(rng, v_max=0.05, q=[0.9999, -0.9999, 0.0, 0.3])
        violation = ik_velocity(*args)
        v, bounds = args[-1], args[-2]
        free = _dense_reference(args, ref)
        # joint bounds: velocity limit, or half the distance to a position limit per 1 ms
        ub = np.minimum(0.05, 0.5 * (1.0 - args[25]) / 1e-3)
        lb = np.maximum(-0.05, 0.5 * (-1.0 - args[25]) / 1e-3)
        np.testing.assert_allclose(bounds[0, 6:], ub, rtol=1e-12)
        np.testing.assert_allclose(bounds[1, 6:], lb, rtol=1e-12)
        np.testing.assert_allclose(v[6:], np.clip(free[6:], lb, ub), rtol=1e-7, atol=1e-9)
        excess = max((free[6:] - ub).max(), (lb - free[6:]).max())
        assert violation == pytest.approx(excess, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("a_max", [20.0, 50.0, 200.0])
def test_acceleration_bounds_stop_a_joint_at_its_limit(a_max):
    """Driven at its upper bound every tick towards the upper limit, from far and fast,
    the joint's velocity changes by at most a dt per tick, and it stops before the limit
    (integrated here, outside the kernel)."""
    rng = np.random.default_rng(2)
    dt = 1e-3
    q, v = -0.9, 0.0
    q_max, dv_max = -np.inf, 0.0
    for _ in range(4000):
        args, _ = _problem(rng, nj=1, acc=a_max, v_max=6.0, q=[q], v_prev=[v], dt=dt)
        ik_velocity(*args)
        v_new = args[-2][0, 6]  # the upper bound: as fast as allowed towards the limit
        dv_max = max(dv_max, abs(v_new - v))
        v = v_new
        q += v * dt
        q_max = max(q_max, q)
    assert dv_max <= a_max * dt * (1.0 + 1e-9)
    assert q_max <= 1.0
    assert q > 1.0 - 0.01  # it got there (within 1 cm of the limit)
    # without the acceleration limit, the same drive jumps to the velocity limit at once
    args, _ = _problem(rng, nj=1, v_max=6.0, q=[-0.9], v_prev=[0.0], dt=dt)
    ik_velocity(*args)
    assert args[-2][0, 6] == pytest.approx(6.0)

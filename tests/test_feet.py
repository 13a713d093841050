"""Stage 2 foot trajectories against hand-made phases and per-foot ZMP (no stage 1).

The per-foot ZMP is built here: in each support interval the ZMP x moves, in the foothold
frame, from a heel-side point at touchdown to a toe-side point at lift-off, through knots
placed on a smooth curve so that its velocity changes from phase to phase; while the foot
swings its ZMP moves in a straight line between the two footholds (eq. (10)).
The checks are geometric: the sole outline transformed by the sampled pose, finite
differences of the sampled pose, and scipy's rotation conversions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner.errors import PlannerError
from planner.feet import (
    FootTrajectories,
    SwingContinuation,
    SwingCorrection,
    cycloid,
    swing_pitch_coefficients,
    swing_progress,
    yaw_pitch_quat,
)
from planner.footsteps import FOOTS, straight_walk
from planner.phases import make_phases
from planner.sole import make_sole

CLOTHOID = make_sole("clothoid", l_heel=0.04, l_toe=0.04, width=0.13, kappa_heel=180.0,
                     kappa_toe=180.0)  # fmt: skip
CIRCULAR = make_sole("circular", l_heel=0.07, l_toe=0.07, width=0.13, r_heel=0.08, r_toe=0.09)
H_LIFT = 0.03


def synthetic_zmp(footsteps, phases, d_land, d_lift):
    """Per-foot ZMP knots (N+1, 2, 3) and rates (N, 2, 3).

    d_land(j), d_lift(j): foothold-frame x at touchdown on footstep j / lift-off from it.
    Between them the knots follow d_land + (d_lift - d_land) * u^2 (3 - 2u), u the knot's
    time fraction of the support interval, so the rate differs between phases.
    """
    N = len(phases)
    t = np.array([p.t_start for p in phases] + [phases[-1].t_end])
    knots = np.zeros((N + 1, 2, 3))
    for i, foot in enumerate(FOOTS):
        # support intervals: maximal runs of phases with the foot in contact
        contact = [p.contact_r if i == 0 else p.contact_l for p in phases]
        k = 0
        while k < N:
            if not contact[k]:
                k += 1
                continue
            k1 = k
            while k1 < N and contact[k1]:
                k1 += 1
            j = phases[k].foothold(foot)
            f = footsteps[j]
            a = d_land(j) if k > 0 else 0.0
            b = d_lift(j) if k1 < N else 0.0
            for m in range(k, k1 + 1):
                u = (t[m] - t[k]) / (t[k1] - t[k])
                d = a + (b - a) * u * u * (3.0 - 2.0 * u)
                knots[m, i] = [f.x + d * math.cos(f.yaw), f.y + d * math.sin(f.yaw), 0.0]
            k = k1
    vel = (knots[1:] - knots[:-1]) / np.diff(t)[:, None, None]
    return t, knots, vel


def make_walk(
    sole, lengths=(0.3, 0.5, 0.7, 0.5, 0.0), heel=-0.3, toe=0.5, order=5, dsp=0.1, ramp=0.5,
    pivot=0.0,
):  # fmt: skip
    steps = straight_walk(list(lengths), 0.205, "right")
    phases = make_phases(steps, ssp=0.5, dsp=dsp, initial_dsp=0.8, final_dsp=0.8)
    d_land = (lambda j: float(sole.phi_inv_heel(heel))) if heel < 0 else (lambda j: 0.0)
    d_lift = (lambda j: float(sole.phi_inv_toe(toe))) if toe > 0 else (lambda j: 0.0)
    t, knots, vel = synthetic_zmp(steps, phases, d_land, d_lift)
    feet = FootTrajectories(
        steps, phases, t, knots, vel, sole, H_LIFT, order, swing_ramp_fraction=ramp,
        swing_pivot_blend_s=pivot,
    )  # fmt: skip
    return steps, phases, t, knots, vel, feet


def foot_zmp(t_knots, knots, vel, t):
    """The synthetic per-foot ZMP at times t: (S, 2, 3)."""
    k = np.clip(np.searchsorted(t_knots, t, side="right") - 1, 0, len(vel) - 1)
    return knots[k] + vel[k] * (t - t_knots[k])[:, None, None]


def dense_outline(sole, n=4000):
    """Sole curve [x, z] in the sole frame, arcs and flat section finely sampled."""
    ol = sole.outline(n)
    flat = np.stack([np.linspace(-sole.l_heel, sole.l_toe, n), np.zeros(n)], -1)
    return np.concatenate([ol, flat])


def world_outline(sample, idx, foot, ol):
    """Outline points (M, 3) in the world for sample index idx and foot."""
    pts = np.stack([ol[:, 0], np.zeros(len(ol)), ol[:, 1]], -1)
    return sample.pos[idx, foot] + pts @ sample.rot[idx, foot].T


def swings(feet, phases, sole, n):
    """Per swing phase: (phase, foot index, times (n,), sample, lowest sole point z (n,))."""
    ol = dense_outline(sole)
    for ph in phases:
        if ph.swing_foot is None:
            continue
        i = FOOTS.index(ph.swing_foot)
        t = np.linspace(ph.t_start, ph.t_end, n)
        s = feet.evaluate(t)
        lowest = np.array([world_outline(s, m, i, ol)[:, 2].min() for m in range(n)])
        yield ph, i, t, s, lowest


@pytest.mark.parametrize("sole", [CLOTHOID, CIRCULAR], ids=["clothoid", "circular"])
def test_support_foot_rolls_on_its_zmp(sole):
    steps, phases, tk, knots, vel, feet = make_walk(sole)
    t = np.linspace(0.0, feet.duration, 1501)
    s = feet.evaluate(t)
    z = foot_zmp(tk, knots, vel, t)
    ol = dense_outline(sole)
    spacing = sole.length / 4000
    n_arc = 0
    for idx in range(len(t)):
        for i in range(2):
            if not s.contact[idx, i]:
                continue
            w = world_outline(s, idx, i, ol)
            # the footbase is the foothold: heading and lateral position fixed
            k = min(np.searchsorted(tk, t[idx], side="right") - 1, len(phases) - 1)
            j = phases[k].foothold(FOOTS[i])
            f = steps[j]
            assert s.footbase[idx, i] == pytest.approx([f.x, f.y, 0.0], abs=1e-12)
            zmin = w[:, 2].min()
            assert zmin > -1e-9, "sole below the ground"
            assert zmin < 1e-6, "support sole not on the ground"
            # pitch from the rotation (independent of the code): x axis (cos, 0, -sin)
            pitch = math.atan2(-s.rot[idx, i, 2, 0], s.rot[idx, i, 0, 0])
            d_zmp = (z[idx, i, 0] - f.x) * math.cos(f.yaw) + (z[idx, i, 1] - f.y) * math.sin(f.yaw)
            assert pitch == pytest.approx(float(sole.phi(d_zmp)), abs=1e-9)
            low = w[w[:, 2] < zmin + 1e-9]
            if abs(pitch) > 1e-3:  # rolling on an arc: one lowest point, at the ZMP's x
                n_arc += 1
                lowest = w[np.argmin(w[:, 2])]
                assert lowest[0] == pytest.approx(z[idx, i, 0], abs=3 * spacing)
                assert lowest[1] == pytest.approx(f.y, abs=1e-9)
            elif pitch == 0.0:  # flat: the ZMP lies under the flat section
                assert low[:, 0].min() - 1e-6 <= z[idx, i, 0] <= low[:, 0].max() + 1e-6
    assert n_arc > 100  # the walk really rolls on the arcs


@pytest.mark.parametrize("order,ramp", [(3, 0.5), (5, 0.5), (5, 0.3)])
@pytest.mark.parametrize("sole", [CLOTHOID, CIRCULAR], ids=["clothoid", "circular"])
def test_velocities_match_finite_differences(sole, order, ramp):
    *_, tk, knots, vel, feet = make_walk(sole, order=order, ramp=ramp)
    rng = np.random.default_rng(0)
    t = rng.uniform(0.0, feet.duration, 400)
    h = 1e-6
    # keep away from the knots, where the one-sided rates differ
    t = t[np.min(np.abs(t[:, None] - tk[None, :]), axis=1) > 10 * h]
    s, sp, sm = feet.evaluate(t), feet.evaluate(t + h), feet.evaluate(t - h)
    fd = (sp.pos - sm.pos) / (2 * h)
    np.testing.assert_allclose(s.vel, fd, atol=1e-6)
    dR = (sp.rot - sm.rot) / (2 * h)
    W = dR @ np.swapaxes(s.rot, -1, -2)  # skew(omega)
    omega = np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], -1)
    np.testing.assert_allclose(s.angvel, omega, atol=1e-5)
    np.testing.assert_allclose(s.pitch_rate, (sp.pitch - sm.pitch) / (2 * h), atol=1e-5)
    assert np.abs(s.vel).max() > 0.5 and np.abs(s.angvel).max() > 1.0  # not a trivial walk


@pytest.mark.parametrize("sole", [CLOTHOID, CIRCULAR], ids=["clothoid", "circular"])
def test_continuity_at_phase_boundaries(sole):
    steps, phases, tk, knots, vel, feet = make_walk(sole)
    eps = 1e-9
    a, b = feet.evaluate(tk[1:-1] - eps), feet.evaluate(tk[1:-1] + eps)
    np.testing.assert_allclose(a.pos, b.pos, atol=1e-8)
    np.testing.assert_allclose(a.pitch, b.pitch, atol=1e-8)
    n_jump = 0
    for m, k in enumerate(range(1, len(phases))):
        for i, foot in enumerate(FOOTS):
            before, after = phases[k - 1], phases[k]
            swing_edge = foot in (before.swing_foot, after.swing_foot)
            if swing_edge:
                # lift-off and touchdown: angle and rate matched, footbase at rest
                np.testing.assert_allclose(a.vel[m, i], b.vel[m, i], atol=1e-6)
                np.testing.assert_allclose(a.angvel[m, i], b.angvel[m, i], atol=1e-6)
                continue
            # within a support interval eq. (17) makes the pitch rate jump with the ZMP rate:
            # jump = dphi/dd * (change of the foothold-frame ZMP rate); position unchanged
            d = a.d[m, i]
            jump = float(sole.dphi_dd(d)) * (vel[k, i, 0] - vel[k - 1, i, 0])
            assert b.pitch_rate[m, i] - a.pitch_rate[m, i] == pytest.approx(jump, abs=1e-6)
            if abs(jump) < 1e-12:
                np.testing.assert_allclose(a.vel[m, i], b.vel[m, i], atol=1e-6)
            else:
                n_jump += 1
    # and over the whole plan: no step in position larger than the velocity allows
    t = np.arange(0.0, feet.duration, 1e-4)
    s = feet.evaluate(t)
    step = np.linalg.norm(np.diff(s.pos, axis=0), axis=-1)
    vmax = np.linalg.norm(s.vel, axis=-1).max()
    assert step.max() <= 1e-4 * vmax * 1.01 + 1e-12


@pytest.mark.parametrize("order", [3, 5])
@pytest.mark.parametrize("sole", [CLOTHOID, CIRCULAR], ids=["clothoid", "circular"])
def test_swing_foot_clears_the_ground_and_lands_heel_first(sole, order):
    steps, phases, tk, knots, vel, feet = make_walk(sole, order=order)
    for ph, i, t, s, lowest in swings(feet, phases, sole, 201):
        assert lowest.min() > -1e-9  # never below the ground
        # the lowest sole point is at the footbase height c_v(s) h_lift, eq. (15)
        _, c_v, _, _ = cycloid((t - ph.t_start) / ph.duration)
        np.testing.assert_allclose(lowest, c_v * H_LIFT, atol=2e-6)
        assert lowest.max() == pytest.approx(H_LIFT, abs=2e-6)
        assert not s.contact[1:-1, i].any()
        # lift-off toe-first or flat, landing heel-first or flat
        assert s.pitch[0, i] >= 0.0 and s.pitch[-1, i] <= 0.0
        # footbase moves from the foothold it left to the one it lands on
        f0, f1 = steps[ph.foothold(ph.swing_foot)], steps[ph.swing_to]
        np.testing.assert_allclose(s.footbase[0, i], [f0.x, f0.y, 0.0], atol=1e-12)
        np.testing.assert_allclose(s.footbase[-1, i], [f1.x, f1.y, 0.0], atol=1e-12)
        # the pitch stays on the sole (the profile is defined up to its tips)
        assert np.all(s.pitch[:, i] <= sole.max_pitch_toe)
        assert np.all(s.pitch[:, i] >= -sole.max_pitch_heel)


def test_flat_walk_has_exactly_zero_pitch():
    *_, feet = make_walk(CLOTHOID, lengths=(0.2, 0.3, 0.3, 0.0), heel=0.0, toe=0.0)
    t = np.linspace(0.0, feet.duration, 3001)
    s = feet.evaluate(t)
    assert np.all(s.pitch == 0.0)
    assert np.all(s.pitch_rate == 0.0)
    np.testing.assert_array_equal(
        s.rot[..., 2, :], np.broadcast_to([0.0, 0.0, 1.0], s.rot[..., 2, :].shape)
    )
    # the sole frame stays on the footbase (p'' = 0 in the flat section)
    np.testing.assert_allclose(s.pos, s.footbase, atol=1e-15)


def test_turning_walk_follows_footstep_yaw():
    from planner.footsteps import Footstep
    from planner.phases import make_phases as mp

    steps = (
        Footstep("left", 0.0, 0.1, 0.0),
        Footstep("right", 0.0, -0.1, 0.0),
        Footstep("left", 0.3, 0.15, 0.4),
        Footstep("right", 0.5, -0.05, 0.8),
        Footstep("left", 0.55, 0.2, 0.8),
    )
    phases = mp(steps, 0.5, 0.1, 0.8, 0.8)
    t, knots, vel = synthetic_zmp(
        steps, phases, lambda j: float(CLOTHOID.phi_inv_heel(-0.2)),
        lambda j: float(CLOTHOID.phi_inv_toe(0.3)),
    )  # fmt: skip
    feet = FootTrajectories(steps, phases, t, knots, vel, CLOTHOID, H_LIFT, 5)
    tt = np.linspace(0.0, feet.duration, 997)
    s, h = feet.evaluate(tt), 1e-6
    sp, sm = feet.evaluate(tt + h), feet.evaluate(tt - h)
    far = np.min(np.abs(tt[:, None] - t[None, :]), axis=1) > 1e-5
    np.testing.assert_allclose(s.vel[far], ((sp.pos - sm.pos) / (2 * h))[far], atol=1e-6)
    W = ((sp.rot - sm.rot) / (2 * h)) @ np.swapaxes(s.rot, -1, -2)
    omega = np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], -1)
    np.testing.assert_allclose(s.angvel[far], omega[far], atol=1e-5)
    # rotation = R_z(yaw) R_y(pitch), checked with scipy's Euler angles
    eul = Rotation.from_matrix(s.rot.reshape(-1, 3, 3)).as_euler("ZYX").reshape(-1, 2, 3)
    np.testing.assert_allclose(eul[..., 0], s.yaw, atol=1e-9)
    np.testing.assert_allclose(eul[..., 1], s.pitch, atol=1e-9)
    end = feet.evaluate(np.array([feet.duration]))
    assert end.yaw[0, 0] == pytest.approx(0.8) and end.yaw[0, 1] == pytest.approx(0.8)


def test_swing_pitch_polynomial_boundary_values():
    for order in (3, 5):
        c = swing_pitch_coefficients(0.4, 1.5, -0.2, -0.7, order)
        p = np.polynomial.Polynomial(c)
        assert p(0.0) == pytest.approx(0.4) and p(1.0) == pytest.approx(-0.2)
        assert p.deriv()(0.0) == pytest.approx(1.5) and p.deriv()(1.0) == pytest.approx(-0.7)
        if order == 5:
            assert p.deriv(2)(0.0) == pytest.approx(0.0, abs=1e-12)
            assert p.deriv(2)(1.0) == pytest.approx(0.0, abs=1e-12)
        else:
            assert c[4] == 0.0 and c[5] == 0.0


def test_quaternion_matches_scipy():
    rng = np.random.default_rng(1)
    yaw, pitch = rng.uniform(-3, 3, 50), rng.uniform(-1.2, 1.2, 50)
    from planner.feet import rot_y
    from planner.footsteps import rot_z

    R = rot_z(yaw) @ rot_y(pitch)
    q = yaw_pitch_quat(yaw, pitch)
    ref = Rotation.from_matrix(R).as_quat(scalar_first=True)
    ref *= np.sign(ref[:, :1]) * np.sign(q[:, :1])
    np.testing.assert_allclose(q, ref, atol=1e-12)


@pytest.mark.parametrize("sole", [CLOTHOID, CIRCULAR], ids=["clothoid", "circular"])
def test_support_blend_makes_velocities_continuous(sole):
    steps, phases, tk, knots, vel, exact = make_walk(sole)
    blend = 0.02
    feet = FootTrajectories(steps, phases, tk, knots, vel, sole, H_LIFT, 5, support_blend_s=blend)
    eps = 1e-9
    a, b = feet.evaluate(tk[1:-1] - eps), feet.evaluate(tk[1:-1] + eps)
    np.testing.assert_allclose(a.pos, b.pos, atol=1e-8)
    np.testing.assert_allclose(a.vel, b.vel, atol=1e-6)
    np.testing.assert_allclose(a.angvel, b.angvel, atol=1e-6)
    # velocities are still the derivatives of the poses, inside the blend windows too
    t = np.concatenate([tk[1:-1, None] + np.linspace(-0.012, 0.012, 9)[None, :]]).ravel()
    t = t[(t > 0) & (t < feet.duration)]
    t = t[np.min(np.abs(t[:, None] - tk[None, :]), axis=1) > 1e-5]
    h = 1e-6
    s, sp, sm = feet.evaluate(t), feet.evaluate(t + h), feet.evaluate(t - h)
    np.testing.assert_allclose(s.vel, (sp.pos - sm.pos) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(s.pitch_rate, (sp.pitch - sm.pitch) / (2 * h), atol=1e-5)
    # the contact coordinate leaves eq. (17) only within h of a knot inside a support, by at
    # most |dv| h / 4 (dv: change of the foothold-frame ZMP rate, yaw 0 here)
    tt = np.linspace(0.0, feet.duration, 20001)
    d, d0 = feet.evaluate(tt).d, exact.evaluate(tt).d
    contact = exact.evaluate(tt).contact
    bound = np.zeros_like(d)
    for k in range(1, len(phases)):
        hk = min(blend / 2, phases[k - 1].duration / 2, phases[k].duration / 2)
        near = np.abs(tt - tk[k]) < hk
        for i, foot in enumerate(FOOTS):
            if foot in (phases[k - 1].swing_foot, phases[k].swing_foot):
                continue
            bound[near, i] = abs(vel[k, i, 0] - vel[k - 1, i, 0]) * hk / 4
    dev = np.abs(d - d0)[contact]
    assert np.all(dev <= bound[contact] + 1e-12)
    assert dev.max() > 1e-4  # the blend is active in this walk
    # and the sole still rolls on the ground at d: pitch from the profile
    np.testing.assert_allclose(feet.evaluate(tt).pitch[contact], sole.phi(d[contact]), atol=0)


def test_swing_progress_at_one_half_is_the_cycloid_of_eq15():
    s = np.linspace(0.0, 1.0, 1001)
    c_h, rate = swing_progress(s, 0.5)
    np.testing.assert_allclose(c_h, s - np.sin(2 * np.pi * s) / (2 * np.pi), atol=1e-15)
    np.testing.assert_allclose(rate, 1.0 - np.cos(2 * np.pi * s), atol=1e-14)


@pytest.mark.parametrize("a", [0.15, 0.33, 0.45])
def test_swing_progress_cruises_between_raised_cosine_ramps(a):
    s = np.linspace(0.0, 1.0, 200001)
    c_h, rate = swing_progress(s, a)
    # from rest at the foothold left to rest at the one landed on
    assert c_h[0] == 0.0 and c_h[-1] == pytest.approx(1.0, abs=1e-14)
    assert rate[0] == 0.0 and rate[-1] == pytest.approx(0.0, abs=1e-14)
    # the rate is the derivative of the progress (central differences), and integrates to it
    ds = s[1] - s[0]
    np.testing.assert_allclose(np.gradient(c_h, ds)[1:-1], rate[1:-1], atol=1e-6)
    integral = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * ds)])
    np.testing.assert_allclose(integral, c_h, atol=1e-9)
    # peak rate 1 / (1 - a) held over the cruise [a, 1 - a]; peak acceleration pi / (2a(1-a))
    cruise = (s >= a) & (s <= 1.0 - a)
    np.testing.assert_allclose(rate[cruise], 1.0 / (1.0 - a), rtol=1e-12)
    assert rate.max() == pytest.approx(1.0 / (1.0 - a), rel=1e-12)
    acc = np.gradient(rate, ds)
    assert np.abs(acc).max() == pytest.approx(np.pi / (2 * a * (1 - a)), rel=1e-4)


@pytest.mark.parametrize("a", [0.0, -0.1, 0.51, float("nan")])
def test_swing_progress_rejects_fractions_outside_0_to_half(a):
    with pytest.raises(PlannerError, match="swing_ramp_fraction.*allowed: 0 < a <= 0.5"):
        swing_progress(0.5, a)


def test_cruising_swing_lowers_the_peak_footbase_speed():
    """Mid-swing of a long step, the footbase moves at its cruise speed, 2 L / (1 - a) / T_ssp
    (L the foothold distance covered, twice the step length here), instead of the cycloid's
    peak 2 L / T_ssp; its height is the cycloid of eq. (16) either way."""
    a = 0.3
    steps, phases, *_, feet = make_walk(CLOTHOID, ramp=a)
    *_, paper = make_walk(CLOTHOID)
    for ph in phases:
        if ph.swing_foot is None:
            continue
        i = FOOTS.index(ph.swing_foot)
        f0, f1 = steps[ph.foothold(ph.swing_foot)], steps[ph.swing_to]
        dist = math.hypot(f1.x - f0.x, f1.y - f0.y)
        t = ph.t_start + np.array([0.4, 0.5, 0.6]) * ph.duration
        fb = feet.evaluate(t).footbase[:, i]
        fb_paper = paper.evaluate(t).footbase[:, i]
        speed = np.linalg.norm(fb[2, :2] - fb[0, :2]) / (0.2 * ph.duration)
        assert speed == pytest.approx(dist / ((1 - a) * ph.duration), rel=1e-9)
        np.testing.assert_allclose(fb[:, 2], fb_paper[:, 2], atol=1e-15)


def _pitch_zero_crossings(feet, phases):
    """(t_c, foot, pitch rate) where a swing's pitch goes from toe-down to toe-up."""
    out = []
    for ph in phases:
        if ph.swing_foot is None:
            continue
        i = FOOTS.index(ph.swing_foot)
        t = np.linspace(ph.t_start, ph.t_end, 20001)
        s = feet.evaluate(t)
        for k in np.nonzero((s.pitch[:-1, i] > 0.0) & (s.pitch[1:, i] <= 0.0))[0]:
            a, b = t[k], t[k + 1]
            for _ in range(40):  # bisection to well below the probes' 1 ns
                m = 0.5 * (a + b)
                a, b = (m, b) if feet.evaluate(np.array([m])).pitch[0, i] > 0.0 else (a, m)
            tc = 0.5 * (a + b)
            out.append((tc, i, float(feet.evaluate(np.array([tc])).pitch_rate[0, i])))
    return out


@pytest.mark.parametrize("sole", [CLOTHOID, CIRCULAR], ids=["clothoid", "circular"])
def test_the_swing_pivots_blend_leaves_no_velocity_step_where_the_pitch_crosses_zero(sole):
    # pitched about the toe end before the crossing and about the heel end after it, the sole
    # frame's vertical velocity steps by (l_toe + l_heel) times the pitch rate; the blend
    # spreads that change over its window
    *_, phases, _, _, _, sharp = make_walk(sole)
    *_, blended = make_walk(sole, pivot=0.06)
    crossings = _pitch_zero_crossings(sharp, phases)
    assert len(crossings) >= 3
    dt = 1e-9  # the clothoid arc leaves the flat end as sqrt(time): probe close
    for tc, i, rate in crossings:
        a, b = sharp.evaluate(np.array([tc - dt, tc + 2 * dt])).vel[:, i, 2]
        assert abs(b - a) == pytest.approx((sole.l_toe + sole.l_heel) * abs(rate), rel=1e-3)
        v = blended.evaluate(np.array([tc - dt, tc + 2 * dt])).vel[:, i, 2]
        assert abs(v[1] - v[0]) < 1e-3 * abs(b - a)  # an acceleration over 3 ns
    # through every swing: the velocity is the position's derivative, and has no step
    t = np.arange(0.0, blended.duration, 1e-4)
    s = blended.evaluate(t)
    swing = ~s.contact[1:] & ~s.contact[:-1]  # (T-1, 2)
    # (the clothoid's arc leaves the flat end as the square root of the pitch: finite
    # differences are poor within 0.5 ms of a crossing, where the step check below holds)
    smooth = swing.copy()
    for tc, i, _ in crossings:
        smooth[np.abs(t[:-1] - tc) < 5e-4, i] = False
    fd = np.diff(s.pos, axis=0) / 1e-4
    np.testing.assert_allclose(fd[smooth], 0.5 * (s.vel[1:] + s.vel[:-1])[smooth], atol=5e-5)
    # over 0.1 ms the largest change of the vertical velocity in a swing is a small share of
    # the sharp pivot's step (the clothoid's square root: at most 0.008 of 0.33 m/s)
    dv = np.abs(np.diff(s.vel, axis=0))[..., 2]
    assert dv[swing].max() < 0.05 * (sole.l_toe + sole.l_heel) * max(abs(c[2]) for c in crossings)


@pytest.mark.parametrize("sole", [CLOTHOID, CIRCULAR], ids=["clothoid", "circular"])
def test_the_swing_pivots_blend_keeps_the_sole_off_the_ground_and_near_the_footbase(sole):
    steps, phases, tk, knots, vel, feet = make_walk(sole, pivot=0.06)
    for ph, i, t, s, lowest in swings(feet, phases, sole, 401):
        assert lowest.min() > -1e-9  # never below the ground
        below = s.footbase[:, i, 2] - lowest
        # within the window (|t - t_c| < 0.03 s) by at most |phi| (l_toe + l_heel) below the
        # footbase (a blend weight <= 1), elsewhere exactly on it (the Appendix's geometry)
        bound = np.abs(s.pitch[:, i]) * (sole.l_toe + sole.l_heel) + 2e-6
        assert np.all(below <= bound)
        near = np.zeros(len(t), dtype=bool)
        for tc, _, _ in _pitch_zero_crossings(feet, [ph]):
            near |= np.abs(t - tc) < 0.03 + 1e-9
        np.testing.assert_allclose(below[~near], 0.0, atol=2e-6)


def test_a_touchdown_correction_moves_early_and_lifts_with_consistent_rates():
    """A SwingCorrection with a lead and a lift: the footbase reaches the moved touchdown a
    ``lead`` share of the window early and rises by ``lift`` at the window's middle; its
    velocity is the finite difference of its position, and the correction starts with zero
    change of position and velocity."""
    swing = SwingContinuation(
        0, 1.0, 1.6, np.zeros(3), np.array([0.3, 0.0, 0.0]), 0.0, 0.0, np.zeros(6), 0.5, 0.04
    )
    corr = SwingCorrection(1.2, np.array([0.15, -0.02, 0.0]), 0.0, 0.0, lead=0.3, lift=0.03)
    moved = swing.corrected(corr)
    h = 1e-6
    t = np.linspace(1.0, 1.6, 301)
    base, vel = moved.evaluate(t)[:2]
    fd = (moved.evaluate(t + h)[0] - moved.evaluate(t - h)[0]) / (2 * h)
    inner = (t > 1.0 + 2 * h) & (t < 1.6 - 2 * h)
    np.testing.assert_allclose(vel[inner], fd[inner], atol=1e-6)
    b0, v0 = swing.evaluate(t)[:2]
    before = t <= 1.2
    np.testing.assert_allclose(base[before], b0[before], atol=1e-12)
    np.testing.assert_allclose(vel[before], v0[before], atol=1e-12)
    # the move is complete at 1.2 + 0.7 * 0.4 = 1.48 s: from there on only the lift differs
    late = t >= 1.48 + 1e-9
    np.testing.assert_allclose(
        base[late, :2] - b0[late, :2], [[0.15, -0.02]] * late.sum(), atol=1e-9
    )
    assert (
        np.abs(base[~late & (t > 1.2), :2] - b0[~late & (t > 1.2), :2] - [0.15, -0.02]).max() > 1e-3
    )
    mid = np.argmin(np.abs(t - 1.4))
    assert base[mid, 2] - b0[mid, 2] == pytest.approx(0.03, abs=1e-9)
    np.testing.assert_allclose(base[-1], b0[-1] + [0.15, -0.02, 0.0], atol=1e-12)
    np.testing.assert_allclose(vel[-1], v0[-1], atol=1e-9)

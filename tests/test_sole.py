"""Sole profiles checked against an independent construction of the curve.

The reference curve is built by integrating the planar curve ODE from its curvature,
``x' = cos(theta), z' = sin(theta), theta' = kappa(s)``, with scipy's ``solve_ivp``: no
Fresnel integrals and no closed forms of the module under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from planner.sole import CircularSole, ClothoidSole, fresnel_paper, make_sole, rot_xz

PAPER_CLOTHOID = dict(l_heel=0.04, l_toe=0.04, width=0.13, kappa_heel=180.0, kappa_toe=180.0)
PAPER_CIRCULAR = dict(l_heel=0.07, l_toe=0.07, width=0.13, r_heel=0.08, r_toe=0.09)
SOLES = [
    ClothoidSole(**PAPER_CLOTHOID),
    CircularSole(**PAPER_CIRCULAR),
    ClothoidSole(l_heel=0.03, l_toe=0.05, width=0.1, kappa_heel=120.0, kappa_toe=250.0),
    CircularSole(l_heel=0.02, l_toe=0.06, width=0.1, r_heel=0.05, r_toe=0.12),
]


def curvature(sole, s: float, side: str) -> float:
    if isinstance(sole, CircularSole):
        return 1.0 / (sole.r_toe if side == "toe" else sole.r_heel)
    return (sole.kappa_toe if side == "toe" else sole.kappa_heel) * s


def integrated_arc(sole, side: str, s_end: float) -> tuple[np.ndarray, np.ndarray]:
    """Arc points (dx, z) relative to the end of the flat section, by ODE integration."""

    def rhs(s, y):
        return [math.cos(y[2]), math.sin(y[2]), curvature(sole, s, side)]

    s_eval = np.linspace(0.0, s_end, 41)
    sol = solve_ivp(rhs, (0.0, s_end), [0.0, 0.0, 0.0], t_eval=s_eval, rtol=1e-11, atol=1e-13)
    return s_eval, sol.y


@pytest.mark.parametrize("sole", SOLES, ids=lambda s: s.kind)
@pytest.mark.parametrize("side", ["toe", "heel"])
def test_contact_point_and_pitch_match_integrated_curve(sole, side):
    s_end = sole.toe_arc_length if side == "toe" else sole.heel_arc_length
    s, (dx, z, theta) = integrated_arc(sole, side, s_end)
    if side == "toe":
        d = sole.l_toe + s
        x_ref, phi_ref = sole.l_toe + dx, theta
    else:
        d = -sole.l_heel - s
        x_ref, phi_ref = -sole.l_heel - dx, -theta
    p = sole.contact_point(d)
    np.testing.assert_allclose(p[:, 0], x_ref, atol=1e-9)
    np.testing.assert_allclose(p[:, 1], z, atol=1e-9)
    np.testing.assert_allclose(sole.phi(d), phi_ref, atol=1e-9)


@pytest.mark.parametrize("sole", SOLES, ids=lambda s: s.kind)
def test_rolling_puts_lowest_sole_point_on_ground_at_d(sole):
    """Posed by (p''(d), phi(d)), the sole touches the ground at x = d and nowhere below."""
    curve = sole.outline(4000)
    for d in np.linspace(sole.d_min + 1e-3, sole.d_max - 1e-3, 23):
        r = rot_xz(sole.phi(d))
        world = sole.foot_offset(d) + curve @ r.T
        assert world[:, 1].min() == pytest.approx(0.0, abs=2e-6)
        touching = world[world[:, 1] < world[:, 1].min() + 1e-9, 0]
        # on an arc one point touches; on the flat section the whole flat does, around d
        assert touching.min() - 2e-4 <= d <= touching.max() + 2e-4
        # the contact point itself lands exactly on (d, 0)
        c = sole.foot_offset(d) + r @ sole.contact_point(d)
        np.testing.assert_allclose(c, [d, 0.0], atol=1e-12)


@pytest.mark.parametrize("sole", SOLES, ids=lambda s: s.kind)
def test_rolling_without_slip_arc_length_equals_travel(sole):
    """The sole's arc length from the flat end to p~(d) equals d minus the flat end."""
    for d_end, d0 in ((sole.d_max, sole.l_toe), (sole.d_min, -sole.l_heel)):
        d = np.linspace(d0, d_end, 20001)
        p = sole.contact_point(d)
        arc = np.sum(np.linalg.norm(np.diff(p, axis=0), axis=1))
        assert arc == pytest.approx(abs(d_end - d0), rel=1e-6)


@pytest.mark.parametrize("sole", SOLES, ids=lambda s: s.kind)
def test_foot_offset_continuous_and_zero_on_flat(sole):
    d = np.linspace(sole.d_min, sole.d_max, 20001)
    off = sole.foot_offset(d)
    flat = (d >= -sole.l_heel) & (d <= sole.l_toe)
    np.testing.assert_array_equal(off[flat], 0.0)
    np.testing.assert_array_equal(sole.phi(d[flat]), 0.0)
    step = np.max(np.abs(np.diff(off, axis=0)))
    # no jump anywhere: the change per grid step stays of the order of the grid step
    # (a jump as in the literal Appendix would be l_toe, thousands of grid steps)
    assert step < 5 * (d[1] - d[0])


@pytest.mark.parametrize("sole", SOLES, ids=lambda s: s.kind)
def test_dphi_dd_matches_finite_differences(sole):
    d = np.linspace(sole.d_min + 1e-4, sole.d_max - 1e-4, 301)
    h = 1e-7
    fd = (sole.phi(d + h) - sole.phi(d - h)) / (2 * h)
    np.testing.assert_allclose(sole.dphi_dd(d), fd, atol=1e-5)


@pytest.mark.parametrize("sole", SOLES, ids=lambda s: s.kind)
def test_phi_inverse(sole):
    phi_toe = np.linspace(1e-4, sole.max_pitch_toe, 50)
    phi_heel = -np.linspace(1e-4, sole.max_pitch_heel, 50)
    np.testing.assert_allclose(sole.phi(sole.phi_inv_toe(phi_toe)), phi_toe, atol=1e-12)
    np.testing.assert_allclose(sole.phi(sole.phi_inv_heel(phi_heel)), phi_heel, atol=1e-12)
    np.testing.assert_allclose(sole.phi(sole.phi_inv(phi_heel)), phi_heel, atol=1e-12)
    # eq. (20): a zero pitch limit maps to the end of the flat section
    assert sole.phi_inv_toe(0.0) == sole.l_toe
    assert sole.phi_inv_heel(0.0) == -sole.l_heel
    assert sole.phi_inv(0.0) == 0.0
    assert sole.phi_inv_toe(sole.max_pitch_toe) == pytest.approx(sole.d_max)


def test_fresnel_convention_against_quadrature():
    from scipy.integrate import quad

    for s in (0.1, 0.7, 1.3, 2.2):
        c_ref = quad(lambda t: math.cos(t * t), 0.0, s)[0]
        s_ref = quad(lambda t: math.sin(t * t), 0.0, s)[0]
        c, sn = fresnel_paper(s)
        assert float(c) == pytest.approx(c_ref, abs=1e-12)
        assert float(sn) == pytest.approx(s_ref, abs=1e-12)


def test_default_arc_lengths_reach_sixty_degrees_and_given_ones_are_kept():
    sole = ClothoidSole(**PAPER_CLOTHOID)
    assert math.degrees(sole.max_pitch_toe) == pytest.approx(60.0)
    sole = CircularSole(**PAPER_CIRCULAR, toe_arc_length=0.05, heel_arc_length=0.03)
    assert sole.d_max == pytest.approx(0.12)
    assert sole.max_pitch_heel == pytest.approx(0.03 / 0.08)


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="choose one of circular, clothoid"):
        make_sole("oval", l_heel=0.1, l_toe=0.1, width=0.1)
    with pytest.raises(ValueError, match="r_toe"):
        make_sole("circular", l_heel=0.1, l_toe=0.1, width=0.1, r_toe=-1.0)
    with pytest.raises(ValueError, match="unknown clothoid sole parameter"):
        make_sole("clothoid", l_heel=0.1, l_toe=0.1, width=0.1, r_toe=0.1)
    with pytest.raises(ValueError, match="width"):
        ClothoidSole(l_heel=0.1, l_toe=0.1, width=0.0)

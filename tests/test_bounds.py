"""Pitch limits of eq. (19) and the ZMP bounds of eqs. (11), (20)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.bounds import pitch_limits, zmp_bounds
from planner.com_zmp import ComZmpParams
from planner.footsteps import straight_walk
from planner.phases import make_phases
from planner.sole import make_sole

PAPER_STEPS = [0.3, 0.4, 0.5, 0.6, 0.7, 0.6, 0.5, 0.4, 0.3, 0.0]
SOLE = make_sole("clothoid", l_heel=0.04, l_toe=0.04, kappa_heel=180.0, kappa_toe=180.0, width=0.12)
PARAMS = ComZmpParams(l_flat=0.3, k_heel_deg_per_m=40.0, k_toe_deg_per_m=120.0)


def test_paper_pitch_limits() -> None:
    fs = straight_walk(PAPER_STEPS, 0.205, "right")
    low, up = pitch_limits(fs, 0.3, 40.0, 120.0, SOLE, 1.0)
    # independent: the stride from footstep s to s+1 from the positions themselves
    x = np.array([f.x for f in fs])
    l_next = np.append(np.diff(x), 0.0)
    l_prev = np.insert(np.diff(x), 0, 0.0)
    np.testing.assert_allclose(np.degrees(up), 120.0 * np.maximum(0.0, l_next - 0.3), atol=1e-9)
    np.testing.assert_allclose(np.degrees(low), -40.0 * np.maximum(0.0, l_prev - 0.3), atol=1e-9)
    # the 0.4 .. 0.7 m steps give 12 .. 48 deg toe limits
    assert sorted(set(np.round(np.degrees(up)).astype(int))) == [0, 12, 24, 36, 48]


def test_flat_walk_has_zero_limits_and_flat_section_bounds() -> None:
    fs = straight_walk([0.2, 0.3, 0.25, 0.3, 0.0], 0.2, "left")
    ph = make_phases(fs, 0.5, 0.1, 1.0, 1.0)
    b = zmp_bounds(fs, ph, SOLE, PARAMS)
    assert np.all(b.pitch_lower == 0.0) and np.all(b.pitch_upper == 0.0)
    np.testing.assert_array_equal(b.zmp_x_lower, -SOLE.l_heel)
    np.testing.assert_array_equal(b.zmp_x_upper, SOLE.l_toe)


def test_eq20_round_trip_through_the_sole() -> None:
    """phi(zmp bound) is the pitch limit: eq. (20) inverts the sole profile."""
    fs = straight_walk(PAPER_STEPS, 0.205, "right")
    ph = make_phases(fs, 0.5, 0.05, 1.0, 1.0)
    b = zmp_bounds(fs, ph, SOLE, PARAMS)
    np.testing.assert_allclose(SOLE.phi(b.zmp_x_upper), b.pitch_upper, atol=1e-9)
    np.testing.assert_allclose(SOLE.phi(b.zmp_x_lower), b.pitch_lower, atol=1e-9)
    assert np.all(b.zmp_x_upper[b.pitch_upper > 0] > SOLE.l_toe)
    assert np.all(b.zmp_x_lower[b.pitch_lower < 0] < -SOLE.l_heel)


def test_limits_clipped_to_the_sole_tip() -> None:
    fs = straight_walk([0.3, 1.0, 1.0, 0.0], 0.2, "right")
    low, up = pitch_limits(fs, 0.3, 400.0, 400.0, SOLE, 2.0)
    tip = SOLE.max_pitch_toe - math.radians(2.0)
    assert up.max() == pytest.approx(tip)
    assert low.min() == pytest.approx(-(SOLE.max_pitch_heel - math.radians(2.0)))
    assert np.all(SOLE.phi_inv_toe(up) < SOLE.d_max)


@pytest.mark.parametrize("dsp", [0.05, 0.2])
def test_knot_bounds(dsp: float) -> None:
    fs = straight_walk(PAPER_STEPS, 0.205, "left")
    ph = make_phases(fs, 0.5, dsp, 1.0, 1.0)
    b = zmp_bounds(fs, ph, SOLE, PARAMS)
    N = len(ph)
    assert b.lo.shape == b.hi.shape == (N + 1, 2, 2)
    assert np.all(b.lo <= b.hi)
    mx, my = PARAMS.zmp_margin_x, PARAMS.zmp_margin_y
    for k in range(N + 1):
        for i, foot in enumerate(("right", "left")):
            f = b.foothold[k, i]
            assert fs[f].foot == foot
            # the knot's foothold is one the foot touches in an adjacent phase
            near = [p for p in ph[max(k - 1, 0) : k + 1] if p.swing_foot != foot]
            assert any(p.foothold(foot) == f for p in near)
            assert b.lo[k, i, 0] == pytest.approx(
                max(b.zmp_x_lower[f], -SOLE.l_heel if b.liftoff[k, i] else -np.inf) + mx
            )
            assert b.hi[k, i, 0] == pytest.approx(
                min(b.zmp_x_upper[f], SOLE.l_toe if b.landing[k, i] else np.inf) - mx
            )
            assert b.hi[k, i, 1] == pytest.approx(SOLE.width / 2 - my) == -b.lo[k, i, 1]
    # one touchdown and one lift-off per swing
    n_swings = sum(p.kind != "D" for p in ph)
    assert b.landing.sum() == b.liftoff.sum() == n_swings
    # landing: pitch at the upper bound is <= 0 (heel side or flat); lift-off: >= 0 at the lower
    assert np.all(SOLE.phi(b.hi[..., 0][b.landing]) <= 0.0)
    assert np.all(SOLE.phi(b.lo[..., 0][b.liftoff]) >= 0.0)

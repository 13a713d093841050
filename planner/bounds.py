"""ZMP bounds per foot in its foothold frame: eq. (11) from the pitch limits of eqs. (18)-(20).

The support foot's pitch follows its ZMP through the sole profile (eq. (17)), so bounding the
ZMP's x in the foothold frame bounds the pitch (Section 3.4). For the foot on global footstep
s the pitch range is (eq. (19))

    lower_s = -k_heel max(0, l_{s-1} - l_flat),   upper_s = k_toe max(0, l_s - l_flat)

with ``l_s`` of eq. (18) (``l_{-1} = l_{n-1} = 0``): the heel strike grows with the step that
brought the foot to s, the toe-off with the step to the next footstep. Each limit is clipped
to the sole's tip pitch minus ``pitch_margin_deg`` (beyond the tip the profile is undefined).
Eq. (20) maps them to ZMP x bounds with the sole's ``phi_inv_heel`` / ``phi_inv_toe``; the y
bounds are the sole width minus ``zmp_margin_y`` on each side.

The optimisation treats the bounds as quadratic penalties, which let the ZMP go slightly
past a bound. The bounds it uses (``lo``, ``hi``) are therefore tightened by
``zmp_margin_x`` so that a violation smaller than that margin still keeps the ZMP inside the
eq. (20) range (flat walking stays exactly flat).

An unloaded foot's ZMP is not pinned by the dynamics, but the foot's pitch follows it
(NOTES.md). At the knot where a foot lands its ZMP x must be on the heel side or flat
(``d <= l_toe``: no toe-first landing); at the knot where it lifts off, on the toe side or flat
(``d >= -l_heel``). Between these knots the swing foot's ZMP moves linearly from the lift-off
point to the landing point (eq. (10)), so it stays between the two footholds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planner.errors import PlannerError
from planner.footsteps import Footstep, step_lengths
from planner.phases import Phase
from planner.sole import SoleProfile

STEP_TOLERANCE = 1e-9
"""Steps longer than l_flat by at most this (m) count as flat (rounding of positions)."""


class BoundParams(Protocol):
    """The fields of ``planner.com_zmp.ComZmpParams`` that the bounds use (read only)."""

    @property
    def l_flat(self) -> float: ...
    @property
    def k_heel_deg_per_m(self) -> float: ...
    @property
    def k_toe_deg_per_m(self) -> float: ...
    @property
    def pitch_margin_deg(self) -> float: ...
    @property
    def zmp_margin_x(self) -> float: ...
    @property
    def zmp_margin_y(self) -> float: ...


def _eq19(
    ls: np.ndarray, l_flat: float, k_heel_deg_per_m: float, k_toe_deg_per_m: float
) -> tuple[np.ndarray, np.ndarray]:
    # max(0, l - l_flat), with steps within STEP_TOLERANCE of l_flat counted as flat: footstep
    # positions are sums of step lengths, so a 0.3 m step can come out as 0.30000000000000004
    over = ls - l_flat
    over = np.where(over > STEP_TOLERANCE, over, 0.0)
    over_prev = np.concatenate([[0.0], over[:-1]])
    lower = -math.radians(k_heel_deg_per_m) * over_prev
    upper = math.radians(k_toe_deg_per_m) * over
    return lower, upper


def _clip_to_sole(
    lower: np.ndarray, upper: np.ndarray, sole: SoleProfile, pitch_margin_deg: float
) -> tuple[np.ndarray, np.ndarray]:
    margin = math.radians(pitch_margin_deg)
    upper = np.minimum(upper, max(0.0, sole.max_pitch_toe - margin))
    lower = np.maximum(lower, -max(0.0, sole.max_pitch_heel - margin))
    return lower, upper


def pitch_limits_eq19(
    footsteps: Sequence[Footstep], l_flat: float, k_heel_deg_per_m: float, k_toe_deg_per_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Pitch limits of eq. (19) per global footstep, not clipped.

    Returns:
        ``(lower, upper)``, each (n,) rad; ``lower <= 0 <= upper``.
    """
    return _eq19(step_lengths(footsteps), l_flat, k_heel_deg_per_m, k_toe_deg_per_m)


def pitch_limits(
    footsteps: Sequence[Footstep],
    l_flat: float,
    k_heel_deg_per_m: float,
    k_toe_deg_per_m: float,
    sole: SoleProfile,
    pitch_margin_deg: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Pitch limits of eq. (19) clipped to the sole's tip pitches minus a margin.

    Returns:
        ``(lower, upper)``, each (n,) rad.
    """
    lower, upper = pitch_limits_eq19(footsteps, l_flat, k_heel_deg_per_m, k_toe_deg_per_m)
    return _clip_to_sole(lower, upper, sole, pitch_margin_deg)


@dataclass(frozen=True)
class ZmpBounds:
    """ZMP bounds of the walk.

    Per global footstep (n,):
        step_length: l_s of eq. (18) (m).
        pitch_lower_eq19, pitch_upper_eq19: eq. (19) limits before clipping (rad).
        pitch_lower, pitch_upper: the limits after clipping to the sole (rad).
        zmp_x_lower, zmp_x_upper: eq. (20), foothold-frame x range of the ZMP (m), no margin.
    Per knot k = 0..N (the phase boundaries) and foot (0 = right, 1 = left):
        foothold: (N+1, 2) global footstep index in whose frame the foot's ZMP is bounded.
        lo, hi: (N+1, 2, 2) [knot, foot, (x, y)] foothold-frame bounds used by the
            optimisation (margins and the landing / lift-off rules applied).
        landing, liftoff: (N+1, 2) bool, the knot is the foot's touchdown / lift-off.
    """

    step_length: np.ndarray
    pitch_lower_eq19: np.ndarray
    pitch_upper_eq19: np.ndarray
    pitch_lower: np.ndarray
    pitch_upper: np.ndarray
    zmp_x_lower: np.ndarray
    zmp_x_upper: np.ndarray
    foothold: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    landing: np.ndarray
    liftoff: np.ndarray


def zmp_bounds(
    footsteps: Sequence[Footstep],
    phases: Sequence[Phase],
    sole: SoleProfile,
    params: BoundParams,
) -> ZmpBounds:
    """Eq. (11) bounds at every knot for each foot, from eqs. (18)-(20).

    Knot k is the start of phase k (k = N: the end of the last phase). A foot is bounded in
    the foothold it touches in phase k, or, when it swings in phase k (lift-off knot) or
    k = N, in phase k-1's foothold; a foot always touches the ground on one side of a knot.
    """
    ls = step_lengths(footsteps)
    low19, up19 = _eq19(ls, params.l_flat, params.k_heel_deg_per_m, params.k_toe_deg_per_m)
    low, up = _clip_to_sole(low19, up19, sole, params.pitch_margin_deg)
    # eq. (20): ZMP x range from the pitch range through phi^-1
    x_lo = np.asarray(sole.phi_inv_heel(low), dtype=float)
    x_hi = np.asarray(sole.phi_inv_toe(up), dtype=float)

    N = len(phases)
    last = phases[-1]
    foothold = np.array(
        [(p.foothold_r, p.foothold_l) for p in phases] + [(last.foothold_r, last.foothold_l)]
    )
    # swinging[k, i]: foot i swings in phase k (k = N: no phase, no swing)
    kinds = np.array([p.kind for p in phases] + ["D"])
    swinging = np.stack([kinds == "L", kinds == "R"], axis=1)
    liftoff = swinging
    landing = np.concatenate([np.zeros((1, 2), dtype=bool), swinging[:-1]])

    mx, my = params.zmp_margin_x, params.zmp_margin_y
    half_w = 0.5 * sole.width - my
    lo = np.zeros((N + 1, 2, 2))
    hi = np.zeros((N + 1, 2, 2))
    lo[..., 0] = x_lo[foothold] + mx
    hi[..., 0] = x_hi[foothold] - mx
    hi[..., 0] = np.where(landing, np.minimum(hi[..., 0], sole.l_toe - mx), hi[..., 0])
    lo[..., 0] = np.where(liftoff, np.maximum(lo[..., 0], -sole.l_heel + mx), lo[..., 0])
    lo[..., 1] = -half_w
    hi[..., 1] = half_w
    if np.any(lo > hi):
        raise PlannerError(
            "ZMP bounds are empty: zmp_margin_x / zmp_margin_y too large for the sole "
            f"(flat section {-sole.l_heel}..{sole.l_toe} m, width {sole.width} m)"
        )
    return ZmpBounds(ls, low19, up19, low, up, x_lo, x_hi, foothold, lo, hi, landing, liftoff)

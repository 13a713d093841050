"""Stage 2: foot trajectories from the per-foot ZMP (Section 3.3, eqs. (14)-(17), Appendix).

Each foot's pose is built in two parts (Fig. 4): the *footbase* (position p' and yaw theta,
parallel to the ground) and the foot relative to the footbase (p''(d) in its x-z plane and
pitch phi(d), given by the sole profile and the contact coordinate d). The pose returned is
the foot's SOLE FRAME (origin on the sole at x = 0 of the flat section, z up), eq. (14):

    p = p' + R_z(theta) [p''_x, 0, p''_z],   R = R_z(theta) R_y(phi)

Support foot (contact): footbase = foothold; d is the x of the foot's ZMP in the foothold
frame, eq. (17); the ZMP of each foot is linear in time within a phase (eq. (10)), so d is
too, and phi = phi(d), p'' = p''(d).

Swing foot: the footbase follows the cycloid of eqs. (15)-(16) from the foothold it left to
the one it lands on, rising to h_lift (with ``swing_ramp_fraction`` a < 1/2 its horizontal
progress cruises at constant rate between raised-cosine ramps: :func:`swing_progress`); the
pitch is a polynomial in time of order 3 (angle and rate matched at both ends) or 5 (also zero
pitch acceleration at both ends) between the end of the last support (angle phi(d), rate
dphi/dd * d_dot) and the start of the next; then
d = phi^-1(phi) and p''(d). The contact point p~(d) is the sole's lowest point, so the swing
sole's lowest point is exactly at the footbase height (never below the ground).

Where the swing pitch crosses zero (from toe-off to heel strike) the lowest point jumps from
the toe end of the flat section to its heel end: the sole frame's position stays continuous
but its vertical velocity steps by (l_toe + l_heel) times the pitch rate (12.5 cm/s in
``talos_heeltoe``, 17.7 cm/s in ``talos_fast_hold``), which the whole-body controller follows
in one tick. With
``swing_pivot_blend_s`` = w > 0 the offset is instead a blend of the foot pitched about the
toe end and about the heel end, ``p'' = (1 - b) p''_toe(phi) + b p''_heel(phi)``, with b
rising from 0 to 1 along :func:`planner.blend.rise` over [t_c - h, t_c + h] about the
crossing t_c, h = min(w/2, half the time to lift-off and to touchdown): the velocity is then
continuous. Inside that window the lowest sole point is below the footbase by at most
b |phi| (l_toe + l_heel) (0.3 mm in ``talos_heeltoe``, 0.4 mm in ``talos_fast_hold``, where
the footbase is 1-4 cm up; ``benchmarks/swing_pivot.py`` prints both figures);
everywhere else the geometry is the Appendix's. w = 0 switches at once.

Velocities are analytic. Rolling without slip (the contact point does not move along the
footbase x axis) makes dp''/dt depend on the pitch rate only:

    dp''/dt = -(d R(-phi) / d phi) p~(d) phi_dot

The world angular velocity of R_z(theta) R_y(phi) is theta_dot e_z + phi_dot R_z(theta) e_y.
The per-foot ZMP is linear within each phase, so with eq. (17) taken literally the support
foot's pitch rate jumps at the knots inside a support interval where the ZMP rate changes
(7 rad/s at the end of the paper walk's long single supports). ``support_blend_s`` = delta
> 0 replaces d(t) on [t_k - h, t_k + h], h = min(delta/2, tau_{k-1}/2, tau_k/2), by the
quadratic that matches d and its rate at both ends (adds ``dv (h - |t - t_k|)^2 / (4 h)``,
dv the change of rate), so that velocities are continuous everywhere; the contact point
then departs from the ZMP by at most ``|dv| h / 4`` at the knot and nowhere else.
``support_blend_s = 0`` is eq. (17) exactly. At lift-off and touchdown the swing polynomial
matches angle and rate, and the cycloid starts and ends at rest.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from planner.blend import fade, rise
from planner.errors import PlannerError
from planner.footsteps import FOOTS, Footstep, GroundMotion, rot_z, wrap_angle
from planner.phases import Phase, phase_index
from planner.sole import SoleProfile, rot_xz

SWING_PITCH_ORDERS = (3, 5)
#: ``swing_ramp_fraction`` of the paper's cycloid, eq. (15)
CYCLOID_RAMP_FRACTION = 0.5


def cycloid(s: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cycloid functions of eqs. (15)-(16) and their derivatives with respect to s.

    Returns:
        ``(c_h, c_v, dc_h/ds, dc_v/ds)`` for s in [0, 1], arrays of the shape of ``s``.
    """
    s = np.asarray(s, dtype=float)
    a = 2.0 * math.pi * s
    sin_a, cos_a = np.sin(a), np.cos(a)
    return s - sin_a / (2.0 * math.pi), 0.5 * (1.0 - cos_a), 1.0 - cos_a, math.pi * sin_a


def swing_progress(s: ArrayLike, ramp: float) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal progress c_h(s) of the swing footbase and dc_h/ds, s in [0, 1].

    The rate dc_h/ds rises from 0 to v = 1 / (1 - a) along a raised cosine over s in [0, a],
    stays at v, and falls back to 0 over [1 - a, 1]: c_h(0) = 0, c_h(1) = 1, at rest at both
    ends. ``ramp`` = a = 1/2 is the cycloid of eq. (15), c_h = s - sin(2 pi s) / (2 pi), whose
    peak rate is twice the mean; a smaller a lowers the peak rate to 1 / (1 - a) times the mean
    (the swing leg's joint speed, which bounds fast walking) at the price of a higher peak
    acceleration, pi / (2 a (1 - a)) against 2 pi.

    Args:
        s: normalised swing time (any shape).
        ramp: a, 0 < a <= 1/2.
    """
    a = float(ramp)
    if not 0.0 < a <= 0.5:
        raise PlannerError(f"swing_ramp_fraction: {a!r}; allowed: 0 < a <= 0.5")
    s = np.asarray(s, dtype=float)
    v = 1.0 / (1.0 - a)
    k = math.pi / a
    up = np.minimum(s, a)  # time spent in the first ramp
    down = np.clip(s - (1.0 - a), 0.0, a)  # ... and in the last
    cruise = np.clip(s - a, 0.0, 1.0 - 2.0 * a)
    c_h = 0.5 * v * (up - np.sin(k * up) / k) + v * cruise + 0.5 * v * (down + np.sin(k * down) / k)
    rate = np.where(
        s < a,
        0.5 * v * (1.0 - np.cos(k * up)),
        np.where(s > 1.0 - a, 0.5 * v * (1.0 + np.cos(k * down)), v),
    )
    return c_h, rate


def swing_pitch_coefficients(
    phi0: float, rate0: float, phi1: float, rate1: float, order: int
) -> np.ndarray:
    """Polynomial phi(s) = sum_n c_n s^n on s in [0, 1] through the swing's boundary values.

    Args:
        phi0, rate0: pitch (rad) and d phi / ds at s = 0 (lift-off).
        phi1, rate1: the same at s = 1 (touchdown).
        order: 3 (angle and rate) or 5 (angle, rate and zero second derivative at both ends).

    Returns:
        (6,) coefficients c_0 .. c_5 (c_4 = c_5 = 0 for order 3).
    """
    if order not in SWING_PITCH_ORDERS:
        raise PlannerError(f"swing_pitch_order: {order!r}; allowed: 3, 5")
    n = order + 1
    powers = np.arange(n)
    rows, rhs = [], []
    for s, phi, rate in ((0.0, phi0, rate0), (1.0, phi1, rate1)):
        rows.append(s**powers)
        rows.append(np.where(powers >= 1, powers * s ** np.maximum(powers - 1, 0), 0.0))
        rhs += [phi, rate]
        if order == 5:
            rows.append(
                np.where(powers >= 2, powers * (powers - 1) * s ** np.maximum(powers - 2, 0), 0.0)
            )
            rhs.append(0.0)
    c = np.zeros(6)
    c[:n] = np.linalg.solve(np.array(rows, dtype=float), np.array(rhs, dtype=float))
    return c


@dataclass(frozen=True)
class FeetSample:
    """Both feet at times t (shape S); axis -2 or -1 of size 2 is the foot (0 right, 1 left).

    Attributes:
        pos: (S..., 2, 3) sole-frame origin, world (m).
        rot: (S..., 2, 3, 3) sole-frame orientation R_z(theta) R_y(phi).
        vel: (S..., 2, 3) world linear velocity of the sole-frame origin (m/s).
        angvel: (S..., 2, 3) world angular velocity (rad/s).
        pitch: (S..., 2) phi (rad), + on the toe.
        pitch_rate: (S..., 2) d phi / dt (rad/s).
        d: (S..., 2) contact coordinate on the sole (m), eq. (17) for a support foot.
        footbase: (S..., 2, 3) footbase position p' (m).
        yaw: (S..., 2) footbase yaw theta (rad).
        contact: (S..., 2) bool, the foot is a support foot.
    """

    pos: np.ndarray
    rot: np.ndarray
    vel: np.ndarray
    angvel: np.ndarray
    pitch: np.ndarray
    pitch_rate: np.ndarray
    d: np.ndarray
    footbase: np.ndarray
    yaw: np.ndarray
    contact: np.ndarray


def rot_y(phi: ArrayLike) -> np.ndarray:
    """Rotation about y by ``phi`` (rad): (..., 3, 3)."""
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    z, o = np.zeros_like(phi), np.ones_like(phi)
    return np.stack(
        [np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2
    )


@dataclass(frozen=True)
class SwingCorrection:
    """A change of a swing's touchdown made by a replan at ``t_start`` (s).

    Over [t_start, t_land] the pitch changes by ``dpitch`` (rad) with an extra end rate
    ``dpitch_rate`` (rad/s), along :func:`planner.blend.rise` (zero change, rate and
    acceleration at ``t_start``). The footbase moves by ``dbase`` (3,) (m) along ``rise`` too,
    over the first 1 - ``lead`` of that window, so that a moved touchdown is reached before the
    foot comes down; meanwhile the foot is raised by ``lift`` (m) times
    b(sigma) = 64 sigma^3 (1 - sigma)^3 over the whole window (b = 1 at its middle; zero
    value, rate and acceleration at both ends), so that it clears the ground while it moves.
    """

    t_start: float
    dbase: np.ndarray
    dpitch: float
    dpitch_rate: float
    lead: float = 0.0
    lift: float = 0.0


@dataclass(frozen=True)
class SwingContinuation:
    """One swing of one foot, as planned at lift-off plus the corrections of later replans.

    The footbase follows eqs. (15)-(16) (or :func:`swing_progress`) from ``base0`` to
    ``base0 + dbase`` over [t_lift, t_land], the yaw from ``yaw0`` by ``dyaw``, the pitch the
    polynomial ``coef`` in s = (t - t_lift) / (t_land - t_lift); each correction adds its
    rise. A replanned plan whose first phase is a cut swing continues the swing with this.

    Attributes:
        foot: 0 right, 1 left.
        t_lift, t_land: lift-off and touchdown times (s).
        base0, dbase: (3,) footbase at lift-off and its planned displacement (m).
        yaw0, dyaw: yaw at lift-off and its change (rad).
        coef: (6,) pitch polynomial coefficients.
        ramp: ``swing_ramp_fraction``; h_lift: swing height (m).
        corrections: the replans' corrections, oldest first.
    """

    foot: int
    t_lift: float
    t_land: float
    base0: np.ndarray
    dbase: np.ndarray
    yaw0: float
    dyaw: float
    coef: np.ndarray
    ramp: float
    h_lift: float
    corrections: tuple[SwingCorrection, ...] = ()

    def evaluate(self, t: ArrayLike) -> tuple[np.ndarray, ...]:
        """(base (S, 3), base_vel (S, 3), yaw (S,), yaw_rate, pitch, pitch_rate) at t (S)."""
        t = np.asarray(t, dtype=float)
        T = self.t_land - self.t_lift
        s = np.clip((t - self.t_lift) / T, 0.0, 1.0)
        c_h, c_v, dc_h, dc_v = _swing_progress_and_height(s, self.ramp)
        up = np.array([0.0, 0.0, 1.0])
        base = self.base0 + c_h[..., None] * self.dbase + (c_v * self.h_lift)[..., None] * up
        vel = ((dc_h / T)[..., None] * self.dbase) + ((dc_v / T) * self.h_lift)[..., None] * up
        yaw = self.yaw0 + c_h * self.dyaw
        yaw_rate = dc_h / T * self.dyaw
        pitch, pitch_rate = _polynomial(self.coef, s, T)
        for c in self.corrections:
            w = self.t_land - c.t_start
            wm = (1.0 - c.lead) * w
            Pm, dPm, _, _, _, _ = rise((t - c.t_start) / wm)
            base = base + Pm[..., None] * c.dbase
            vel = vel + (dPm / wm)[..., None] * c.dbase
            if c.lift > 0.0:
                b, db = _clearance_bump((t - c.t_start) / w)
                base = base + (c.lift * b)[..., None] * up
                vel = vel + (c.lift * db / w)[..., None] * up
            P, dP, _, V, dV, _ = rise((t - c.t_start) / w)
            pitch = pitch + c.dpitch * P + c.dpitch_rate * w * V
            pitch_rate = pitch_rate + c.dpitch * dP / w + c.dpitch_rate * dV
        return base, vel, yaw, yaw_rate, pitch, pitch_rate

    def touchdown(self) -> tuple[np.ndarray, float, float]:
        """(footbase (3,), pitch, pitch rate) at t_land."""
        base, _, _, _, pitch, rate = self.evaluate(np.array([self.t_land]))
        return base[0], float(pitch[0]), float(rate[0])

    def moved(self, motion: GroundMotion) -> SwingContinuation:
        """The same swing moved rigidly by ``motion``: its footbases as points, its
        displacements turned, its yaw turned by ``motion.yaw``."""
        return replace(
            self,
            base0=motion.point(self.base0),
            dbase=motion.vector(self.dbase),
            yaw0=self.yaw0 + motion.yaw,
            corrections=tuple(replace(c, dbase=motion.vector(c.dbase)) for c in self.corrections),
        )

    def corrected(self, correction: SwingCorrection) -> SwingContinuation:
        """The swing with one more correction."""
        return replace(self, corrections=(*self.corrections, correction))


def _clearance_bump(sigma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(b, db/dsigma) of b = 64 sigma^3 (1 - sigma)^3 on sigma clipped to [0, 1]."""
    s = np.clip(sigma, 0.0, 1.0)
    u = 1.0 - s
    return 64.0 * (s * u) ** 3, 192.0 * (s * u) ** 2 * (u - s)


def _swing_progress_and_height(s: np.ndarray, ramp: float) -> tuple[np.ndarray, ...]:
    """(c_h, c_v, dc_h/ds, dc_v/ds): eqs. (15)-(16), with the cruising c_h for ramp < 1/2."""
    c_h, c_v, dc_h, dc_v = cycloid(s)
    if ramp != CYCLOID_RAMP_FRACTION:
        c_h, dc_h = swing_progress(s, ramp)
    return c_h, c_v, dc_h, dc_v


def _pivot_offset(
    sole: SoleProfile, d: np.ndarray, phi: np.ndarray, phi_dot: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(p'', dp''/dt) (..., 2): the sole frame in the footbase x-z plane with the sole point
    p~(d) on the footbase and the foot at pitch phi (Appendix: p'' = [d, 0] - R(phi) p~(d),
    rolling or about a fixed point of the flat section alike)."""
    pt = sole.contact_point(d)
    off = np.stack([d, np.zeros_like(d)], -1) - np.einsum("...ij,...j->...i", rot_xz(phi), pt)
    return off, _offset_rate(pt, phi, phi_dot)


def _offset_rate(pt: np.ndarray, phi: np.ndarray, phi_dot: np.ndarray) -> np.ndarray:
    """dp''/dt = -(d R(-phi) / d phi) p~ phi_dot (..., 2), for a fixed or rolling p~ (..., 2)."""
    cph, sph = np.cos(phi), np.sin(phi)
    px, pz = pt[..., 0], pt[..., 1]
    return np.stack([sph * px - cph * pz, cph * px + sph * pz], -1) * phi_dot[..., None]


def _polynomial(coef: np.ndarray, s: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray]:
    """sum_n c_n s^n and its time derivative (s = t / T) for coefficients (..., 6)."""
    n = np.arange(6)
    sp = s[..., None] ** n
    dsp = np.concatenate([np.zeros_like(sp[..., :1]), sp[..., :-1]], -1) * n
    return np.sum(coef * sp, -1), np.sum(coef * dsp, -1) / T


class FootTrajectories:
    """Sole-frame trajectories of both feet for a phase sequence and its per-foot ZMP.

    Args:
        footsteps: the global footsteps (n,).
        phases: the N phases (``planner.phases``).
        t_knots: (N+1,) phase boundaries t_0 .. t_N (s).
        zmp_knots: (N+1, 2, 3) each foot's ZMP at the knots, world (m) (state of eq. (7)).
        zmp_vel: (N, 2, 3) each foot's ZMP velocity within each phase (input of eq. (7)).
        sole: the sole profile.
        h_lift: swing height of the footbase (m), eq. (15).
        swing_pitch_order: 3 or 5.
        support_blend_s: width (s) of the C1 blend of a support foot's d(t) at the knots
            inside a support interval (module docstring); 0 for eq. (17) exactly.
        swing_ramp_fraction: a of :func:`swing_progress` for the footbase's horizontal
            progress; 1/2 is the cycloid of eq. (15).
        first_swing: a replanned plan's swing in progress, when its first phase is a cut
            single support (:class:`SwingContinuation`; the swing is corrected to land on
            this plan's footstep, at the pitch and rate of the next support's start).
        support_start: ((2,) d, (2,) d rate, window s): a replanned plan's support feet
            start at t_knots[0] with this contact coordinate and rate and fade into eq. (17)
            over the window (:func:`planner.blend.fade`); NaN: no correction.
        d_limits: (n, 2) [lo, hi] per footstep: a support foot's contact coordinate stays in
            this range (the eq. (20) range of its pitch limits): where stage 1 could not keep
            the ZMP inside its bounds (a replan after a push too large to absorb), the foot
            does not follow it onto an arbitrary pitch. None: eq. (17) unclipped.
        swing_pivot_blend_s: width (s) of the blend of the swing foot's pivot from the toe
            end to the heel end of the flat section where its pitch crosses zero (module
            docstring); 0 switches at once.
        move_lead, move_lift_per_m: how ``first_swing`` is corrected towards a moved
            touchdown (:class:`SwingCorrection`): the move ends this fraction of the swing
            time left before touchdown, and the foot is raised by ``move_lift_per_m`` (m per m
            of horizontal move, at most ``h_lift``) while it moves. 0, 0: the move spans the
            swing time left at the swing's own height.
    """

    def __init__(
        self,
        footsteps: Sequence[Footstep],
        phases: Sequence[Phase],
        t_knots: ArrayLike,
        zmp_knots: ArrayLike,
        zmp_vel: ArrayLike,
        sole: SoleProfile,
        h_lift: float,
        swing_pitch_order: int = 5,
        support_blend_s: float = 0.0,
        swing_ramp_fraction: float = CYCLOID_RAMP_FRACTION,
        first_swing: SwingContinuation | None = None,
        support_start: tuple[ArrayLike, ArrayLike, float] | None = None,
        d_limits: ArrayLike | None = None,
        swing_pivot_blend_s: float = 0.0,
        move_lead: float = 0.0,
        move_lift_per_m: float = 0.0,
    ) -> None:
        swing_progress(0.0, swing_ramp_fraction)  # validates it
        if not 0.0 <= move_lead < 1.0:
            raise PlannerError(f"move_lead: {move_lead!r}; must be >= 0 and < 1")
        self.swing_ramp_fraction = float(swing_ramp_fraction)
        self.footsteps = tuple(footsteps)
        self.phases = tuple(phases)
        self.sole = sole
        self.h_lift = float(h_lift)
        self.swing_pitch_order = int(swing_pitch_order)
        t_knots = np.asarray(t_knots, dtype=float)
        zmp_knots = np.asarray(zmp_knots, dtype=float)
        zmp_vel = np.asarray(zmp_vel, dtype=float)
        N = len(self.phases)
        if t_knots.shape != (N + 1,) or zmp_knots.shape != (N + 1, 2, 3):
            raise PlannerError("feet: t_knots (N+1,) and zmp_knots (N+1, 2, 3) do not match phases")
        if zmp_vel.shape != (N, 2, 3):
            raise PlannerError("feet: zmp_vel must be (N, 2, 3)")
        self.t_knots = t_knots
        self.duration = float(t_knots[-1])
        self._t0 = t_knots[:-1]
        self._tau = np.diff(t_knots)

        fx = np.array([f.x for f in self.footsteps])
        fy = np.array([f.y for f in self.footsteps])
        fyaw = np.array([f.yaw for f in self.footsteps])

        swing = np.zeros((N, 2), dtype=bool)
        hold = np.zeros((N, 2), dtype=int)
        dest = np.zeros((N, 2), dtype=int)
        for k, ph in enumerate(self.phases):
            for i, foot in enumerate(FOOTS):
                hold[k, i] = ph.foothold(foot)
                swing[k, i] = ph.swing_foot == foot
                dest[k, i] = ph.swing_to if swing[k, i] else hold[k, i]
        if swing[-1].any() or (swing[0].any() and first_swing is None):
            raise PlannerError("feet: the first and the last phase must be double support")
        if swing[0].any() and first_swing is not None and not swing[0, first_swing.foot]:
            raise PlannerError("feet: first_swing is not the foot that swings in the first phase")
        self._swing = swing
        base0 = np.stack([fx[hold], fy[hold], np.zeros_like(fx[hold])], -1)
        base1 = np.stack([fx[dest], fy[dest], np.zeros_like(fx[dest])], -1)
        self._base0 = base0
        self._dbase = base1 - base0
        self._yaw0 = fyaw[hold]
        self._dyaw = np.vectorize(wrap_angle)(fyaw[dest] - fyaw[hold]) if N else np.zeros((0, 2))

        self._dlim = None
        if d_limits is not None:
            self._dlim = np.asarray(d_limits, dtype=float)[hold]  # (N, 2, 2) [phase, foot]

        # eq. (17): d = [1 0 0] R_z(theta)^T (p_zmp - p') at each phase start, and its rate
        c, s = np.cos(self._yaw0), np.sin(self._yaw0)
        rel = zmp_knots[:-1, :, :2] - base0[..., :2]
        self._d0 = c * rel[..., 0] + s * rel[..., 1]
        self._dd = c * zmp_vel[..., 0] + s * zmp_vel[..., 1]

        # C1 blend at knots inside a support interval: change of rate dv and half-width h
        if not (math.isfinite(support_blend_s) and support_blend_s >= 0.0):
            raise PlannerError(f"support_blend_s: {support_blend_s!r}; must be >= 0 s")
        self.support_blend_s = float(support_blend_s)
        self._blend_dv = np.zeros((N + 1, 2))
        self._blend_h = np.zeros(N + 1)
        if N > 1 and support_blend_s > 0.0:
            inner = ~swing[:-1] & ~swing[1:]  # (N-1, 2): in contact on both sides of knot k
            self._blend_dv[1:-1] = np.where(inner, self._dd[1:] - self._dd[:-1], 0.0)
            self._blend_h[1:-1] = np.minimum(
                0.5 * support_blend_s, 0.5 * np.minimum(self._tau[:-1], self._tau[1:])
            )
        self._blend_h_safe = np.where(self._blend_h > 0.0, self._blend_h, 1.0)

        # swing pitch polynomials in s = (t - t_k) / tau_k
        self._coef = np.zeros((N, 2, 6))
        self.swing_boundaries: list[tuple[int, str, float, float, float, float]] = []
        for k, i in zip(*np.nonzero(swing), strict=True):
            if k == 0:
                continue  # continued from first_swing (below)
            d_end = self._d0[k - 1, i] + self._dd[k - 1, i] * self._tau[k - 1]
            rate_end, rate_start = self._dd[k - 1, i], self._dd[k + 1, i]
            d_start = self._d0[k + 1, i]
            if self._dlim is not None:
                d_end, rate_end = self._clip(d_end, rate_end, self._dlim[k - 1, i])
                d_start, rate_start = self._clip(d_start, rate_start, self._dlim[k + 1, i])
            phi0 = float(sole.phi(d_end))
            rate0 = float(sole.dphi_dd(d_end)) * rate_end
            phi1 = float(sole.phi(d_start))
            rate1 = float(sole.dphi_dd(d_start)) * rate_start
            self._coef[k, i] = swing_pitch_coefficients(
                phi0, rate0 * self._tau[k], phi1, rate1 * self._tau[k], self.swing_pitch_order
            )
            self.swing_boundaries.append((int(k), FOOTS[i], phi0, rate0, phi1, rate1))

        # a replanned first phase: the swing continues, corrected towards this plan's
        # touchdown (footstep position, and the pitch and rate of the next support's start)
        self.first_swing = None
        if swing[0].any():
            assert first_swing is not None  # checked above
            i = first_swing.foot
            base1 = np.array([fx[dest[0, i]], fy[dest[0, i]], 0.0])
            end, phi_end, rate_end = first_swing.touchdown()
            d1, r1 = self._d0[1, i], self._dd[1, i]
            if self._dlim is not None:
                d1, r1 = self._clip(d1, r1, self._dlim[1, i])
            phi1 = float(sole.phi(d1))
            rate1 = float(sole.dphi_dd(d1)) * r1
            dbase = base1 - end
            lift = min(move_lift_per_m * float(np.hypot(dbase[0], dbase[1])), self.h_lift)
            corr = SwingCorrection(
                float(t_knots[0]), dbase, phi1 - phi_end, rate1 - rate_end, move_lead, lift
            )
            self.first_swing = first_swing.corrected(corr)
        # where each swing's pitch crosses zero from toe-down to toe-up: the pivot's blend
        if not (math.isfinite(swing_pivot_blend_s) and swing_pivot_blend_s >= 0.0):
            raise PlannerError(f"swing_pivot_blend_s: {swing_pivot_blend_s!r}; must be >= 0 s")
        self.swing_pivot_blend_s = float(swing_pivot_blend_s)
        self._pivot_tc = np.full((N, 2), np.nan)
        self._pivot_h = np.zeros((N, 2))
        if swing_pivot_blend_s > 0.0:
            for k, i in zip(*np.nonzero(swing), strict=True):
                self._pivot_window(int(k), int(i))
        # a replanned first phase: each support foot's d starts at the given value and rate
        # and fades into eq. (17) over a window (planner.blend.fade)
        self._start = None
        if support_start is not None:
            d_start, rate_start, window = support_start
            h = min(float(window), 0.5 * float(self._tau[0]))
            e0 = np.nan_to_num(np.asarray(d_start, dtype=float) - self._d0[0])
            e1 = np.nan_to_num(np.asarray(rate_start, dtype=float) - self._dd[0])
            if h > 0.0:
                self._start = (h, np.where(swing[0], 0.0, e0), np.where(swing[0], 0.0, e1))

    def _swing_pitch(self, k: int, i: int, t: np.ndarray) -> np.ndarray:
        """Pitch (rad) at times t of foot i's swing in phase k."""
        if k == 0 and self.first_swing is not None:
            return self.first_swing.evaluate(t)[4]
        return _polynomial(self._coef[k, i], (t - self._t0[k]) / self._tau[k], self._tau[k])[0]

    def _pivot_window(self, k: int, i: int) -> None:
        """The crossing t_c and half-width h of the pivot's blend in the swing (k, i): the
        first sign change of the pitch from > 0 to <= 0 inside the swing, if any, linearly
        interpolated between 201 samples (the blend needs the crossing inside its window,
        not exactly at its middle)."""
        t0, t1 = float(self._t0[k]), float(self._t0[k] + self._tau[k])
        t = np.linspace(t0, t1, 201)
        phi = self._swing_pitch(k, i, t)
        down = np.nonzero((phi[:-1] > 0.0) & (phi[1:] <= 0.0))[0]
        if not len(down):
            return
        n = int(down[0])
        tc = float(t[n] + (t[n + 1] - t[n]) * phi[n] / (phi[n] - phi[n + 1]))
        h = min(0.5 * self.swing_pivot_blend_s, 0.5 * (tc - t0), 0.5 * (t1 - tc))
        if h > 0.0:
            self._pivot_tc[k, i], self._pivot_h[k, i] = tc, h

    def _support_d(
        self, t: np.ndarray, k: np.ndarray, dt: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(d, d rate) (S, 2) of each foot as a support foot in phase k at times t."""
        # d linear in time (eqs. (10), (17)), phi = phi(d)
        dd = self._dd[k]
        d_sup = self._d0[k] + dd * dt[..., None]
        dd_sup = dd
        if self.support_blend_s > 0.0:
            dd_sup = dd + 0.0
            for knot, dist, sign in ((k, dt, -1.0), (k + 1, tau - dt, 1.0)):
                h = self._blend_h[knot][..., None]
                hs = self._blend_h_safe[knot][..., None]
                gap = np.maximum(h - dist[..., None], 0.0)
                dv = self._blend_dv[knot]
                d_sup = d_sup + dv * gap**2 / (4.0 * hs)
                dd_sup = dd_sup + sign * dv * gap / (2.0 * hs)
        if self._start is not None:
            h, e0, e1 = self._start
            H0, dH0, _, H1, dH1, _ = fade((t - self.t_knots[0]) / h)
            d_sup = d_sup + e0 * H0[..., None] + e1 * h * H1[..., None]
            dd_sup = dd_sup + e0 * (dH0 / h)[..., None] + e1 * dH1[..., None]
        if self._dlim is not None:
            lim = self._dlim[k]  # (S, 2, 2)
            d_c = np.clip(d_sup, lim[..., 0], lim[..., 1])
            dd_sup = np.where(d_c == d_sup, dd_sup, 0.0)
            d_sup = d_c
        return d_sup, dd_sup

    @staticmethod
    def _clip(d: float, rate: float, lim: np.ndarray) -> tuple[float, float]:
        """(d, rate) with d clipped to ``lim`` (2,) (rate 0 where clipped)."""
        c = min(max(float(d), float(lim[0])), float(lim[1]))
        return c, (float(rate) if c == d else 0.0)

    def support_contact(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(d (2,), d rate (2,)) of each foot at time t as eq. (17) (with the blends) gives
        it for a support foot (m, m/s); meaningless for a foot that swings at t."""
        tt = np.array([min(max(float(t), self.t_knots[0]), self.duration)])
        k = phase_index(self.phases, tt)
        d, dd = self._support_d(tt, k, tt - self._t0[k], self._tau[k])
        return d[0], dd[0]

    def swing_at(self, t: float) -> SwingContinuation | None:
        """The swing in progress at time t (the first one's continuation, or the one of the
        phase at t as planned), or None in double support."""
        k = int(phase_index(self.phases, np.array(float(t))))
        if not self._swing[k].any():
            return None
        if k == 0 and self.first_swing is not None:
            return self.first_swing
        i = int(np.nonzero(self._swing[k])[0][0])
        return SwingContinuation(
            i,
            float(self._t0[k]),
            float(self._t0[k] + self._tau[k]),
            self._base0[k, i].copy(),
            self._dbase[k, i].copy(),
            float(self._yaw0[k, i]),
            float(self._dyaw[k, i]),
            self._coef[k, i].copy(),
            self.swing_ramp_fraction,
            self.h_lift,
        )

    def evaluate(self, t: ArrayLike) -> FeetSample:
        """Both feet at times ``t`` (any shape S; clipped to [t_0, duration], t_0 = 0 unless
        replanned)."""
        t = np.asarray(t, dtype=float).clip(self.t_knots[0], self.duration)
        k = phase_index(self.phases, t)
        dt = t - self._t0[k]
        tau = self._tau[k]
        s = (dt / tau)[..., None]  # (S, 1)
        sw = self._swing[k]  # (S, 2)

        d_sup, dd_sup = self._support_d(t, k, dt, tau)
        # swing foot: pitch polynomial, d = phi^-1(phi)
        coef = self._coef[k]  # (S, 2, 6)
        n = np.arange(6)
        sp = s[..., None] ** n  # (S, 1, 6)
        phi_sw = np.sum(coef * sp, -1)
        dsp = np.concatenate([np.zeros_like(sp[..., :1]), sp[..., :-1]], -1) * n
        rate_sw = np.sum(coef * dsp, -1) / tau[..., None]
        first = None
        if self.first_swing is not None:
            i = self.first_swing.foot
            first = (k == 0) & sw[..., i]  # (S,)
            b1, v1, y1, yd1, p1, pd1 = self.first_swing.evaluate(t)
            phi_sw[..., i] = np.where(first, p1, phi_sw[..., i])
            rate_sw[..., i] = np.where(first, pd1, rate_sw[..., i])
        d = np.where(sw, self.sole.phi_inv(phi_sw), d_sup)
        phi = np.where(sw, phi_sw, self.sole.phi(d_sup))
        phi_dot = np.where(sw, rate_sw, self.sole.dphi_dd(d_sup) * dd_sup)

        # footbase: foothold, or the cycloid of eqs. (15)-(16) (horizontal progress: eq. (15)
        # or its cruising variant)
        c_h, c_v, dc_h, dc_v = cycloid(s)
        if self.swing_ramp_fraction != CYCLOID_RAMP_FRACTION:
            c_h, dc_h = swing_progress(s, self.swing_ramp_fraction)
        c_h, c_v = np.where(sw, c_h, 0.0), np.where(sw, c_v, 0.0)
        dc_h = np.where(sw, dc_h, 0.0) / tau[..., None]
        dc_v = np.where(sw, dc_v, 0.0) / tau[..., None]
        up = np.array([0.0, 0.0, 1.0])
        dbase = self._dbase[k]
        base = self._base0[k] + c_h[..., None] * dbase + (c_v * self.h_lift)[..., None] * up
        base_vel = dc_h[..., None] * dbase + (dc_v * self.h_lift)[..., None] * up
        yaw = self._yaw0[k] + c_h * self._dyaw[k]
        yaw_dot = dc_h * self._dyaw[k]
        if first is not None:
            base[..., i, :] = np.where(first[..., None], b1, base[..., i, :])
            base_vel[..., i, :] = np.where(first[..., None], v1, base_vel[..., i, :])
            yaw[..., i] = np.where(first, y1, yaw[..., i])
            yaw_dot[..., i] = np.where(first, yd1, yaw_dot[..., i])

        # the foot in the footbase x-z plane (Appendix): p''(d) and its rate (rolling)
        off = self.sole.foot_offset(d)  # (S, 2, 2)
        off_dot = _offset_rate(self.sole.contact_point(d), phi, phi_dot)
        if self.swing_pivot_blend_s > 0.0:
            tc, h = self._pivot_tc[k], self._pivot_h[k]  # (S, 2)
            inside = sw & (np.abs(t[..., None] - tc) < h)  # NaN: no window
            if inside.any():
                # pitched about the toe end and about the heel end of the flat section
                l_toe, l_heel = self.sole.l_toe, -self.sole.l_heel
                d_t = np.where(phi > 0.0, d, l_toe)
                d_h = np.where(phi < 0.0, d, l_heel)
                o_t, od_t = _pivot_offset(self.sole, d_t, phi, phi_dot)
                o_h, od_h = _pivot_offset(self.sole, d_h, phi, phi_dot)
                hs = np.where(inside, h, 1.0)
                P, dP, _, _, _, _ = rise((t[..., None] - tc + hs) / (2.0 * hs))
                b, db = P[..., None], (dP / (2.0 * hs))[..., None]
                m = inside[..., None]
                off = np.where(m, (1.0 - b) * o_t + b * o_h, off)
                off_dot = np.where(m, (1.0 - b) * od_t + b * od_h + db * (o_h - o_t), off_dot)

        # eq. (14)
        Rz = rot_z(yaw)  # (S, 2, 3, 3)
        zero = np.zeros_like(off[..., 0])
        off3 = np.einsum("...ij,...j->...i", Rz, np.stack([off[..., 0], zero, off[..., 1]], -1))
        offd3 = np.einsum(
            "...ij,...j->...i", Rz, np.stack([off_dot[..., 0], zero, off_dot[..., 1]], -1)
        )
        pos = base + off3
        wz = yaw_dot[..., None] * up
        vel = base_vel + np.cross(wz, off3) + offd3
        rot = Rz @ rot_y(phi)
        angvel = wz + phi_dot[..., None] * Rz[..., :, 1]
        return FeetSample(pos, rot, vel, angvel, phi, phi_dot, d, base, yaw, ~sw)


def yaw_pitch_quat(yaw: ArrayLike, pitch: ArrayLike) -> np.ndarray:
    """Quaternion (w, x, y, z) of R_z(yaw) R_y(pitch): (..., 4), the product q_z q_y."""
    hz = 0.5 * np.asarray(yaw, dtype=float)
    hy = 0.5 * np.asarray(pitch, dtype=float)
    cz, sz, cy, sy = np.cos(hz), np.sin(hz), np.cos(hy), np.sin(hy)
    return np.stack([cz * cy, -sz * sy, cz * sy, sz * cy], -1)

"""Replanning in the loop: both stages of the planner again from a measured state.

:func:`replan` takes the reference being tracked (a :class:`planner.plan.Plan`, offline or
itself replanned) and the robot's measured state at time t0, and returns a new plan from t0
to the end of the walk:

- **Frame.** One support foot, the *anchor* (the one in contact, measured and planned, with
  the larger planned weight: the stance foot in single support, the trailing foot at a
  touchdown), is taken where it is measured. The old reference is moved rigidly onto it
  (``Replanned.motion``, a :class:`planner.footsteps.GroundMotion`): translated by the
  anchor's horizontal placement error, and with ``anchor_turn`` turned about the anchor's
  footstep by its yaw error when that is large and the foot flat; the plan's world moves onto
  the measured one. The caller moves the controller's kinematic world by the same motion
  (the IK's configuration), so that joint targets stay continuous. The other foot stays
  where the reference has it, moved with the anchor: moving it would ask a loaded foot to
  slide.
- **Stage 1** (``planner.com_zmp.solve_com_zmp_from``) over the remaining phases (the current
  one cut at t0, its weights linear as before, later phases unchanged: no timing change)
  from the measured CoM position and DCM (given as errors relative to the old reference,
  taken relative to the measured feet: :class:`MeasuredState`), and each foot's ZMP as the
  old reference had it at t0 (moved): the start is smooth and each support foot's
  contact coordinate d, hence its pitch, continuous. The next ``adjust_steps`` footsteps
  whose touchdown is at least ``freeze_s`` away are decision variables, penalised for
  leaving their NOMINAL steps (each from the footstep before it; the later footsteps keep
  their nominal steps and so move with them: ``follow_moves``), with hard reach bounds and,
  for the swing in progress, a box it can still reach (``swing_speed`` times the swing time
  left before ``freeze_s``).
  The nominal footsteps are the old plan's, moved with the anchor: the walk goes on
  from where the robot stands and from where earlier replans put its steps (with the
  scenario's absolute positions instead, each re-anchoring by a centimetre moves the next
  touchdown by as much, which in a 0.02 s double support changes the landing foot's ZMP
  rate, and so its heel-strike pitch rate, by several rad/s). Where a foot carries no
  weight (lift-off, touchdown) its ZMP relative to its foothold is kept as the old plan had
  it (``prior_weight``).
- **Stage 2** (``planner.feet``): the support feet roll on the new footholds, their d joining
  the old one's value and rate over half the scenario's ``support_blend_s``, as at a knot
  inside a support (:func:`planner.blend.fade`); a swing
  in progress continues from the old reference's pose and velocity towards its new
  touchdown (:class:`planner.feet.SwingContinuation`).
- **The join.** The ZMPs and the feet are continuous in position and velocity by
  construction (in the moved frame). The CoM starts at the measured state, so the new
  plan's CoM gets a :class:`planner.plan.ComBlend` from the old reference's position and
  velocity (moved) that fades over ``blend_s``.

The new plan keeps the old one's ``com_offset`` (time-indexed) and numbers its phases as the
walk does (``phase_offset``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from planner.com_zmp import FootstepFreedom, Stage1Start, solve_com_zmp_from
from planner.errors import PlannerError
from planner.feet import FootTrajectories
from planner.footsteps import FOOTS, GroundMotion, wrap_angle
from planner.lipm import G
from planner.phases import Phase, phase_index
from planner.plan import ComBlend, Plan, PlanSample, support_limits
from planner.scenario import com_zmp_params
from planner.sole import SoleProfile

#: a replan needs at least this much of the current phase left (s)
MIN_PHASE_LEFT_S = 1e-4


@dataclass(frozen=True)
class ReplanParams:
    """Settings of :func:`replan` (module docstring).

    Attributes:
        adjust_steps: how many of the next footsteps may move (0: none).
        step_weight: weight of a moved footstep's squared distance to its nominal position
            (m^-2), against the ZMP bounds' 1e3: with 100 a CoM pushed by 0.2 m/s in single
            support of ``talos_flat`` moves the next footstep by 0.17 m (0.20 m with 10, 0.06 m
            with 1000), and with no push the footsteps move by under 0.6 mm (``talos_fast_hold``;
            3.8 mm with 10): an unpushed replan reproduces the plan.
        max_step_length, max_back_step: reach forward and backward from the footstep before,
            along its heading (m).
        min_width, max_width: lateral reach, outward from the footstep before (m);
            ``min_width`` > 0 keeps the feet from crossing. With ``max_width`` 0.4 m, the
            step out after a 40 N s push of ``talos_flat`` to the right in mid single support
            was held at that bound (0.23 m out of its 0.17 m) and the robot fell at 5.33 s;
            with 0.5 m it steps 0.43 m wide, within the leg's reach, and walks on.
        reach_scale: the reach bounds' penalty weight relative to the ZMP bounds'.
        freeze_s: a touchdown less than this after the replan keeps its position (s).
        swing_speed: the swing in progress may move its touchdown by this much per second
            of swing left before ``freeze_s`` (m/s, per axis). With 1.5 and ``freeze_s``
            0.1 s, a 40 N s push in mid single support of ``talos_flat`` could move the
            landing footstep by 0.14 m at most, and the robot fell (docs/planner.md).
        blend_s: window over which the CoM joins the old reference (s).
        move_lead: a moved touchdown of the swing in progress is reached this fraction of
            the swing time left before touchdown, not at it (< 1), and ``move_lift_per_m``
            raises the foot meanwhile by this much per metre of horizontal move (m/m, at most
            the swing height ``h_lift``; :class:`planner.feet.SwingCorrection`). With 0 and
            0, a swing whose footstep moves 0.14 m forward 0.2 s before touchdown meets the
            ground 0.1 s early and 0.1 m short of it.
        pitch_slack_deg: a support foot's pitch stays within its eq. (19) limits (as the
            adjusted step lengths give them) widened by this (deg), where stage 1 leaves the
            ZMP beyond the eq. (20) range after a large push
            (:func:`planner.plan.support_limits`). Without it the foot follows the ZMP onto
            its toe up to the sole's tip: 45 deg within 0.1 s after a 40 N s forward push
            of ``talos_flat``, beyond the legs' joint speeds.
        prior_weight: weight (m^-2) that keeps each foot's ZMP relative to its foothold
            where it carries no weight (lift-off, touchdown) as the old plan had it: nothing
            else pins it there, and the foot's toe-off and heel-strike pitch follow it.
        vel_prior_weight: weight (s/m^2, per second of phase) that draws each loaded foot's ZMP
            velocity to the old plan's: a support foot's pitch rate follows it (eq. (17)).
        terminal_factor: factor of the terminal cost of a replan's stage 1 (over the
            scenario's ``terminal_weight``): with a push not yet absorbed, the terminal state
            and the ZMP bounds compete.
        min_final_s: a replan in the final double support (standing), or after the walk's
            end, gives the robot at least this long to come to rest (s): the walk's end comes
            later.
        anchor_landing: at a touchdown the anchor is the landing foot (the stance foot of the
            single support to come) rather than the foot with the larger planned weight (the
            trailing one). Off: replanning at touchdowns only with it gives a world-frame ZMP
            RMS of 15.2 mm on ``talos_fast_hold`` (14.6 with the lift-off replans).
        max_shift: a measured anchor foot further than this from the plan (m), rolled by
            more than ``max_roll_deg`` (deg) about its x axis, or pitched by more than
            ``max_pitch_deg`` (deg) is not standing as a foothold should: that replan keeps
            the plan's frame (no re-anchoring).
        anchor_turn: the re-anchoring also turns the old reference about the anchor foot by
            that foot's measured yaw less its footstep's (the walk goes on in the direction
            the robot now faces), when that difference is at least ``turn_min_deg`` (deg) and
            the old plan has the foot flat (a foot on its toe or heel spins about its
            contact: its yaw is no foothold's). Unpushed walks turn by up to 1.8 deg, which
            is left to the controller. Off by default: on ``benchmarks/push_recovery.py``'s
            96 pushes it survives 41 against 40, on ``scenarios/sweeps/pushes.toml``'s 40
            replanned pushes 30 against 31 (docs/planner.md).
        follow_moves: the walk moves with its moved footsteps
            (:class:`planner.com_zmp.FootstepFreedom` ``follow``): a free footstep is
            penalised for leaving its nominal step from the footstep before, and the later
            footsteps keep their nominal steps, so a robot pushed back goes on from where it
            stepped instead of catching up with its old footsteps in a longer step. Off, the
            footstep after a 0.12 m shorter one of ``talos_push_heeltoe`` (pushed back by
            40 N s in mid single support) is 0.11 m longer than planned, and the robot fell
            at 5.04 s; on, it takes the next steps and falls at 8.23 s, in its last ones. On
            ``benchmarks/push_recovery.py``'s 96 pushes it survives 47 against 43
            (docs/planner.md).
    """

    adjust_steps: int = 2
    step_weight: float = 100.0
    max_step_length: float = 0.8
    max_back_step: float = 0.3
    min_width: float = 0.15
    max_width: float = 0.5
    reach_scale: float = 1e3
    freeze_s: float = 0.05
    swing_speed: float = 3.0
    blend_s: float = 0.1
    move_lead: float = 0.3
    move_lift_per_m: float = 0.3
    pitch_slack_deg: float = 10.0
    prior_weight: float = 0.1
    vel_prior_weight: float = 1e-2
    terminal_factor: float = 10.0
    min_final_s: float = 0.5
    anchor_landing: bool = False
    max_shift: float = 0.15
    max_roll_deg: float = 5.0
    max_pitch_deg: float = 90.0
    anchor_turn: bool = False
    turn_min_deg: float = 2.0
    follow_moves: bool = True


@dataclass(frozen=True)
class MeasuredState:
    """What the robot measures at the replan time.

    Attributes:
        t: time (s).
        com_error, dcm_error: (2,) where the robot's CoM and its DCM (c + c' / omega,
            omega = sqrt(g / h)) are, horizontally, relative to the reference's taken
            relative to the measured support feet (m): the measured CoM minus the
            reference's moved by the weighted displacement of the support feet from their
            planned positions, as the controller compares them. The new plan's pendulum
            starts at the old reference's CoM and DCM moved by these, all moved with the
            anchor (``Replanned.motion``: a turn turns the errors too); zeros: the
            reference's own state.
        sole_pos: (2, 3) [right, left] measured sole-frame origins (m).
        sole_rot: (2, 3, 3) measured sole-frame orientations.
        contact: (right, left) whether each foot is measured in contact.
    """

    t: float
    com_error: np.ndarray
    dcm_error: np.ndarray
    sole_pos: np.ndarray
    sole_rot: np.ndarray
    contact: tuple[bool, bool]


@dataclass(frozen=True)
class Replanned:
    """The result of :func:`replan`.

    Attributes:
        plan: the new reference from ``t`` (world frame, measured).
        t: the replan time (s).
        motion: the rigid motion of the old reference onto the measured anchor (a
            translation, and with ``anchor_turn`` a turn about the anchor's footstep); the
            controller's kinematic world must move by the same.
        anchor: ``"right"``, ``"left"`` or None (no foot in contact: no motion).
        moved: (footstep index, dx, dy) of each footstep that the replan moved from the
            old plan's position (moved with the anchor) by more than 0.1 mm (m).
        free: the footsteps that were decision variables.
        time_s: wall time of the replan (s).
        converged: whether stage 1 converged.
        time_shift: how much earlier the rest of the walk comes (s; > 0 after an early
            touchdown).
    """

    plan: Plan
    t: float
    motion: GroundMotion
    anchor: str | None
    moved: tuple[tuple[int, float, float], ...]
    free: tuple[int, ...]
    time_s: float
    converged: bool
    time_shift: float = 0.0

    @property
    def shift(self) -> np.ndarray:
        """(3,) the re-anchoring's translation (m, z = 0)."""
        return self.motion.shift


def footbase(sole: SoleProfile, pos: ArrayLike, rot: ArrayLike) -> np.ndarray:
    """(3,) footbase (x, y on the ground, yaw) of a sole frame at ``pos`` (3,), ``rot`` (3, 3).

    Inverts eq. (14): the footbase is the sole-frame origin minus R_z(yaw) [p''_x, 0, p''_z]
    with p''(d) at the contact coordinate d = phi^-1(pitch) of the frame's pitch.
    """
    pos = np.asarray(pos, dtype=float)
    R = np.asarray(rot, dtype=float)
    yaw = math.atan2(R[1, 0], R[0, 0])
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    off = sole.foot_offset(sole.phi_inv(pitch))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([pos[0] - c * off[0], pos[1] - s * off[0], yaw])


def cut_phases(
    phases: tuple[Phase, ...], t0: float, min_final_s: float = 0.0
) -> tuple[tuple[Phase, ...], int]:
    """The phases from ``t0`` (the one holding t0 cut there, its weights interpolated) and
    the index of the first in ``phases``. When t0 is in the last phase (the final double
    support, standing) or after it, that phase lasts at least ``min_final_s`` from t0."""
    k0 = int(phase_index(phases, np.array(t0)))
    if phases[k0].t_end - t0 < MIN_PHASE_LEFT_S and k0 + 1 < len(phases):
        k0 += 1  # at the end of a phase (rounding): the next one starts now
    ph = phases[k0]
    if k0 == len(phases) - 1 and ph.t_end - t0 < min_final_s:
        ph = replace(ph, duration=float(t0 + min_final_s - ph.t_start))
    left = ph.t_end - t0
    if left < MIN_PHASE_LEFT_S or t0 < ph.t_start - MIN_PHASE_LEFT_S:
        raise PlannerError(f"replan at t = {t0:.4f} s: not inside a phase with time left")
    if t0 != ph.t_start:
        w_r, _ = ph.weights(t0)
        ph = replace(ph, t_start=float(t0), duration=float(left), w_r_start=float(w_r))
    return (ph, *phases[k0 + 1 :]), k0


def touchdown_phases(phases: tuple[Phase, ...], t0: float) -> tuple[tuple[Phase, ...], int, float]:
    """The phases after the single support holding ``t0``, the double support that follows it
    starting at t0, it and the later phases earlier by what was left of the single support
    (the walk ends as much earlier: stretching its final double support instead leaves the
    pendulum a long phase to diverge in when a push has not been absorbed). Returns the
    phases, the index (in ``phases``) of that double support, and how much earlier (s)."""
    k = int(phase_index(phases, np.array(t0)))
    if phases[k].kind == "D" or k + 1 >= len(phases):
        raise PlannerError(f"touchdown replan at t = {t0:.4f} s: not in a single support")
    lead = phases[k].t_end - t0
    out = [replace(q, t_start=q.t_start - lead) for q in phases[k + 1 :]]
    out[0] = replace(out[0], t_start=float(t0))
    return tuple(out), k + 1, float(lead)


def _anchor(
    sample: PlanSample, state: MeasuredState, phase: Phase, landed: int | None = None
) -> int | None:
    """Index of the anchor foot (module docstring), or None. ``landed``: the foot that has
    just touched down (a touchdown replan), the anchor when measured in contact."""
    if landed is not None and state.contact[landed]:
        return landed
    best, weight = None, -1.0
    for i in range(2):
        in_plan = phase.contact_r if i == 0 else phase.contact_l
        w = sample.w_r if i == 0 else sample.w_l
        if in_plan and state.contact[i] and w > weight:
            best, weight = i, w
    return best


def _unloaded_prior(current: Plan, phases: tuple[Phase, ...], k0: int) -> np.ndarray:
    """(N+1, 2, 2) each foot's ZMP relative to its foothold in the old plan at the knots of
    ``phases`` (knot k is the old plan's knot k0 + k) where the foot carries no weight; NaN
    elsewhere (and at knot 0)."""
    cz = current.com_zmp
    N = len(phases)
    out = np.full((N + 1, 2, 2), np.nan)
    xy = np.array([[f.x, f.y] for f in current.footsteps])
    w = np.array([[q.w_r_start, q.w_l_start] for q in phases] + [[phases[-1].w_r_end,
                  phases[-1].w_l_end]])  # fmt: skip
    for k in range(1, N + 1):
        ko = k0 + k
        for i in range(2):
            if w[k, i] == 0.0:
                zmp = cz.x[ko, 6 + 3 * i : 8 + 3 * i]
                out[k, i] = zmp - xy[cz.bounds.foothold[ko, i]]
    return out


def replan(
    current: Plan,
    state: MeasuredState,
    params: ReplanParams | None = None,
    touchdown: bool = False,
) -> Replanned:
    """Plan again from the measured state (module docstring).

    ``touchdown``: the swing foot of the single support in progress has touched the ground
    (measured) before its planned touchdown: the single support ends now, the swing foot's
    footstep is where it is measured, the double support that followed it starts now and the
    later phases come earlier by as much (``Replanned.time_shift``: :func:`touchdown_phases`).

    Raises:
        PlannerError: t outside the plan's phases, or with less than ``MIN_PHASE_LEFT_S``
            left in its phase; ``touchdown`` outside a single support.
    """
    p = params or ReplanParams()
    t_wall = time.perf_counter()
    t0 = float(state.t)
    sc = current.scenario
    sole = current.sole
    old = current.sample(t0)
    lead = 0.0
    landed: int | None = None
    if touchdown:
        phases, k0, lead = touchdown_phases(current.phases, t0)
        landed = current.phases[k0 - 1].swing_to
    else:
        phases, k0 = cut_phases(current.phases, t0, p.min_final_s)
    first = phases[0]

    # frame: the anchor foot where it is measured
    # at a touchdown (a double support starting now) the anchor is the landing foot: the
    # stance foot of the single support to come
    just_landed = None
    at_start = abs(current.phases[k0].t_start - t0) < 2 * MIN_PHASE_LEFT_S
    if p.anchor_landing and first.kind == "D" and at_start and k0 > 0:
        swing = current.phases[k0 - 1].swing_foot if landed is None else None
        if swing is not None:
            just_landed = FOOTS.index(swing)
    if landed is not None and p.anchor_landing:
        just_landed = FOOTS.index(current.footsteps[landed].foot)
    a = _anchor(old, state, first, just_landed)
    motion = GroundMotion()
    if a is not None:
        j = first.foothold(FOOTS[a])
        R = np.asarray(state.sole_rot[a], dtype=float)
        meas = footbase(sole, state.sole_pos[a], R)
        f = current.footsteps[j]
        shift = np.array([meas[0] - f.x, meas[1] - f.y, 0.0])
        roll = math.degrees(math.asin(min(1.0, abs(float(R[2, 1])))))  # sole y axis vs ground
        pitch = math.degrees(math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0])))
        yaw = wrap_angle(float(meas[2]) - f.yaw)
        planned_pitch = old.pitch_r if a == 0 else old.pitch_l
        flat = abs(planned_pitch) <= 1e-3  # rad
        if not (p.anchor_turn and flat and abs(math.degrees(yaw)) >= p.turn_min_deg):
            yaw = 0.0
        if (
            math.hypot(shift[0], shift[1]) > p.max_shift
            or roll > p.max_roll_deg
            or abs(pitch) > p.max_pitch_deg
        ):
            a = None
        else:
            motion = GroundMotion(shift, yaw, np.array([f.x, f.y, 0.0]))

    # footsteps (and the free ones' nominal positions): the old plan's, moved
    land_t = {q.swing_to: q.t_end for q in phases if q.swing_to is not None}
    upcoming = sorted(land_t)
    free = tuple(j for j in upcoming if land_t[j] >= t0 + p.freeze_s)[: max(p.adjust_steps, 0)]
    steps = tuple(motion.footstep(f) for f in current.footsteps)
    nominal = steps
    if landed is not None:  # the early touchdown: the footstep is where the foot is
        i = FOOTS.index(steps[landed].foot)
        fb = footbase(sole, state.sole_pos[i], state.sole_rot[i])
        steps = tuple(replace(f, x=fb[0], y=fb[1]) if j == landed else f
                      for j, f in enumerate(steps))  # fmt: skip
    boxes = {}
    if first.swing_to is not None and first.swing_to in free:
        j = first.swing_to
        f = current.footsteps[j]
        half = p.swing_speed * max(first.t_end - t0 - p.freeze_s, 0.0)
        boxes[j] = (motion.point(np.array([f.x, f.y])), np.array([half, half]))
    freedom = FootstepFreedom(
        free,
        p.step_weight,
        p.max_step_length,
        p.max_back_step,
        p.min_width,
        p.max_width,
        p.reach_scale,
        boxes,
        p.follow_moves,
    )

    # the pendulum: the old reference's state without the whole-body offset, and the
    # measured CoM and DCM errors (taken relative to the reference translated with the
    # support feet, as the controller compares them), all moved with the anchor (a turn
    # turns them as it turns the footsteps and the CoM's join)
    com0, vel0 = motion.point(old.com[:2]), motion.vector(old.com_vel[:2])
    if current.com_offset is not None:
        dp, dv, _ = current.com_offset.at(np.array([t0]))
        com0, vel0 = com0 - motion.vector(dp[0, :2]), vel0 - motion.vector(dv[0, :2])
    omega = math.sqrt(G / current.com_height)
    e_c = motion.vector(np.asarray(state.com_error, dtype=float)[:2])
    e_x = motion.vector(np.asarray(state.dcm_error, dtype=float)[:2])
    zmp0 = motion.point(np.stack([old.zmp_r[:2], old.zmp_l[:2]]))
    if landed is not None:  # the landing foot's ZMP: where the old plan had it on landing
        i = FOOTS.index(steps[landed].foot)
        old_rel = current.com_zmp.x[k0, 6 + 3 * i : 8 + 3 * i] - np.array(
            [current.footsteps[landed].x, current.footsteps[landed].y]
        )
        zmp0[i] = np.array([steps[landed].x, steps[landed].y]) + motion.vector(old_rel)
    start = Stage1Start(
        com0 + e_c,
        vel0 + omega * (e_x - e_c),
        zmp0,
        motion.vector(_unloaded_prior(current, phases, k0)) if p.prior_weight > 0.0 else None,
        p.prior_weight,
        motion.vector(current.com_zmp.u[k0:].reshape(-1, 2, 3)[:, :, :2])
        if p.vel_prior_weight > 0
        else None,
        p.vel_prior_weight,
    )
    # warm start: the old plan's active eq. (11) bounds at the same knots
    active = None
    if current.com_zmp.active is not None:
        active = current.com_zmp.active[:, k0:].copy()
        active[:, 0] = False
    planner_settings = sc.planner
    stage1 = com_zmp_params(planner_settings)
    if p.terminal_factor != 1.0:
        stage1 = replace(stage1, terminal_weight=stage1.terminal_weight * p.terminal_factor)
    traj = solve_com_zmp_from(
        steps,
        phases,
        sole,
        stage1,
        planner_settings.com_height,
        start,
        freedom,
        active_start=active,
    )
    t1 = time.perf_counter()

    n = len(traj.phases)
    # the swing of the first phase as the old reference has it (asked mid-phase: at a
    # lift-off, t0 may round to the phase before)
    old_swing = None
    if first.swing_foot is not None:
        old_swing = current.feet.swing_at(0.5 * (t0 + first.t_end))
    d0, rate0 = current.feet.support_contact(t0)
    # a foot landing now joins the old swing's touchdown pitch rate (d rate = pitch rate /
    # dphi/dd; none where the sole is flat there)
    for i, (contact, d, rate) in enumerate(
        ((old.contact_r, old.d_r, old.pitch_rate_r), (old.contact_l, old.d_l, old.pitch_rate_l))
    ):
        if not contact:
            slope = float(sole.dphi_dd(d))
            d0[i] = d
            rate0[i] = rate / slope if abs(slope) > 1e-9 else np.nan
    feet = FootTrajectories(
        traj.footsteps,
        traj.phases,
        traj.t_knots,
        traj.x[:, 6:12].reshape(n + 1, 2, 3),
        traj.u.reshape(n, 2, 3),
        sole,
        planner_settings.h_lift,
        planner_settings.swing_pitch_order,
        planner_settings.support_blend_s,
        planner_settings.swing_ramp_fraction,
        first_swing=None if old_swing is None else old_swing.moved(motion),
        support_start=(d0, rate0, 0.5 * planner_settings.support_blend_s),
        d_limits=support_limits(
            sole, traj.footsteps, com_zmp_params(planner_settings), p.pitch_slack_deg
        ),
        swing_pivot_blend_s=planner_settings.swing_pivot_blend_s,
        move_lead=p.move_lead,
        move_lift_per_m=p.move_lift_per_m,
    )
    t2 = time.perf_counter()
    # the CoM join: old reference (moved) minus the new one, both with com_offset
    new = traj.evaluate(np.array([t0]))
    off_p = off_v = np.zeros(3)
    offset = current.com_offset
    if offset is not None:
        if lead or motion.yaw:
            offset = replace(
                offset, lead_s=offset.lead_s + lead, yaw_rad=offset.yaw_rad + motion.yaw
            )
        dp, dv, _ = offset.at(np.array([t0]))
        off_p, off_v = dp[0], dv[0]
    dpos = motion.point(old.com) - (new.com[0] + off_p)
    dvel = motion.vector(old.com_vel) - (new.com_vel[0] + off_v)
    dpos[2] = dvel[2] = 0.0
    blend = ComBlend(t0, p.blend_s, dpos, dvel) if p.blend_s > 0.0 else None
    plan = Plan(
        sc,
        traj,
        feet,
        t1 - t_wall,
        t2 - t1,
        current.sample_dt,
        offset,
        blend,
        current.phase_offset + k0,
    )
    moved = []
    for j in free:
        dx, dy = traj.footsteps[j].x - nominal[j].x, traj.footsteps[j].y - nominal[j].y
        if math.hypot(dx, dy) > 1e-4:
            moved.append((j, float(dx), float(dy)))
    return Replanned(
        plan,
        t0,
        motion,
        None if a is None else FOOTS[a],
        tuple(moved),
        free,
        time.perf_counter() - t_wall,
        traj.converged,
        lead,
    )


def plan_state(plan: Plan, t: float) -> MeasuredState:
    """The state the plan itself has at time t (no CoM error, the feet where the plan has
    them): replanning from it reproduces the plan (tests, benchmarks)."""
    ev = plan.evaluate(np.array([t]))
    return MeasuredState(
        float(t),
        np.zeros(2),
        np.zeros(2),
        np.stack([ev["foot_r_pos"][0], ev["foot_l_pos"][0]]),
        np.stack([ev["foot_r_rot"][0], ev["foot_l_rot"][0]]),
        (bool(ev["contact_r"][0]), bool(ev["contact_l"][0])),
    )


__all__ = [
    "MeasuredState",
    "ReplanParams",
    "Replanned",
    "cut_phases",
    "footbase",
    "plan_state",
    "replan",
]

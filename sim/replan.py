"""Replanning in the run loop: when the planner runs again, and what it is given.

:class:`LoopReplanner` decides at each tick whether to replan (:class:`ReplanSchedule`) and,
when it does, builds the planner's :class:`planner.replan.MeasuredState` from the simulated
robot as a robot would measure it: the DCM error from the whole-body CoM and its velocity
that the controller measures every tick (joint encoders, IMU, base state), the sole frames
from MuJoCo's sole sites, the feet's measured contact. The new plan replaces the
simulation's, and the controller's IK moves by the replan's re-anchoring (``motion``).

What the planner is given of the CoM: the measured CoM and DCM errors (the controller's
measured CoM minus the reference's taken relative to the measured support feet, as the
controller compares them), low-pass filtered over ``dcm_filter_s`` and shrunk by a deadband
(``com_deadband_m``, ``dcm_deadband_m``): the whole-body CoM's velocity carries a few
centimetres of DCM noise in normal walking, which replanning should not follow; a push
moves the DCM by decimetres.

A replan that fails (``PlannerError``) keeps the plan being tracked; failures are counted
and reported in the summary.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from planner.errors import PlannerError
from planner.footsteps import GroundMotion
from planner.lipm import G
from planner.replan import MeasuredState, Replanned, ReplanParams, replan

if TYPE_CHECKING:
    from planner.plan import Plan, PlanSample
    from sim.runner import Simulation


@dataclass(frozen=True)
class ReplanSchedule:
    """When the loop replans.

    Attributes:
        touchdown: at each planned touchdown (the start of a double support).
        liftoff: at each planned lift-off (the start of a single support).
        period_s: also every this much within single supports (0: off).
        dcm_error_m: also when the (filtered) measured DCM departs from the reference's by
            this much (horizontal, m; 0: off), at most every ``min_interval_s``.
        min_interval_s: shortest time between two replans other than at touchdown and
            lift-off (s); at least the CoM's join window, whose reference is not a pendulum's.
        early_touchdown_s: when the swing foot of a disturbed single support (one with a
            ``"dcm"`` replan, or the DCM error above ``dcm_error_m``) is measured on the
            ground in the second half of its swing, at least this long before its planned
            touchdown (s), the walk replans with the touchdown now
            (``planner.replan.replan(touchdown=True)``: later steps come earlier; 0: off).
            Undisturbed, an early heel contact is the controller's business (its early
            touchdown handling): in heel-to-toe walking the heel often lands a little early.
            Off by default: on ``benchmarks/push_recovery.py``'s 96 pushes 40 walks survive
            without it and 38 with 0.03 s (it loses a 10 N s and a 20 N s push and saves
            none), and on the 0.5 m heel-to-toe walk of ``scenarios/sweeps/pushes.toml`` a
            10 N s forward push in mid single support is survived only without it.
        dcm_freeze_s, late_dcm_error_m: no DCM replan in the last ``dcm_freeze_s`` (s) of a
            single support, unless the DCM error exceeds ``late_dcm_error_m`` (m); never in
            the planner's ``freeze_s`` (``planner.replan.ReplanParams``), where the landing
            footstep can no longer move. Unpushed, the fast walks' DCM errors pass
            ``dcm_error_m`` late in a swing, and replanning there costs ``talos_heeltoe_075``
            4 mm of ZMP RMS; after a 40 N s push, the replan 0.1 s before touchdown catches
            the DCM (docs/planner.md).
        dcm_in_dsp: the DCM error also replans in double support (the final one included).
        dcm_filter_s: time constant of the low-pass filter of the measured CoM and DCM
            errors (s).
        dcm_deadband_m, com_deadband_m: the DCM and CoM position errors given to the
            planner are the filtered ones shrunk by these (m): smaller errors are left to the
            controller's feedback (walking unpushed, they reach 31 and 23 mm in the 0.6-0.7 m
            steps of ``talos_push_heeltoe`` and ``talos_fast_hold``, 3 and 1 mm in
            ``talos_flat``).
    """

    touchdown: bool = True
    liftoff: bool = True
    period_s: float = 0.0
    dcm_error_m: float = 0.05
    min_interval_s: float = 0.1
    early_touchdown_s: float = 0.0
    dcm_freeze_s: float = 0.1
    late_dcm_error_m: float = 0.1
    dcm_in_dsp: bool = True
    dcm_filter_s: float = 0.02
    dcm_deadband_m: float = 0.035
    com_deadband_m: float = 0.025


def robot_schedule(robot: Any) -> ReplanSchedule:
    """:class:`ReplanSchedule` with ``robot``'s overrides (``RobotDescription.replan_schedule``);
    an unknown name is a ValueError that lists the fields."""
    known = {f.name for f in fields(ReplanSchedule)}
    bad = sorted(set(robot.replan_schedule) - known)
    if bad:
        raise ValueError(
            f"{robot.name}: replan_schedule: {', '.join(bad)} not allowed; "
            f"allowed: {', '.join(sorted(known))}"
        )
    return replace(ReplanSchedule(), **robot.replan_schedule)


@dataclass
class ReplanStats:
    """What the loop's replans did (summary field ``replan``)."""

    times_s: list[float] = field(default_factory=list)
    reasons: dict[str, int] = field(default_factory=dict)
    failures: int = 0
    last_error: str = ""
    shifts_m: list[float] = field(default_factory=list)
    #: footstep -> (dx, dy) from the scenario's position moved by the re-anchorings
    moved: dict[int, tuple[float, float]] = field(default_factory=dict)
    #: the largest move of a footstep by one replan, from where the plan before had it
    #: (moved with the re-anchoring) (m)
    replan_move_m: float = 0.0

    def summary(self, enabled: bool) -> dict[str, Any]:
        """The summary field ``replan`` (deterministic: the replans' wall times are in
        ``times_s``, for ``benchmarks/bench_replan.py``)."""
        moved = {j: math.hypot(dx, dy) for j, (dx, dy) in self.moved.items()}
        return {
            "enabled": enabled,
            "count": len(self.times_s),
            "reasons": dict(sorted(self.reasons.items())),
            "failures": self.failures,
            "shift_mm_max": 1e3 * max(self.shifts_m) if self.shifts_m else None,
            "footsteps_moved": len([j for j, d in moved.items() if d > 1e-3]),
            "footstep_move_m_max": max(moved.values()) if moved else 0.0,
            "replan_move_m_max": self.replan_move_m,
        }


class LoopReplanner:
    """Replanning for one :class:`sim.runner.Simulation` (module docstring).

    Args:
        sim: the simulation (its plan, models, controller, MuJoCo data).
        params: the planner's replanning settings.
        schedule: when to replan.
    """

    def __init__(
        self,
        sim: Simulation,
        params: ReplanParams | None = None,
        schedule: ReplanSchedule | None = None,
    ) -> None:
        self.sim = sim
        self.params = params or ReplanParams()
        self.schedule = sc = schedule or ReplanSchedule()
        self.stats = ReplanStats()
        dt = sim.dt
        plan = sim.plan
        self._timing(plan)
        self._freeze = int(round(self.params.freeze_s / dt))
        self._dcm_freeze = max(int(round(sc.dcm_freeze_s / dt)), self._freeze)
        self._late_e2 = sc.late_dcm_error_m**2
        self._e2 = 0.0  # the filtered DCM error's squared length (m^2)
        self._period = int(round(sc.period_s / dt)) if sc.period_s > 0.0 else 0
        self._min_gap = int(round(sc.min_interval_s / dt))
        self._early_min = int(round(sc.early_touchdown_s / dt)) if sc.early_touchdown_s else 0
        self._last = -(10**9)
        self._dcm_flag = False
        self._disturbed = -1  # lift-off tick of the single support of the last "dcm" replan
        self._omega = math.sqrt(G / plan.com_height)
        self._alpha = min(1.0, dt / sc.dcm_filter_s) if sc.dcm_filter_s > 0.0 else 1.0
        self.dcm_error = np.zeros(2)  # filtered measured minus reference DCM (m)
        self.com_error = np.zeros(2)  # ... and CoM position (m)
        #: the re-anchorings so far, as one motion (from the scenario's world to the plan's)
        self.world = GroundMotion()
        #: the last replan's result (None before the first)
        self.last: Replanned | None = None

    def _timing(self, plan: Plan) -> None:
        """Touchdown and lift-off ticks, and the single supports, of ``plan``'s phases; a
        table of the single support (index into ``_ssp``, or -1) of every tick."""
        dt, sc = self.sim.dt, self.schedule
        self._touchdown: set[int] = set()
        self._liftoff: set[int] = set()
        self._ssp: list[tuple[int, int, int]] = []  # [lift-off, touchdown) ticks, swing foot
        self._end = int(round(plan.duration / dt)) - 1
        self._ssp_at = np.full(max(self._end + 2, 1), -1, dtype=np.int64)
        for ph in plan.phases:
            if ph.kind == "D":
                continue
            k0, k1 = int(round(ph.t_start / dt)), int(round(ph.t_end / dt))
            self._ssp_at[max(k0, 0) : max(k1, 0)] = len(self._ssp)
            self._ssp.append((k0, k1, 0 if ph.swing_foot == "right" else 1))
            if sc.liftoff:
                self._liftoff.add(k0)
            if sc.touchdown:
                self._touchdown.add(k1)

    def _in_ssp(self, k: int) -> tuple[int, int, int] | None:
        i = int(self._ssp_at[k]) if 0 <= k < self._ssp_at.size else -1
        return self._ssp[i] if i >= 0 else None

    def due(self, k: int) -> str | None:
        """Why tick k replans (``"touchdown"``, ``"liftoff"``, ``"early touchdown"``,
        ``"period"``, ``"dcm"``), or None."""
        if k <= 0:
            return None
        if k >= self._end:  # standing after the walk: only a large DCM error replans
            if self._dcm_flag and k - self._last >= self._min_gap:
                return "dcm"
            return None
        if k in self._touchdown:
            return "touchdown"
        if k in self._liftoff:
            return "liftoff"
        ssp = self._in_ssp(k)
        if ssp is None:  # double support: only a large DCM error replans
            if self._dcm_flag and self.schedule.dcm_in_dsp and k - self._last >= self._min_gap:
                return "dcm"
            return None
        k0, k1, swing = ssp
        contact = self.sim._contact_meas
        if (
            self._early_min
            and contact is not None
            and contact[swing]
            and k1 - k >= self._early_min
            and 2 * (k - k0) >= k1 - k0
            and (self._dcm_flag or self._disturbed == k0)
        ):
            return "early touchdown"
        late = k >= k1 - self._dcm_freeze and not (
            k < k1 - self._freeze and self._e2 > self._late_e2
        )
        if late or k - self._last < self._min_gap:
            return None
        if self._dcm_flag:
            return "dcm"
        if self._period and (k - ssp[0]) % self._period == 0:
            return "period"
        return None

    def watch(self, sample: PlanSample, com: np.ndarray, com_vel: np.ndarray) -> None:
        """After a tick's controller step: filter the measured CoM and DCM errors (``com``,
        ``com_vel``: the controller's measured CoM; the reference taken relative to the
        measured support feet, as the controller does) and flag a replan when the DCM's is
        large."""
        xpos = self.sim._site_arrays[1]
        r, l_ = self.sim._site_ids
        e2 = _filter_errors(
            self.dcm_error, self.com_error, com, com_vel, sample.com, sample.com_vel,
            xpos[r], xpos[l_], sample.foot_r_pos, sample.foot_l_pos, sample.w_r, sample.w_l,
            self._omega, self._alpha,
        )  # fmt: skip
        lim = self.schedule.dcm_error_m
        self._dcm_flag = lim > 0.0 and e2 > lim * lim
        self._e2 = e2

    def measured_state(self, t: float) -> MeasuredState:
        """The planner's view of the robot at time t (module docstring)."""
        sim, sc = self.sim, self.schedule
        xmat, xpos = sim._site_arrays
        ids = sim._site_ids
        pos = np.stack([xpos[i] for i in ids])
        rot = np.stack([xmat[i].reshape(3, 3) for i in ids])
        contact = sim._contact_meas or (True, True)
        return MeasuredState(
            t,
            _shrink(self.com_error, sc.com_deadband_m),
            _shrink(self.dcm_error, sc.dcm_deadband_m),
            pos,
            rot,
            (bool(contact[0]), bool(contact[1])),
        )

    def run(self, k: int, reason: str) -> Replanned | None:
        """Replan at tick k: the new plan goes to the simulation, the IK moves with the
        re-anchoring. Returns the result (None when the planner failed)."""
        sim = self.sim
        t = k * sim.dt
        wall = time.perf_counter()
        try:
            early = reason == "early touchdown"
            r = replan(sim.plan, self.measured_state(t), self.params, touchdown=early)
        except PlannerError as exc:
            self.stats.failures += 1
            self.stats.last_error = str(exc)
            self._last = k
            return None
        sim.plan = r.plan
        sim.controller.move_world(r.motion)
        self.last = r
        st = self.stats
        st.times_s.append(time.perf_counter() - wall)
        st.reasons[reason] = st.reasons.get(reason, 0) + 1
        st.shifts_m.append(float(np.hypot(r.shift[0], r.shift[1])))
        self.world = self.world.then(r.motion)
        # the filtered errors turn with the reference
        self.dcm_error[:] = r.motion.vector(self.dcm_error)
        self.com_error[:] = r.motion.vector(self.com_error)
        for _, dx, dy in r.moved:
            st.replan_move_m = max(st.replan_move_m, math.hypot(dx, dy))
        for j in r.free:  # from the scenario's footstep, moved by the re-anchorings
            f, f0 = r.plan.footsteps[j], r.plan.scenario.footsteps[j]
            x0, y0 = self.world.point(np.array([f0.x, f0.y]))
            st.moved[j] = (f.x - x0, f.y - y0)
        self._last = k
        self._dcm_flag = False
        if reason == "dcm":
            ssp = self._in_ssp(k)
            self._disturbed = ssp[0] if ssp is not None else -1
        if reason == "early touchdown" or r.time_shift:
            self._timing(r.plan)
        elif r.plan.duration > self._end * sim.dt:
            self._end = int(round(r.plan.duration / sim.dt)) - 1
        # the new reference starts at the measured state (less the deadbands)
        self.dcm_error -= _shrink(self.dcm_error, self.schedule.dcm_deadband_m)
        self.com_error -= _shrink(self.com_error, self.schedule.com_deadband_m)
        return r


@njit(cache=True)
def _filter_errors(e, c, com, com_vel, com_ref, com_vel_ref, pr, pl, pr_ref, pl_ref, wr, wl, w, a):
    """One tick of :meth:`LoopReplanner.watch`: the CoM (``c``) and DCM (``e``) errors (2,),
    measured minus reference relative to the measured support feet (weights ``wr``, ``wl``
    of the sole positions' offsets from the reference's), low-pass filtered with gain ``a``
    in place; returns the DCM error's squared length."""
    for i in range(2):
        feet = wr * (pr[i] - pr_ref[i]) + wl * (pl[i] - pl_ref[i])
        dp = com[i] - com_ref[i] - feet
        c[i] += a * (dp - c[i])
        e[i] += a * (dp + (com_vel[i] - com_vel_ref[i]) / w - e[i])
    return e[0] * e[0] + e[1] * e[1]


def _shrink(e: np.ndarray, band: float) -> np.ndarray:
    """(2,) ``e`` shortened by ``band`` (zero if shorter)."""
    n = math.hypot(e[0], e[1])
    return e * (1.0 - band / n) if n > band else np.zeros(2)

"""The walking plan: both stages of the pattern generator behind one object.

``plan(scenario)`` runs stage 1 (CoM and per-foot ZMP, Section 3.2, ``planner.com_zmp``) and
stage 2 (foot trajectories, Section 3.3, ``planner.feet``) and returns a :class:`Plan`:

- ``Plan.sample(t) -> PlanSample``: the reference at one time (the controller calls it every
  1 ms); ``Plan.evaluate(t)``: the same fields as arrays for any array of times;
- ``Plan.to_arrays(dt)``: the npz arrays of ``heeltoe plan --out``;
- ``Plan.gait_table()``: per footstep, heel strike, toe-off and when the heel comes off.

``sample`` is exact at every t. To be fast it reads a table of ``evaluate`` on the grid
t = i * ``sample_dt`` (1 ms), computed in chunks of ``CHUNK`` points on first use (a
replanned plan evaluates only what is sampled): a time within 1e-9 s of a grid point
returns that row (the pose moves by < 1e-8 m in 1e-9 s); any other time is evaluated.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from planner.blend import fade
from planner.bounds import pitch_limits
from planner.com_zmp import ComZmpParams, ComZmpTrajectory, solve_com_zmp
from planner.feet import FootTrajectories, yaw_pitch_quat
from planner.footsteps import FOOTS, Footstep, GroundMotion, step_lengths
from planner.phases import Phase, make_phases
from planner.scenario import Scenario, com_zmp_params
from planner.sole import SoleProfile

#: Grid of the table behind :meth:`Plan.sample` (s) and the snap tolerance (s).
SAMPLE_DT = 1e-3
SNAP_TOL = 1e-9
#: The table is evaluated in chunks of this many grid points, each on first use.
CHUNK = 250

#: Keys of :meth:`Plan.to_arrays` (the npz of ``heeltoe plan --out``).
NPZ_KEYS = (
    "t", "com", "com_vel", "zmp", "zmp_r", "zmp_l", "w_r", "w_l", "foot_r_pos", "foot_l_pos",
    "foot_r_quat", "foot_l_quat", "pitch_r", "pitch_l", "contact_r", "contact_l", "phase",
    "com_height",
)  # fmt: skip

_KINDS = np.array(["D", "R", "L"])


@dataclass(frozen=True, slots=True, eq=False)
class PlanSample:
    """The reference at time t, world frame (docs/architecture.md).

    Attributes:
        t: time (s); phase: ``"D"``, ``"R"`` or ``"L"``; phase_index: k.
        com, com_vel, com_acc: (3,) CoM position (m), velocity, acceleration.
        zmp, zmp_r, zmp_l: (3,) total and per-foot ZMP (m), z = 0.
        w_r, w_l: weight ratios, w_r + w_l = 1.
        foot_r_pos, foot_r_rot, foot_r_quat: (3,), (3, 3), (4,) wxyz pose of the right SOLE
            FRAME (origin on the sole at the middle of the flat section, z up).
        foot_r_vel, foot_r_angvel: (3,) its world linear (m/s) and angular (rad/s) velocity.
        pitch_r, pitch_rate_r: pitch phi (rad, + on the toe) and its rate (rad/s).
        d_r: contact coordinate on the sole (m); eq. (17) for a support foot.
        contact_r: the right foot is a support foot. ``*_l``: the same for the left foot.
    """

    t: float
    phase: str
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    zmp_r: np.ndarray
    zmp_l: np.ndarray
    w_r: float
    w_l: float
    foot_r_pos: np.ndarray
    foot_r_rot: np.ndarray
    foot_r_vel: np.ndarray
    foot_r_angvel: np.ndarray
    foot_l_pos: np.ndarray
    foot_l_rot: np.ndarray
    foot_l_vel: np.ndarray
    foot_l_angvel: np.ndarray
    pitch_r: float
    pitch_l: float
    contact_r: bool
    contact_l: bool
    foot_r_quat: np.ndarray
    foot_l_quat: np.ndarray
    pitch_rate_r: float
    pitch_rate_l: float
    d_r: float
    d_l: float
    phase_index: int


_SCALARS = ("w_r", "w_l", "pitch_r", "pitch_l", "pitch_rate_r", "pitch_rate_l", "d_r", "d_l")
_SCALAR_KEYS = ("phase", "phase_index", "contact_r", "contact_l", *_SCALARS)
#: Slot setters of the frozen PlanSample, used by the fast path of Plan.sample.
_SETTERS = {name: getattr(PlanSample, name).__set__ for name in PlanSample.__slots__}
_SCALAR_SET = [(_SETTERS[k], j) for j, k in enumerate(_SCALAR_KEYS)]


@dataclass(frozen=True)
class ComOffset:
    """A correction added to the plan's CoM, sampled on a uniform grid from t = 0.

    Made by :func:`control.dynamics_filter.filter_plan` (whole-body dynamics the LIPM leaves
    out); the planner only adds it. Between grid points the offsets are interpolated
    linearly; outside the grid they are held.

    Attributes:
        dt: grid step (s).
        pos, vel, acc: (N, 3) offsets of the CoM position (m), velocity (m/s) and
            acceleration (m/s^2).
        lead_s: the offsets are read ``lead_s`` later than asked (s): a replanned walk whose
            touchdown came that much early follows the motion the offsets were made for.
        yaw_rad: the offsets are turned by this about z: a replanned walk re-anchored on a
            turned foot (``planner.replan``) turned its reference by as much.
    """

    dt: float
    pos: np.ndarray
    vel: np.ndarray
    acc: np.ndarray
    lead_s: float = 0.0
    yaw_rad: float = 0.0

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos, vel, acc), each of shape t.shape + (3,), at times ``t`` (s)."""
        t = np.asarray(t, dtype=float) + self.lead_s
        n = len(self.pos)
        x = np.clip(t / self.dt, 0.0, n - 1)
        i0 = np.minimum(np.floor(x).astype(int), max(n - 2, 0))
        i1 = np.minimum(i0 + 1, n - 1)
        a = (x - i0)[..., None]
        pos, vel, acc = ((1.0 - a) * v[i0] + a * v[i1] for v in (self.pos, self.vel, self.acc))
        if not self.yaw_rad:
            return pos, vel, acc
        turn = GroundMotion(yaw=self.yaw_rad)
        return turn.vector(pos), turn.vector(vel), turn.vector(acc)


@dataclass(frozen=True)
class ComBlend:
    """A correction added to a replanned plan's CoM from ``t_start`` over ``window_s``, so
    that the CoM reference joins the one it replaces continuously (``planner.replan``).

    The correction starts with ``dpos`` (3,) (m) and ``dvel`` (3,) (m/s) and fades to zero
    with zero rate and acceleration (:func:`planner.blend.fade`).
    """

    t_start: float
    window_s: float
    dpos: np.ndarray
    dvel: np.ndarray

    def at(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pos, vel, acc), each of shape t.shape + (3,), at times ``t`` (s); zero before
        ``t_start`` and after the window."""
        t = np.asarray(t, dtype=float)
        w = self.window_s
        H0, dH0, ddH0, H1, dH1, ddH1 = fade((t - self.t_start) / w)
        on = (t >= self.t_start)[..., None]
        e0, e1 = self.dpos, self.dvel
        pos = e0 * H0[..., None] + e1 * (w * H1)[..., None]
        vel = e0 * (dH0 / w)[..., None] + e1 * dH1[..., None]
        acc = e0 * (ddH0 / w**2)[..., None] + e1 * (ddH1 / w)[..., None]
        pos, vel, acc = (np.where(on, x, 0.0) for x in (pos, vel, acc))
        return pos, vel, acc


@dataclass(frozen=True)
class GaitRow:
    """One support of one foot (footsteps 2 .. n-3, the ones both landed on and left).

    Attributes:
        footstep: global footstep index; foot: its foot.
        step_length: l_s of eq. (18), to the next footstep (m).
        heel_strike_deg: pitch at touchdown (deg, <= 0 heel first).
        toe_off_deg: pitch at lift-off (deg, >= 0 toe first).
        max_loaded_pitch_deg: largest pitch while the foot carries weight (deg).
        heel_off: ``"flat"`` (no heel-off while loaded), ``"SSP"`` or ``"DSP"`` (the phase in
            which the heel first comes off while the foot carries weight).
    """

    footstep: int
    foot: str
    step_length: float
    heel_strike_deg: float
    toe_off_deg: float
    max_loaded_pitch_deg: float
    heel_off: str


class Plan:
    """Both stages of the plan of one scenario (see the module docstring).

    Attributes:
        scenario: the scenario; footsteps, phases, sole: its walk and sole.
        com_zmp: the stage-1 result; feet: the stage-2 trajectories.
        duration: plan length (s); com_height: h (m).
        stage1_time_s, stage2_time_s: wall-clock time of each stage when planned.
        com_offset: correction added to the CoM (:class:`ComOffset`), or None.
        com_blend: a replanned plan's join to the plan it replaced (:class:`ComBlend`), or None.
        phase_offset: index of the first phase in the walk's phase sequence (a replanned
            plan's phases are a suffix of it); ``PlanSample.phase_index`` counts from the walk's
            first phase.
    """

    def __init__(
        self,
        scenario: Scenario,
        com_zmp: ComZmpTrajectory,
        feet: FootTrajectories,
        stage1_time_s: float = math.nan,
        stage2_time_s: float = math.nan,
        sample_dt: float = SAMPLE_DT,
        com_offset: ComOffset | None = None,
        com_blend: ComBlend | None = None,
        phase_offset: int = 0,
    ) -> None:
        self.scenario = scenario
        self.com_zmp = com_zmp
        self.feet = feet
        self.stage1_time_s = stage1_time_s
        self.stage2_time_s = stage2_time_s
        self.sample_dt = float(sample_dt)
        self.com_offset = com_offset
        self.com_blend = com_blend
        self.phase_offset = int(phase_offset)
        self._chunks: dict[int, tuple[list, list]] = {}
        self._n_grid = len(self._grid(self.sample_dt))

    def with_com_offset(self, offset: ComOffset | None) -> Plan:
        """The same plan with ``offset`` added to its CoM (ZMPs, weights and feet unchanged)."""
        return Plan(
            self.scenario,
            self.com_zmp,
            self.feet,
            self.stage1_time_s,
            self.stage2_time_s,
            self.sample_dt,
            offset,
            self.com_blend,
            self.phase_offset,
        )

    @property
    def t_start(self) -> float:
        """Start of the plan (s): 0, or the time a replanned plan was made."""
        return float(self.com_zmp.t_knots[0])

    @property
    def footsteps(self) -> tuple[Footstep, ...]:
        return self.com_zmp.footsteps

    @property
    def phases(self) -> tuple[Phase, ...]:
        return self.com_zmp.phases

    @property
    def sole(self) -> SoleProfile:
        return self.feet.sole

    @property
    def duration(self) -> float:
        return self.com_zmp.duration

    @property
    def com_height(self) -> float:
        return self.com_zmp.com_height

    @property
    def iterations(self) -> int:
        return self.com_zmp.iterations

    @property
    def converged(self) -> bool:
        return self.com_zmp.converged

    def evaluate(self, t: ArrayLike) -> dict[str, np.ndarray]:
        """All :class:`PlanSample` fields (except ``t``) as arrays over times ``t``, shape S.

        Vectors get a trailing (3,), rotations (3, 3), quaternions (4,); ``phase`` is a
        ``<U1`` array of D/R/L. Times are clipped to [t_start, duration].
        """
        t = np.asarray(t, dtype=float)
        c = self.com_zmp.evaluate(t)
        f = self.feet.evaluate(t)
        q = yaw_pitch_quat(f.yaw, f.pitch)
        kinds = np.array([{"D": 0, "R": 1, "L": 2}[p.kind] for p in self.phases])
        out = {
            "phase": _KINDS[kinds[c.phase]],
            "phase_index": c.phase + self.phase_offset,
            "com": c.com,
            "com_vel": c.com_vel,
            "com_acc": c.com_acc,
            "zmp": c.zmp,
            "zmp_r": c.zmp_r,
            "zmp_l": c.zmp_l,
            "w_r": c.w_r,
            "w_l": c.w_l,
        }
        if self.com_offset is not None:
            dp, dv, da = self.com_offset.at(np.clip(t, 0.0, self.duration))
            out["com"], out["com_vel"], out["com_acc"] = c.com + dp, c.com_vel + dv, c.com_acc + da
        if self.com_blend is not None:
            dp, dv, da = self.com_blend.at(t)
            out["com"], out["com_vel"], out["com_acc"] = (
                out["com"] + dp, out["com_vel"] + dv, out["com_acc"] + da
            )  # fmt: skip
        for i, s in enumerate("rl"):
            out[f"foot_{s}_pos"] = f.pos[..., i, :]
            out[f"foot_{s}_rot"] = f.rot[..., i, :, :]
            out[f"foot_{s}_quat"] = q[..., i, :]
            out[f"foot_{s}_vel"] = f.vel[..., i, :]
            out[f"foot_{s}_angvel"] = f.angvel[..., i, :]
            out[f"pitch_{s}"] = f.pitch[..., i]
            out[f"pitch_rate_{s}"] = f.pitch_rate[..., i]
            out[f"d_{s}"] = f.d[..., i]
            out[f"contact_{s}"] = f.contact[..., i]
        return out

    def _grid(self, dt: float) -> np.ndarray:
        n = int(math.floor(self.duration / dt + 1e-9)) + 1
        return np.arange(n) * dt

    def _chunk(self, c: int) -> tuple[list, list]:
        """Table rows of the grid indices [c CHUNK, (c + 1) CHUNK) (c = -1: the end of the
        plan, t = duration, also when it is off the grid): scalars as Python values per row,
        then the read-only arrays in the order of ``_vector_setters``."""
        got = self._chunks.get(c)
        if got is None:
            if c < 0:
                times = np.array([self.duration])
            else:
                times = np.arange(c * CHUNK, min((c + 1) * CHUNK, self._n_grid)) * self.sample_dt
            tab = self.evaluate(times)
            if self._vector_setters is None:
                self._vector_setters = [_SETTERS[k] for k in tab if k not in _SCALAR_KEYS]
            scalars = list(zip(*(tab[k].tolist() for k in _SCALAR_KEYS), strict=True))
            vectors = []
            for k, v in tab.items():
                if k not in _SCALAR_KEYS:
                    v = np.ascontiguousarray(v)
                    v.flags.writeable = False
                    vectors.append(v)
            got = self._chunks[c] = (scalars, vectors)
        return got

    _vector_setters: list | None = None

    def sample(self, t: float) -> PlanSample:
        """The reference at time ``t`` (s); the values are those at t clipped to
        [t_start, duration]."""
        t = float(t)
        tc = min(max(t, self.t_start), self.duration)
        if tc >= self.duration - SNAP_TOL:
            c, r, fast = -1, 0, True  # the end of the plan (also after it)
        else:
            i = round(tc / self.sample_dt)
            fast = i < self._n_grid and abs(tc - i * self.sample_dt) <= SNAP_TOL
            c, r = divmod(i, CHUNK)
        if fast:
            # fast path: fill the frozen slots directly from the table row
            scalars, vectors = self._chunk(c)
            out = object.__new__(PlanSample)
            _SETTERS["t"](out, t)
            row = scalars[r]
            for setter, j in _SCALAR_SET:
                setter(out, row[j])
            assert self._vector_setters is not None  # set by _chunk
            for setter, v in zip(self._vector_setters, vectors, strict=True):
                setter(out, v[r])
            return out
        ev = self.evaluate(np.array([tc]))
        kw = {k: v[0] for k, v in ev.items()}
        for k in ("phase", "phase_index", "contact_r", "contact_l", *_SCALARS):
            kw[k] = kw[k].item()
        return PlanSample(t=t, **kw)

    def to_arrays(self, dt: float = 1e-3) -> dict[str, np.ndarray]:
        """The plan sampled every ``dt`` from 0 to the duration, with the keys of NPZ_KEYS.

        Shapes: t, w_r, w_l, pitch_r, pitch_l (N,) float; com, com_vel, zmp, zmp_r, zmp_l,
        foot_r_pos, foot_l_pos (N, 3); foot_r_quat, foot_l_quat (N, 4) wxyz; contact_r,
        contact_l (N,) bool; phase (N,) ``<U1`` D/R/L; com_height a 0-d float array (m).
        """
        if not (math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"dt must be > 0 s, got {dt!r}")
        t = self._grid(dt)
        ev = self.evaluate(t)
        out = {"t": t}
        for key in NPZ_KEYS[1:-1]:
            out[key] = np.ascontiguousarray(ev[key])
        out["com_height"] = np.array(self.com_height)
        return out

    def supports(self) -> list[tuple[int, str, float, float]]:
        """``(footstep, foot, t_land, t_leave)`` of each footstep landed on and left (2..n-3)."""
        out: list[tuple[int, str, float, float]] = []
        for j in range(2, len(self.footsteps) - 2):
            foot = self.footsteps[j].foot
            land = next(p for p in self.phases if p.swing_to == j).t_end
            leave = next(p for p in self.phases if p.swing_foot == foot and p.foothold(foot) == j)
            out.append((j, foot, land, leave.t_start))
        return out

    def gait_table(self, dt: float = 1e-3, pitch_tol: float = 1e-4) -> list[GaitRow]:
        """Heel strike, toe-off and heel-off phase of each footstep that is landed on and left.

        A heel-off is the first time the pitch exceeds ``pitch_tol`` (rad) while the foot is in
        contact with weight above 1e-3 (NOTES.md: an unloaded foot's pitch does not count).
        """
        t = self._grid(dt)
        ev = self.evaluate(t)
        ls = step_lengths(self.footsteps)
        rows = []
        for j, foot, land, leave in self.supports():
            s = foot[0]
            inside = (t >= land) & (t <= leave)
            pitch = ev[f"pitch_{s}"]
            loaded = inside & (ev[f"w_{s}"] > 1e-3)
            a = self.feet.evaluate(np.array([land, leave]))
            i = FOOTS.index(foot)
            up = np.nonzero(loaded & (pitch > pitch_tol))[0]
            if len(up) == 0:
                kind = "flat"
            else:
                kind = "DSP" if ev["phase"][up[0]] == "D" else "SSP"
            rows.append(
                GaitRow(
                    j,
                    foot,
                    float(ls[j]),
                    math.degrees(a.pitch[0, i]),
                    math.degrees(a.pitch[1, i]),
                    math.degrees(float(pitch[loaded].max())) if loaded.any() else 0.0,
                    kind,
                )
            )
        return rows


def plan(scenario: Scenario, solver: str = "banded") -> Plan:
    """Plan a scenario: stage 1 (``solver`` "banded" or "dense") then stage 2.

    Raises:
        PlannerError: footsteps or parameters the planner cannot use. A stage-1 Gauss-Newton
            that did not converge is reported by ``Plan.converged`` (no exception).
    """
    sc = scenario
    t0 = time.perf_counter()
    tm = sc.timing
    phases = make_phases(sc.footsteps, tm.ssp, tm.dsp, tm.initial_dsp, tm.final_dsp)
    traj = solve_com_zmp(
        sc.footsteps, phases, sc.sole, com_zmp_params(sc.planner), sc.planner.com_height, solver
    )
    t1 = time.perf_counter()
    n = len(traj.phases)
    feet = FootTrajectories(
        traj.footsteps,
        traj.phases,
        traj.t_knots,
        traj.x[:, 6:12].reshape(n + 1, 2, 3),  # eq. (7): [p_com, v_com, p_zmp_r, p_zmp_l]
        traj.u.reshape(n, 2, 3),  # [v_zmp_r, v_zmp_l]
        sc.sole,
        sc.planner.h_lift,
        sc.planner.swing_pitch_order,
        sc.planner.support_blend_s,
        sc.planner.swing_ramp_fraction,
        d_limits=support_limits(sc.sole, traj.footsteps, com_zmp_params(sc.planner)),
        swing_pivot_blend_s=sc.planner.swing_pivot_blend_s,
    )
    t2 = time.perf_counter()
    return Plan(sc, traj, feet, t1 - t0, t2 - t1)


def support_limits(
    sole: SoleProfile, footsteps: tuple, params: ComZmpParams, slack_deg: float = math.inf
) -> np.ndarray:
    """(n, 2) the range a support foot's contact coordinate stays in
    (``FootTrajectories(d_limits)``), per footstep: the eq. (20) range of its eq. (19) pitch
    limits widened by ``slack_deg`` (deg) each way, within the sole's heel and toe arcs up to
    their tip pitch minus ``pitch_margin_deg`` (inf: those arcs). Stage 1 keeps the ZMP
    within the eq. (20) range; after a push too large for it, a foot may roll that much
    further towards its tips, not onto whatever pitch the ZMP asks."""
    m = math.radians(params.pitch_margin_deg)
    heel, toe = max(0.0, sole.max_pitch_heel - m), max(0.0, sole.max_pitch_toe - m)
    slack = math.radians(slack_deg)
    low, up = pitch_limits(
        footsteps,
        params.l_flat,
        params.k_heel_deg_per_m,
        params.k_toe_deg_per_m,
        sole,
        params.pitch_margin_deg,
    )
    low = np.maximum(low - slack, -heel)
    up = np.minimum(up + slack, toe)
    return np.stack([sole.phi_inv_heel(low), sole.phi_inv_toe(up)], -1).astype(float)

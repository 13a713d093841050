"""Stage 1 of the planner: CoM and per-foot ZMP trajectories, eqs. (11)-(13) (Section 3.2).

The problem over the N phases is

    minimise   J = 1/2 [ eps^2 sum_{k=1}^{N-1} |v_com,k|^2 + |p_com,N - p_com,f|^2 + |v_com,N|^2 ]
                   + 1/2 reg_zmp sum_{k=1}^{N} sum_i |p_zmp,i,k - p_foot,i,k|^2
                   + 1/2 reg_u sum_{k=0}^{N-1} tau_k sum_{i loaded in k} |v_zmp,i,k|^2
                   + 1/2 w_zmp |w_r,N p_zmp,r,N + w_l,N p_zmp,l,N - p_com,f|^2
                   + 1/2 W sum (violation of the eq. (11) bounds)^2
    subject to x_{k+1} = A_k x_k + B_k u_k + c_k    (eqs. (8)-(10), exact and linear)
               x_0 fixed,

eq. (12) (its terminal |v_com,N|^2 counted once) plus the bounds of eq. (11) as quadratic
penalties of weight ``W`` (the paper's treatment), a terminal ZMP term (ours: with the CoM
at rest over the target, the ZMP must be there too for it to stay at rest after t_f) and a
small regularisation. The regularisation is needed because the cost of eq. (12) does not
involve the ZMP of an unloaded foot (NOTES.md): ``reg_zmp`` pulls each foot's ZMP at every
knot towards the centre of the foothold it is bounded in, ``reg_u`` penalises the ZMP speed
of the loaded feet (a swing foot's ZMP velocity is fixed by its lift-off and landing points).
Both are small next to ``eps^2``; see ``ComZmpParams``.

p_foot,i,k is the foothold of foot i at knot k (``ZmpBounds.foothold``). The initial state
is the CoM at rest over the midpoint of footsteps 0 and 1 with each foot's ZMP at its
foothold centre; the target p_com,f is the midpoint of the last two footsteps.

The problem is a penalised LQ problem solved by ``planner.penalised_lq`` (Gauss-Newton on
the active penalties, exact line search, banded O(N) or dense KKT solve; states and inputs
are both unknowns, NOTES.md).

z decouples exactly (level ground, yaw rotates only x and y): the optimisation runs on x-y
(n = 8 states, m = 4 inputs per stage); z is filled in as CoM z = h, ZMP z = 0, and the full
12/6-dimensional trajectory satisfies ``planner.lipm.transition`` exactly.

Replanning (``solve_com_zmp_from``, used by ``planner.replan``) solves the same problem over
a suffix of the phases from a given initial state, and may make footholds decision
variables: the state then also holds each foot's foothold (x-y), x_k = [p_com, v_com, p_zmp_r,
p_zmp_l, p_foot_r, p_foot_l] (n = 12), held constant except at a touchdown, where the landing
foot's foothold becomes an input of the swing phase (free footstep) or the footstep's fixed
position (m = 6). The ZMP bounds lo <= R(yaw)^T (p_zmp - p_foot) <= hi stay linear (yaw is
kept), the terminal target is the midpoint of the last two footholds, and three terms join
the cost:
- ``step_weight`` |p_foot - p_nominal|^2 at each free footstep's touchdown, or with
  ``FootstepFreedom.follow`` the same of its step from the footstep before,
  |(p_foot - p_before) - (p_nominal - p_nominal,before)|^2, every later footstep then being
  its nominal step from the footstep before it (a linear transition of the foothold
  states);
- reach bounds, penalised with ``reach_scale`` times W: the footstep in the frame of the
  footstep before it (the other foot; eq. (18)'s heading) has forward distance within
  [-max_back_step, max_step_length] and lateral distance, outward, within [min_width,
  max_width] (min_width > 0: the feet never cross);
- a box around the current swing's landing point (how far the foot can still go).
The bounds of eq. (19)-(20) depend on the step lengths: the solve is repeated with bounds from
the adjusted footsteps until they move by less than 0.1 mm (``planner.replan`` documents the
rest).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from planner.bounds import ZmpBounds, zmp_bounds
from planner.errors import PlannerError
from planner.footsteps import FOOTS, Footstep, validate_footsteps
from planner.lipm import LipmSample, axis_matrices, evaluate, phase_arrays, time_constant
from planner.penalised_lq import SOLVERS, GaussNewtonResult, LqProblem, gauss_newton
from planner.phases import Phase
from planner.sole import SoleProfile

__all__ = [
    "SOLVERS", "ComZmpParams", "ComZmpSample", "ComZmpTrajectory", "FootstepFreedom",
    "Stage1Start", "solve_com_zmp", "solve_com_zmp_from",
]  # fmt: skip

# x-y state per knot: [p_com (2), v_com (2), p_zmp_r (2), p_zmp_l (2)] (+ [p_foot_r, p_foot_l])
_PC, _VC = slice(0, 2), slice(2, 4)
_FOOT = (slice(4, 6), slice(6, 8))
_HOLD = (slice(8, 10), slice(10, 12))  # foothold states of the replanning layout
# x-y input per phase: [v_zmp_r (2), v_zmp_l (2)] (+ [landing foothold (2)])
_LAND = slice(4, 6)


@dataclass(frozen=True)
class ComZmpParams:
    """Weights and limits of the stage-1 problem.

    Attributes:
        epsilon: eq. (12) weight of the CoM velocity stage cost relative to the terminal cost
            (the stage term is eps^2 |v_com,k|^2, s^2/m^2 relative to the terminal m^-2).
        terminal_zmp_weight: weight of |p_zmp,N - p_com,f|^2 (m^-2), not in eq. (12): with
            the CoM at rest over the target, the ZMP must be there too for the CoM to stay.
        terminal_weight: factor of eq. (12)'s terminal terms |p_com,N - p_com,f|^2 +
            |v_com,N|^2 (1: eq. (12)).
        penalty_weight: W, weight of the squared bound violations (m^-2).
        penalty_start: Gauss-Newton first converges with this softer weight, then continues
            with W from there (about a third fewer iterations on the paper walks); 0 = off.
        reg_u: weight of the time integral of each loaded foot's squared ZMP speed (s/m^2).
            Larger values make the ZMP of a loaded foot move less (shorter heel-to-toe
            roll, first lost on the decelerating steps: above about 2e-5 the 0.4 m
            decelerating step of the DSP 0.2 s paper walk loses its toe-off). In a scan of
            epsilon 0.003-0.1, reg_zmp 1e-6-1e-2, reg_u 1e-6-1e-2 at DSP 0.2 and 0.3 s the
            support heel always came off during single support, never first in double
            support (NOTES.md open question). With 1e-5 the banded and dense solutions
            agree to ~1e-8 m.
        reg_zmp: weight of |foot ZMP - foothold centre|^2 at every knot (m^-2).
        l_flat: eq. (19) step length below which the foot stays flat (m).
        k_heel_deg_per_m, k_toe_deg_per_m: eq. (19) pitch-limit rates (deg/m).
        pitch_margin_deg: the pitch limits are clipped to the sole tip pitch minus this (deg).
        zmp_margin_x: the ZMP x bounds used by the optimisation are this much inside the
            eq. (20) range, so that a penalty violation smaller than this stays inside (m).
        zmp_margin_y: the ZMP stays this far inside the sole's side edges (m).
        max_iterations: Gauss-Newton iteration limit.
    """

    epsilon: float = 0.01
    terminal_zmp_weight: float = 1.0
    terminal_weight: float = 1.0
    penalty_weight: float = 1e3
    penalty_start: float = 1e-3
    reg_u: float = 1e-5
    reg_zmp: float = 1e-6
    l_flat: float = 0.3
    k_heel_deg_per_m: float = 40.0
    k_toe_deg_per_m: float = 120.0
    pitch_margin_deg: float = 1.0
    zmp_margin_x: float = 0.002
    zmp_margin_y: float = 0.01
    max_iterations: int = 50


@dataclass(frozen=True)
class ComZmpSample(LipmSample):
    """:class:`planner.lipm.LipmSample` plus ``phase`` (...) int, the phase index at t."""

    phase: np.ndarray


@dataclass(frozen=True)
class ComZmpTrajectory:
    """Result of stage 1.

    Attributes:
        footsteps, phases: the inputs.
        bounds: the eq. (11) bounds used.
        com_height: h (m); T: sqrt(h/g) (s).
        x: (N+1, 12) states at the knots t_knots, eq. (7) order.
        u: (N, 6) inputs per phase.
        t_knots: (N+1,) knot times (s).
        iterations: Gauss-Newton iterations; cost: final penalised cost;
        converged: whether Gauss-Newton met its stopping rule; solver: linear solver used.
        active: (2, N+1, 4) [lo/hi, knot, foot x 2 + local axis] the eq. (11) bounds violated
            (penalised) at the solution: a replan's warm start.
    """

    footsteps: tuple[Footstep, ...]
    phases: tuple[Phase, ...]
    bounds: ZmpBounds
    com_height: float
    T: float
    x: np.ndarray
    u: np.ndarray
    t_knots: np.ndarray
    iterations: int
    cost: float
    converged: bool
    solver: str
    active: np.ndarray | None = None
    _phase_arrays: tuple[np.ndarray, np.ndarray, np.ndarray] = field(
        init=False, repr=False, compare=False
    )

    def __post_init__(self) -> None:
        object.__setattr__(self, "_phase_arrays", phase_arrays(self.phases))

    @property
    def duration(self) -> float:
        """t_f (s)."""
        return float(self.t_knots[-1])

    def evaluate(self, t: ArrayLike) -> ComZmpSample:
        """CoM, ZMPs and weights at times t (any shape), clipped to [t_0, duration] (t_0 = 0
        unless replanned)."""
        t = np.clip(np.asarray(t, dtype=float), self.t_knots[0], self.duration)
        # phase k holds t_k <= t < t_k+1 (right-continuous; t_f is in the last phase)
        k = np.clip(np.searchsorted(self.t_knots, t, side="right") - 1, 0, len(self.phases) - 1)
        tau, w0, w1 = self._phase_arrays
        s = evaluate(self.x[k], self.u[k], w0[k], w1[k], tau[k], t - self.t_knots[k], self.T)
        return ComZmpSample(**vars(s), phase=k)


@dataclass(frozen=True)
class Stage1Start:
    """The x-y initial state of a replanned stage 1 (eq. (7) without z).

    Attributes:
        com, com_vel: (2,) CoM position (m) and velocity (m/s).
        zmp: (2, 2) [foot, x-y] each foot's ZMP (m).
        zmp_prior: (N+1, 2, 2) [knot, foot, x-y] targets of each foot's ZMP relative to its
            foothold (NaN: none), penalised with ``prior_weight`` (m^-2): where a foot carries
            no weight (at its lift-off and touchdown) nothing else pins its ZMP, and with it
            the foot's pitch (eq. (17)); a replan keeps the previous plan's there.
        zmp_vel_prior: (N, 2, 2) [phase, foot, x-y] ZMP velocities that the loaded feet's
            are drawn to with ``vel_prior_weight`` (s/m^2, times the phase's duration, like
            ``reg_u``): the previous plan's. A support foot's pitch rate follows its ZMP
            speed (eq. (17)), so without it a replan that moves the ZMP fast in a short
            double support changes the landing foot's heel-strike rate, and with it the
            whole swing before it, by several rad/s.
    """

    com: np.ndarray
    com_vel: np.ndarray
    zmp: np.ndarray
    zmp_prior: np.ndarray | None = None
    prior_weight: float = 0.0
    zmp_vel_prior: np.ndarray | None = None
    vel_prior_weight: float = 0.0


@dataclass(frozen=True)
class FootstepFreedom:
    """Which footsteps a replanned stage 1 may move, and how far (module docstring); the
    replanner fills it from ``planner.replan.ReplanParams``, which holds the defaults.

    Attributes:
        free: global indices of the footsteps whose (x, y) are decision variables (their
            touchdown must lie in the phases planned; yaw is kept).
        step_weight: weight of |p - p_nominal|^2 (m^-2); the nominal positions are the
            footsteps given to the solve.
        max_step_length, max_back_step: forward reach from the footstep before (m).
        min_width, max_width: lateral distance, outward, from the footstep before (m).
        reach_scale: the reach bounds' penalty weight over W.
        landing_box: footstep index -> ((2,) centre, (2,) half-widths) world box its
            position must stay in (the swing foot's remaining reach).
        follow: the walk moves with its moved footsteps: each free footstep is penalised
            for leaving its nominal step from the footstep before (``step_weight``
            |(p_j - p_j-1) - (n_j - n_j-1)|^2) instead of its nominal position, and every
            later footstep is its nominal step from the footstep before it (a walk pushed
            back goes on from where it stepped, with its own step lengths, instead of
            catching up with its nominal footsteps).
    """

    free: tuple[int, ...]
    step_weight: float
    max_step_length: float
    max_back_step: float
    min_width: float
    max_width: float
    reach_scale: float
    landing_box: Mapping[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    follow: bool = False

    def followers(self, landed: Sequence[int]) -> tuple[int, ...]:
        """The footsteps among ``landed`` (touched down on in the phases planned) that
        follow the free ones: those after the first free one that are not free (none
        without ``follow``)."""
        if not self.follow or not self.free:
            return ()
        first = min(self.free)
        return tuple(sorted(j for j in landed if j > first and j not in self.free))

    def reach_box(self, foot: str) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (2,) of a ``foot`` footstep in the frame of the footstep before it."""
        if foot == "left":
            return (
                np.array([-self.max_back_step, self.min_width]),
                np.array([self.max_step_length, self.max_width]),
            )
        return (
            np.array([-self.max_back_step, -self.max_width]),
            np.array([self.max_step_length, -self.min_width]),
        )


def _landing_knots(phases: Sequence[Phase]) -> dict[int, tuple[int, int]]:
    """footstep index -> (knot of its touchdown, foot index) for the touchdowns in phases."""
    out = {}
    for k, ph in enumerate(phases):
        if ph.swing_to is not None:
            out[ph.swing_to] = (k + 1, FOOTS.index(ph.swing_foot))
    return out


def _axes(yaw: np.ndarray) -> np.ndarray:
    """(..., 2, 2) [local axis, world x-y]: the rows of R_z(yaw)^T."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


def _build_problem(
    footsteps: tuple[Footstep, ...],
    phases: tuple[Phase, ...],
    bounds: ZmpBounds,
    T: float,
    params: ComZmpParams,
    start: Stage1Start | None = None,
    freedom: FootstepFreedom | None = None,
) -> LqProblem:
    """The stage-1 problem (module docstring) as a :class:`planner.penalised_lq.LqProblem`.

    ``start`` None: the CoM at rest over the midpoint of footsteps 0 and 1, each foot's ZMP at
    its foothold. ``freedom`` with free footsteps: the replanning layout (n = 12, m = 6).
    """
    tau, w0, w1 = phase_arrays(phases)
    At, Bt = axis_matrices(tau, w0, w1, T)
    N = tau.shape[0]
    aug = freedom is not None and len(freedom.free) > 0
    n, m = (12, 6) if aug else (8, 4)
    eye2 = np.eye(2)
    A = np.zeros((N, n, n))
    B = np.zeros((N, n, m))
    c = np.zeros((N, n))
    A[:, :8, :8] = np.einsum("kij,ab->kiajb", At, eye2).reshape(N, 8, 8)
    B[:, :8, :4] = np.einsum("kij,ab->kiajb", Bt, eye2).reshape(N, 8, 4)

    fs_xy = np.array([[f.x, f.y] for f in footsteps])
    fs_yaw = np.array([f.yaw for f in footsteps])
    hold = bounds.foothold  # (N+1, 2)
    p_foot = fs_xy[hold]  # (N+1, 2, 2)
    g = _axes(fs_yaw[hold])  # (N+1, 2, 2, 2) [knot, foot, local axis, world x-y]
    free = set(freedom.free) if freedom is not None and aug else set()
    landings = _landing_knots(phases)
    follow = set(freedom.followers(tuple(landings))) if freedom is not None and aug else set()

    x0 = np.zeros(n)
    on0 = phases[0]
    if start is None:
        x0[_FOOT[0]] = fs_xy[on0.foothold_r]
        x0[_FOOT[1]] = fs_xy[on0.foothold_l]
        x0[_PC] = 0.5 * (fs_xy[0] + fs_xy[1])
    else:
        x0[_PC], x0[_VC] = start.com, start.com_vel
        x0[_FOOT[0]], x0[_FOOT[1]] = start.zmp[0], start.zmp[1]
    if aug:
        x0[_HOLD[0]] = fs_xy[on0.foothold_r]
        x0[_HOLD[1]] = fs_xy[on0.foothold_l]
        for k, ph in enumerate(phases):
            for i, foot in enumerate(FOOTS):
                if ph.swing_foot != foot:
                    A[k, _HOLD[i], _HOLD[i]] = eye2  # the foothold stays
                elif ph.swing_to in free:
                    B[k, _HOLD[i], _LAND] = eye2  # the landing point is an input
                elif ph.swing_to in follow:  # its nominal step from the other foot's
                    j = ph.swing_to
                    A[k, _HOLD[i], _HOLD[1 - i]] = eye2
                    c[k, _HOLD[i]] = fs_xy[j] - fs_xy[j - 1]
                else:
                    c[k, _HOLD[i]] = fs_xy[ph.swing_to]  # ... or the footstep's position

    # residual rows: 0-1 CoM velocity, 2-3 terminal CoM, 4-5 terminal ZMP, 6-9 reg_zmp,
    # 10-13 (replanning) the free footholds' distance to their nominal positions
    p = params
    prior = None if start is None else start.zmp_prior
    n_rows = (14 if aug else 10) + (4 if prior is not None else 0)
    S = np.zeros((N + 1, n_rows, n))
    s = np.zeros((N + 1, S.shape[1]))
    S[1:N, 0:2, _VC] = p.epsilon * eye2  # eq. (12) stage cost
    st = math.sqrt(p.terminal_weight)
    S[N, 0:2, _VC] = st * eye2  # eq. (12) terminal cost
    S[N, 2:4, _PC] = st * eye2
    w_final = np.array([phases[-1].w_r_end, phases[-1].w_l_end])
    sz = math.sqrt(p.terminal_zmp_weight)
    for i in range(2):  # terminal ZMP (weights w_final) over the target
        S[N, 4:6, _FOOT[i]] = sz * w_final[i] * eye2
    if aug:  # the target is the midpoint of the last two footholds
        for i in range(2):
            S[N, 2:4, _HOLD[i]] = -0.5 * st * eye2
            S[N, 4:6, _HOLD[i]] = -0.5 * sz * eye2
    else:
        p_final = 0.5 * (fs_xy[-1] + fs_xy[-2])
        s[N, 2:4] = st * p_final
        s[N, 4:6] = sz * p_final
    sr = math.sqrt(p.reg_zmp)
    for i in range(2):
        S[1:, 6 + 2 * i : 8 + 2 * i, _FOOT[i]] = sr * eye2
        if aug:
            S[1:, 6 + 2 * i : 8 + 2 * i, _HOLD[i]] = -sr * eye2
        else:
            s[1:, 6 + 2 * i : 8 + 2 * i] = sr * p_foot[1:, i]
    if aug:
        assert freedom is not None  # aug: freedom has free footsteps
        sw = math.sqrt(freedom.step_weight)
        for j in free:
            k, i = landings[j]
            S[k, 10 + 2 * i : 12 + 2 * i, _HOLD[i]] = sw * eye2
            s[k, 10 + 2 * i : 12 + 2 * i] = sw * fs_xy[j]
            if freedom.follow:  # its step from the other foot's foothold
                S[k, 10 + 2 * i : 12 + 2 * i, _HOLD[1 - i]] = -sw * eye2
                s[k, 10 + 2 * i : 12 + 2 * i] -= sw * fs_xy[j - 1]
    if prior is not None:  # last 4 rows: the prior of the ZMP relative to the foothold
        assert start is not None  # the prior is the start's
        sp = math.sqrt(start.prior_weight)
        r0 = n_rows - 4
        for k in range(1, N + 1):
            for i in range(2):
                if np.isnan(prior[k, i]).any():
                    continue
                rows = slice(r0 + 2 * i, r0 + 2 * i + 2)
                S[k, rows, _FOOT[i]] = sp * eye2
                if aug:
                    S[k, rows, _HOLD[i]] = -sp * eye2
                    s[k, rows] = sp * prior[k, i]
                else:
                    s[k, rows] = sp * (prior[k, i] + p_foot[k, i])

    # reg_u: integral of the squared ZMP speed of each loaded foot over the phase; a swing
    # foot's ZMP velocity is fixed by its lift-off and landing points, so it is left free.
    contact = np.array([[q.contact_r, q.contact_l] for q in phases], dtype=float)
    r_diag = np.ones((N, m))
    r_diag[:, :4] = np.repeat(p.reg_u * tau[:, None] * contact, 2, axis=1)
    u_ref = None
    vprior = None if start is None else start.zmp_vel_prior
    if vprior is not None and start is not None and start.vel_prior_weight > 0.0:
        wv = np.repeat(start.vel_prior_weight * tau[:, None] * contact, 2, axis=1)  # (N, 4)
        u_ref = np.zeros((N, m))
        total = r_diag[:, :4] + wv
        safe = np.where(total > 0.0, total, 1.0)
        u_ref[:, :4] = np.where(total > 0.0, wv * vprior.reshape(N, 4) / safe, 0.0)
        r_diag[:, :4] = total
    if aug:  # a free landing point has its cost on the state; elsewhere the input is unused
        for k, ph in enumerate(phases):
            if ph.swing_to in free:
                r_diag[k, 4:6] = 0.0

    # bound rows: 0-3 eq. (11) per foot and local axis; 4-5 reach; 6-7 landing box
    G = np.zeros((N + 1, 8 if aug else 4, n))
    lo = np.full((N + 1, G.shape[1]), -1.0)
    hi = np.full((N + 1, G.shape[1]), 1.0)
    scale = np.ones((N + 1, G.shape[1]))
    for i in range(2):
        for a in range(2):
            G[:, 2 * i + a, _FOOT[i]] = g[:, i, a]
            lo[:, 2 * i + a] = bounds.lo[:, i, a]
            hi[:, 2 * i + a] = bounds.hi[:, i, a]
            if aug:
                G[:, 2 * i + a, _HOLD[i]] = -g[:, i, a]
            else:
                shift = np.einsum("kw,kw->k", g[:, i, a], p_foot[:, i])
                lo[:, 2 * i + a] += shift
                hi[:, 2 * i + a] += shift
    if aug:
        assert freedom is not None  # aug: freedom has free footsteps
        for j, (k, i) in landings.items():
            if j not in free and j - 1 not in free:
                continue
            o = 1 - i
            ax = _axes(fs_yaw[j - 1])
            r_lo, r_hi = freedom.reach_box(FOOTS[i])
            for a in range(2):
                G[k, 4 + a, _HOLD[i]] = ax[a]
                G[k, 4 + a, _HOLD[o]] = -ax[a]
            lo[k, 4:6], hi[k, 4:6] = r_lo, r_hi
            scale[k, 4:6] = freedom.reach_scale
            if j in freedom.landing_box and j in free:
                centre, half = (np.asarray(v, dtype=float) for v in freedom.landing_box[j])
                G[k, 6:8, _HOLD[i]] = eye2
                lo[k, 6:8], hi[k, 6:8] = centre - half, centre + half
                scale[k, 6:8] = freedom.reach_scale
    return LqProblem(
        A, B, c, x0, S, s, r_diag, G, lo, hi, scale,
        p.penalty_weight, p.penalty_start, p.max_iterations, u_ref,
    )  # fmt: skip


def _trajectory(
    footsteps: tuple[Footstep, ...],
    phases: tuple[Phase, ...],
    bounds: ZmpBounds,
    com_height: float,
    T: float,
    prob: LqProblem,
    gn: GaussNewtonResult,
    solver: str,
) -> ComZmpTrajectory:
    """The 12/6-dimensional trajectory of eq. (7) from the x-y solution."""
    X, U = gn.X, gn.U
    N = len(phases)
    x = np.zeros((N + 1, 12))
    u = np.zeros((N, 6))
    for blk in range(4):  # [p_com, v_com, p_r, p_l]
        x[:, 3 * blk : 3 * blk + 2] = X[:, 2 * blk : 2 * blk + 2]
    x[:, 2] = com_height
    for blk in range(2):
        u[:, 3 * blk : 3 * blk + 2] = U[:, 2 * blk : 2 * blk + 2]
    t_knots = np.array([q.t_start for q in phases] + [phases[-1].t_end])
    return ComZmpTrajectory(
        footsteps, phases, bounds, float(com_height), T, x, u, t_knots,
        gn.iterations, float(gn.cost), bool(gn.converged), solver, gn.active(prob)[:, :, :4],
    )  # fmt: skip


def _check(steps, phases, com_height, solver) -> None:
    if solver not in SOLVERS:
        raise PlannerError(f"solver: {solver!r}; allowed: {', '.join(SOLVERS)}")
    if not (math.isfinite(com_height) and com_height > 0.0):
        raise PlannerError(f"com_height: {com_height!r}; must be a finite height > 0 m")
    if not phases or phases[-1].foothold_r >= len(steps) or phases[-1].foothold_l >= len(steps):
        raise PlannerError(
            f"phases: {len(phases)} phases do not match {len(steps)} footsteps; "
            "use planner.phases.make_phases"
        )


def solve_com_zmp(
    footsteps: Sequence[Footstep],
    phases: Sequence[Phase],
    sole: SoleProfile,
    params: ComZmpParams,
    com_height: float,
    solver: str = "banded",
) -> ComZmpTrajectory:
    """Plan the CoM and per-foot ZMP trajectories (stage 1).

    Args:
        footsteps: alternating footsteps (0, 1: initial stance).
        phases: ``planner.phases.make_phases`` of those footsteps.
        sole: the sole profile (pitch limits -> ZMP bounds, width).
        params: weights and limits.
        com_height: h (m), > 0.
        solver: ``"banded"`` (O(N)) or ``"dense"`` (reference).

    Raises:
        PlannerError: bad footsteps, phases that do not match them, bad height or solver.
        A Gauss-Newton that does not converge is reported by ``converged=False``.
    """
    steps = validate_footsteps(footsteps)
    phases = tuple(phases)
    _check(steps, phases, com_height, solver)
    if len(phases) != 2 * len(steps) - 1:
        raise PlannerError(
            f"phases: {len(phases)} phases do not match {len(steps)} footsteps; "
            "use planner.phases.make_phases"
        )
    T = time_constant(com_height)
    bounds = zmp_bounds(steps, phases, sole, params)
    prob = _build_problem(steps, phases, bounds, T, params)
    gn = gauss_newton(prob, solver)
    return _trajectory(steps, phases, bounds, com_height, T, prob, gn, solver)


#: the bounds of eq. (19) are re-evaluated until the footholds move by less than this (m)
FOOTHOLD_TOL = 1e-4
#: ... at most this many times
MAX_BOUND_PASSES = 4


def _moved(steps: tuple[Footstep, ...], X: np.ndarray, phases, free) -> tuple[Footstep, ...]:
    """The footsteps with those in ``free`` (the free ones and their followers) at the
    footholds of the solution X."""
    land = _landing_knots(phases)
    out = list(steps)
    for j in free:
        k, i = land[j]
        x, y = X[k, _HOLD[i]]
        out[j] = replace(steps[j], x=float(x), y=float(y))
    return tuple(out)


def _project_reach(
    steps: tuple[Footstep, ...],
    nominal: tuple[Footstep, ...],
    free: Sequence[int],
    freedom: FootstepFreedom,
    followers: Sequence[int] = (),
) -> tuple[Footstep, ...]:
    """The free footsteps moved, in order, into their reach box from the footstep before and
    their landing box (the hard bounds); each follower at its ``nominal`` step from the
    footstep before it."""
    out = list(steps)
    for j in sorted((*free, *followers)):
        f, prev = out[j], out[j - 1]
        if j in followers:
            dx, dy = nominal[j].x - nominal[j - 1].x, nominal[j].y - nominal[j - 1].y
            out[j] = replace(f, x=prev.x + dx, y=prev.y + dy)
            continue
        ax = _axes(np.array(prev.yaw))
        rel = ax @ np.array([f.x - prev.x, f.y - prev.y])
        lo, hi = freedom.reach_box(f.foot)
        pos = np.array([prev.x, prev.y]) + ax.T @ np.clip(rel, lo, hi)
        if j in freedom.landing_box:
            centre, half = (np.asarray(v, dtype=float) for v in freedom.landing_box[j])
            pos = np.clip(pos, centre - half, centre + half)
        out[j] = replace(f, x=float(pos[0]), y=float(pos[1]))
    return tuple(out)


def reach_violation(
    steps: Sequence[Footstep], free: Sequence[int], freedom: FootstepFreedom
) -> float:
    """Largest distance (m) by which a free footstep leaves its reach or landing box."""
    worst = 0.0
    for j in free:
        f, prev = steps[j], steps[j - 1]
        rel = _axes(np.array(prev.yaw)) @ np.array([f.x - prev.x, f.y - prev.y])
        lo, hi = freedom.reach_box(f.foot)
        worst = max(worst, float(np.max(np.maximum(lo - rel, rel - hi))))
        if j in freedom.landing_box:
            centre, half = (np.asarray(v, dtype=float) for v in freedom.landing_box[j])
            d = np.abs(np.array([f.x, f.y]) - centre) - half
            worst = max(worst, float(np.max(d)))
    return worst


def solve_com_zmp_from(
    footsteps: Sequence[Footstep],
    phases: Sequence[Phase],
    sole: SoleProfile,
    params: ComZmpParams,
    com_height: float,
    start: Stage1Start,
    freedom: FootstepFreedom | None = None,
    solver: str = "banded",
    reach_tol: float = 1e-4,
    active_start: np.ndarray | None = None,
) -> ComZmpTrajectory:
    """Stage 1 over ``phases`` (a suffix of a walk's phases, the first possibly cut) from
    ``start``, the footsteps in ``freedom.free`` as decision variables (module docstring).

    The bounds of eqs. (19)-(20) follow the adjusted step lengths (re-evaluated up to
    ``MAX_BOUND_PASSES`` times, warm-started). The reach and landing boxes are hard: a
    solution leaving them by more than ``reach_tol`` (m) is projected into them and stage 1
    is solved again with those footholds fixed. The returned trajectory's ``footsteps`` are
    the adjusted ones; ``iterations`` sums the passes. ``active_start`` (2, N+1, 4): the
    eq. (11) bounds to start Gauss-Newton with (``ComZmpTrajectory.active`` of a previous
    plan at the same knots).
    """
    steps = validate_footsteps(footsteps)
    phases = tuple(phases)
    _check(steps, phases, com_height, solver)
    landings = _landing_knots(phases)
    free = tuple(sorted(freedom.free)) if freedom is not None else ()
    for j in free:
        if j not in landings or j < 2:
            raise PlannerError(f"footstep {j} is not landed on in the phases; it cannot move")
    followers = freedom.followers(tuple(landings)) if freedom is not None else ()
    moving = tuple(sorted((*free, *followers)))
    T = time_constant(com_height)
    total = 0
    warm = None
    current = steps
    for _ in range(MAX_BOUND_PASSES):
        bounds = zmp_bounds(current, phases, sole, params)
        prob = _build_problem(steps, phases, bounds, T, params, start, freedom)
        act = None
        if active_start is not None and warm is None:
            act = np.zeros((2, *prob.lo.shape), dtype=bool)
            act[:, :, :4] = active_start
        gn = gauss_newton(prob, solver, warm, act)
        total += gn.iterations + 1
        moved = _moved(steps, gn.X, phases, moving) if free else steps
        pairs = zip(moved, current, strict=True)
        shift = max((math.hypot(a.x - b.x, a.y - b.y) for a, b in pairs), default=0.0)
        current, warm = moved, (gn.X, gn.U)
        if not free or shift < FOOTHOLD_TOL:
            break
    if free and freedom is not None and reach_violation(current, free, freedom) > reach_tol:
        current = _project_reach(current, steps, free, freedom, followers)
        bounds = zmp_bounds(current, phases, sole, params)
        prob = _build_problem(current, phases, bounds, T, params, start)
        gn = gauss_newton(prob, solver)
        total += gn.iterations + 1
    gn = replace(gn, iterations=total)
    return _trajectory(current, phases, bounds, com_height, T, prob, gn, solver)

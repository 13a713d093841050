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

Decision variables are the states AND the inputs with the dynamics as equality constraints
(condensing the states away is hopelessly ill-conditioned, NOTES.md). The penalties are
piecewise quadratic, so the problem is solved by Gauss-Newton: at each iterate the bounds
that are strictly violated are frozen as quadratic terms, the resulting equality-constrained
LQ problem is solved exactly, and an exact line search on the true penalised cost (convex and
piecewise quadratic along the step) picks the step. It stops when the minimiser of the model
violates exactly the bounds it was built with (then it is the minimiser of the true cost,
which is convex). Counting only strictly violated bounds as active lets a bound the line
search has just crossed enter the model.

Two linear solvers for the LQ problem, which must agree:
- ``"banded"``: the KKT system in the stage-wise order [u_0, lambda_1, x_1, u_1, lambda_2, x_2,
  ...] is banded with half-bandwidth m + 2n - 1, solved by LAPACK gbsv in O(N); with no
  rotated foothold the x and y problems are separate and solved one by one (n = 4, m = 2).
- ``"dense"``: the same KKT system assembled as a dense matrix in the plain order [x, u,
  lambda] and solved by ``numpy.linalg.solve``, O(N^3); the reference.

z decouples exactly (level ground, yaw rotates only x and y): the optimisation runs on x-y
(n = 8 states, m = 4 inputs per stage); z is filled in as CoM z = h, ZMP z = 0, and the full
12/6-dimensional trajectory satisfies ``planner.lipm.transition`` exactly.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from planner.bounds import ZmpBounds, zmp_bounds
from planner.errors import PlannerError
from planner.footsteps import Footstep, validate_footsteps
from planner.lipm import LipmSample, axis_matrices, evaluate, phase_arrays, time_constant
from planner.phases import Phase
from planner.sole import SoleProfile

SOLVERS = ("banded", "dense")

_N_X = 8  # x-y state per knot: [p_com (2), v_com (2), p_zmp_r (2), p_zmp_l (2)]
_N_U = 4  # x-y input per phase: [v_zmp_r (2), v_zmp_l (2)]
_PC, _VC = slice(0, 2), slice(2, 4)
_FOOT = (slice(4, 6), slice(6, 8))


@dataclass(frozen=True)
class ComZmpParams:
    """Weights and limits of the stage-1 problem.

    Attributes:
        epsilon: eq. (12) weight of the CoM velocity stage cost relative to the terminal cost
            (the stage term is eps^2 |v_com,k|^2, s^2/m^2 relative to the terminal m^-2).
        terminal_zmp_weight: weight of |p_zmp,N - p_com,f|^2 (m^-2), not in eq. (12): with
            the CoM at rest over the target, the ZMP must be there too for the CoM to stay.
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
        """CoM, ZMPs and weights at times t (any shape), clipped to [0, duration]."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        # phase k holds t_k <= t < t_k+1 (right-continuous; t_f is in the last phase)
        k = np.clip(np.searchsorted(self.t_knots, t, side="right") - 1, 0, len(self.phases) - 1)
        tau, w0, w1 = self._phase_arrays
        s = evaluate(self.x[k], self.u[k], w0[k], w1[k], tau[k], t - self.t_knots[k], self.T)
        return ComZmpSample(**vars(s), phase=k)


@dataclass(frozen=True)
class _Problem:
    """The x-y LQ problem with penalties (internal)."""

    A: np.ndarray  # (N, 8, 8)
    B: np.ndarray  # (N, 8, 4)
    x0: np.ndarray  # (8,)
    p_final: np.ndarray  # (2,)
    w_final: np.ndarray  # (2,) weights [w_r, w_l] at t_f
    p_foot: np.ndarray  # (N+1, 2, 2) foothold centre per knot and foot
    g: np.ndarray  # (N+1, 2, 2, 2) [knot, foot, local axis, world x-y] foothold axes
    b_lo: np.ndarray  # (N+1, 2, 2) bounds on g . p_zmp
    b_hi: np.ndarray
    Q0: np.ndarray  # (N+1, 8, 8) cost Hessian without penalties
    q0: np.ndarray  # (N+1, 8)
    R: np.ndarray  # (N, 4, 4) diagonal
    r_diag: np.ndarray  # (N, 4) its diagonal
    params: ComZmpParams

    @property
    def n_phases(self) -> int:
        return self.A.shape[0]


def _build_problem(
    footsteps: tuple[Footstep, ...],
    phases: tuple[Phase, ...],
    bounds: ZmpBounds,
    T: float,
    params: ComZmpParams,
) -> _Problem:
    tau, w0, w1 = phase_arrays(phases)
    At, Bt = axis_matrices(tau, w0, w1, T)
    N = tau.shape[0]
    eye2 = np.eye(2)
    A = np.einsum("kij,ab->kiajb", At, eye2).reshape(N, _N_X, _N_X)
    B = np.einsum("kij,ab->kiajb", Bt, eye2).reshape(N, _N_X, _N_U)

    fs_xy = np.array([[f.x, f.y] for f in footsteps])
    fs_yaw = np.array([f.yaw for f in footsteps])
    p_foot = fs_xy[bounds.foothold]  # (N+1, 2, 2)
    yaw = fs_yaw[bounds.foothold]  # (N+1, 2)
    c, s = np.cos(yaw), np.sin(yaw)
    # local axis a of the foothold, in world x-y: columns of R_z(yaw)
    g = np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)  # (N+1, 2, 2, 2)
    g_pf = np.einsum("kiaw,kiw->kia", g, p_foot)
    b_lo = bounds.lo + g_pf
    b_hi = bounds.hi + g_pf

    x0 = np.zeros(_N_X)
    on0 = phases[0]
    x0[_FOOT[0]] = fs_xy[on0.foothold_r]
    x0[_FOOT[1]] = fs_xy[on0.foothold_l]
    x0[_PC] = 0.5 * (fs_xy[0] + fs_xy[1])
    p_final = 0.5 * (fs_xy[-1] + fs_xy[-2])

    eps2 = params.epsilon**2
    Q0 = np.zeros((N + 1, _N_X, _N_X))
    q0 = np.zeros((N + 1, _N_X))
    Q0[1:N, _VC, _VC] += eps2 * eye2  # eq. (12) stage cost
    Q0[N, _PC, _PC] += eye2  # eq. (12) terminal cost
    q0[N, _PC] -= p_final
    Q0[N, _VC, _VC] += eye2
    # terminal ZMP (weights w_final) over the target: the CoM stays at rest after t_f
    w_final = np.array([phases[-1].w_r_end, phases[-1].w_l_end])
    for i in range(2):
        q0[N, _FOOT[i]] -= params.terminal_zmp_weight * w_final[i] * p_final
        for j in range(2):
            Q0[N, _FOOT[i], _FOOT[j]] += params.terminal_zmp_weight * w_final[i] * w_final[j] * eye2
    for i in range(2):
        Q0[1:, _FOOT[i], _FOOT[i]] += params.reg_zmp * eye2
        q0[1:, _FOOT[i]] -= params.reg_zmp * p_foot[1:, i]
    # reg_u: integral of the squared ZMP speed of each loaded foot over the phase; a swing
    # foot's ZMP velocity is fixed by its lift-off and landing points, so it is left free.
    contact = np.array([[p.contact_r, p.contact_l] for p in phases], dtype=float)
    r_diag = np.repeat(params.reg_u * tau[:, None] * contact, 2, axis=1)  # (N, 4)
    R = r_diag[:, :, None] * np.eye(_N_U)
    return _Problem(A, B, x0, p_final, w_final, p_foot, g, b_lo, b_hi, Q0, q0, R, r_diag, params)


def _foot_zmp(X: np.ndarray) -> np.ndarray:
    """(N+1, 2, 2) [knot, foot, x-y] foot ZMPs of the x-y state trajectory."""
    return X[:, 4:8].reshape(-1, 2, 2)


def _violations(prob: _Problem, X: np.ndarray) -> np.ndarray:
    """Signed bound violations (2, N+1, 2, 2) [lo/hi, knot, foot, axis] (> 0: violated).

    Knot 0 is fixed and not penalised (its entries are -1).
    """
    ell = np.einsum("kiaw,kiw->kia", prob.g, _foot_zmp(X))
    v = np.stack([prob.b_lo - ell, ell - prob.b_hi])
    v[:, 0] = -1.0
    return v


def _residuals(prob: _Problem, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Residual vector r (affine in X, U) with unpenalised cost 1/2 |r|^2 (module docstring)."""
    p = prob.params
    N = prob.n_phases
    return np.concatenate(
        [
            p.epsilon * X[1:N, _VC].ravel(),  # eq. (12) stage cost
            X[N, _PC] - prob.p_final,  # eq. (12) terminal cost
            X[N, _VC],
            math.sqrt(p.terminal_zmp_weight) * (prob.w_final @ _foot_zmp(X)[N] - prob.p_final),
            math.sqrt(p.reg_zmp) * (_foot_zmp(X)[1:] - prob.p_foot[1:]).ravel(),
            (np.sqrt(prob.r_diag) * U).ravel(),
        ]
    )


def _penalised(r: np.ndarray, v: np.ndarray, W: float) -> float:
    """1/2 |r|^2 + W/2 sum max(0, v)^2 for residuals r and signed violations v."""
    vp = np.maximum(v, 0.0)
    return 0.5 * float(r @ r) + 0.5 * W * float(np.sum(vp * vp))


def _cost(prob: _Problem, X: np.ndarray, U: np.ndarray) -> float:
    """True penalised cost of a trajectory: 1/2 |r|^2 + W/2 sum max(0, violation)^2."""
    return _penalised(_residuals(prob, X, U), _violations(prob, X), prob.params.penalty_weight)


def _line_search(r0: np.ndarray, dr: np.ndarray, v0: np.ndarray, dv: np.ndarray, W: float) -> float:
    """Exact minimiser over [0, 1] of phi(a) = |r0 + a dr|^2 / 2 + W/2 sum max(0, v0 + a dv)^2.

    phi is convex and C^1 with a piecewise linear derivative
    phi'(a) = r0.dr + a |dr|^2 + W sum_j dv_j max(0, v0_j + a dv_j), whose kinks are where a
    bound starts or stops being violated. The kinks are sorted (O(n log n)) and the root of
    phi' is found in the piece where it changes sign.
    """
    g0, g1 = float(r0 @ dr), float(dr @ dr)
    v0, dv = v0.ravel(), dv.ravel()
    nz = dv != 0.0
    v0, dv = v0[nz], dv[nz]
    with np.errstate(divide="ignore"):
        cross = -v0 / dv  # where v0 + a dv = 0
    # each violated piece [start, end) adds W dv (v0 + a dv) to phi'
    on_now = v0 > 0.0
    start = np.where(on_now, 0.0, np.where(dv > 0.0, cross, np.inf))
    end = np.where(on_now & (dv < 0.0), cross, np.inf)
    c0, c1 = W * dv * v0, W * dv * dv
    pos = np.concatenate([start, end])
    d0 = np.concatenate([c0, -c0])
    d1 = np.concatenate([c1, -c1])
    keep = pos < 1.0
    pos, d0, d1 = pos[keep], d0[keep], d1[keep]
    order = np.argsort(pos, kind="stable")
    pos = np.concatenate([[0.0], pos[order], [1.0]])
    k0 = np.concatenate([[0.0], np.cumsum(d0[order])])  # coefficients on [pos[i], pos[i+1]]
    k1 = np.concatenate([[0.0], np.cumsum(d1[order])])
    right = g0 + k0 + (g1 + k1) * pos[1:]  # phi' at the right end of each piece
    right[pos[1:] <= pos[:-1]] = -np.inf  # empty pieces (phi' is continuous)
    i = int(np.argmax(right > 0.0)) if np.any(right > 0.0) else -1
    if i < 0:
        return 1.0
    slope = g1 + k1[i]
    a = -(g0 + k0[i]) / slope if slope > 0.0 else pos[i]
    return float(min(max(a, pos[i]), pos[i + 1]))


def _model(prob: _Problem, active: np.ndarray, W: float) -> tuple[np.ndarray, np.ndarray]:
    """State Hessian and gradient (N+1, 8, 8), (N+1, 8) with the penalties of the bounds in
    ``active`` (2, N+1, 2, 2) [lo/hi, ...] added with weight W."""
    act_lo, act_hi = active[0], active[1]
    act = (act_lo | act_hi).astype(float)
    b = np.where(act_lo, prob.b_lo, prob.b_hi) * act
    ga = prob.g * act[..., None]
    H = W * np.einsum("kiaw,kiav->kiwv", ga, prob.g)  # (N+1, 2, 2, 2)
    h = -W * np.einsum("kia,kiaw->kiw", b, prob.g)  # (N+1, 2, 2)
    Q = prob.Q0.copy()
    q = prob.q0.copy()
    for i in range(2):
        Q[:, _FOOT[i], _FOOT[i]] += H[:, i]
        q[:, _FOOT[i]] += h[:, i]
    return Q, q


def _solve_lq_dense(prob: _Problem, Q: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference: dense KKT of the LQ problem over z = [x_1..x_N, u_0..u_{N-1}]."""
    N, n, m = prob.n_phases, _N_X, _N_U
    nx, nu = N * n, N * m
    nz = nx + nu
    H = np.zeros((nz, nz))
    h = np.zeros(nz)
    C = np.zeros((nx, nz))
    d = np.zeros(nx)
    for k in range(N):
        xs = slice(k * n, (k + 1) * n)  # x_{k+1}
        us = slice(nx + k * m, nx + (k + 1) * m)  # u_k
        H[xs, xs] = Q[k + 1]
        h[xs] = q[k + 1]
        H[us, us] = prob.R[k]
        # x_{k+1} - A_k x_k - B_k u_k = c_k (= 0 in x-y)
        C[xs, xs] = np.eye(n)
        C[xs, us] = -prob.B[k]
        if k == 0:
            d[xs] = prob.A[0] @ prob.x0
        else:
            C[xs, (k - 1) * n : k * n] = -prob.A[k]
    K = np.block([[H, C.T], [C, np.zeros((nx, nx))]])
    sol = np.linalg.solve(K, np.concatenate([-h, d]))
    X = np.vstack([prob.x0, sol[:nx].reshape(N, n)])
    U = sol[nx:nz].reshape(N, m)
    return X, U


_GBSV = scipy.linalg.get_lapack_funcs(("gbsv",), (np.zeros(1),))[0]


@dataclass(frozen=True)
class _BandLayout:
    """Where the blocks of ``_BandedKKT`` go in the gbsv band storage (depends on shapes)."""

    rows: np.ndarray  # (K, b, b) band rows / columns of the diagonal blocks
    cols: np.ndarray
    q_rows: np.ndarray  # (K, n, n) of the Q_{k+1} blocks
    q_cols: np.ndarray
    coupled: np.ndarray  # (K',) stages k coupled to stage k-1 of the same chain
    a_rows: np.ndarray  # (K', n, n) of -A_k (lambda_{k+1} rows, x_k columns)
    a_cols: np.ndarray
    at_rows: np.ndarray  # (K', n, n) of -A_k^T (x_k rows, lambda_{k+1} columns)
    at_cols: np.ndarray


@functools.lru_cache(maxsize=32)
def _band_layout(C: int, N: int, n: int, m: int) -> _BandLayout:
    b = m + 2 * n
    K = C * N
    off = 2 * (b - 1)  # kl + ku: row of the diagonal
    X_ = slice(m + n, b)
    ii, jj = np.indices((b, b))
    cols = (np.arange(K) * b)[:, None, None] + jj
    rows = np.broadcast_to(off + ii - jj, (K, b, b))
    coupled = np.nonzero(np.arange(K) % N != 0)[0]
    kk = coupled[:, None, None]
    ai, ci = np.indices((n, n))
    shape = (len(coupled), n, n)
    return _BandLayout(
        rows,
        cols,
        rows[:, X_, X_],
        cols[:, X_, X_],
        coupled,
        # row k b + m + a, column (k-1) b + m + n + c
        np.broadcast_to(off + m + n + ai - ci, shape),
        (kk - 1) * b + m + n + ci,
        # row (k-1) b + m + n + c, column k b + m + a
        np.broadcast_to(off - b + n + ci - ai, shape),
        kk * b + m + ai,
    )


class _BandedKKT:
    """O(N): banded KKT in the stage-wise order [u_k, lambda_{k+1}, x_{k+1}] for k = 0..N-1.

    Block k of rows/columns (size b = m + 2n):
        u rows:      R_k u_k - B_k^T lambda_{k+1}                              = -r_k
        lambda rows: -A_k x_k - B_k u_k + x_{k+1}                              = c_k (+ A_0 x_0)
        x rows:      lambda_{k+1} + Q_{k+1} x_{k+1} - A_{k+1}^T lambda_{k+2}   = -q_{k+1}
    Every entry lies within b - 1 of the diagonal. Stored in LAPACK gbsv band layout (row
    kl + ku + i - j holds entry (i, j), with kl extra rows for the LU fill-in); only the
    Q blocks change between Gauss-Newton iterations.

    Several independent chains (the x and y problems) are stacked into one band matrix, one
    after the other with no coupling between them, and solved by one gbsv call.

    Args:
        A: (C, N, n, n), B: (C, N, n, m), R: (C, N, m, m) of C LQ problems; x0: (C, n).
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, R: np.ndarray, x0: np.ndarray) -> None:
        C, N, n, m = B.shape
        b = m + 2 * n
        K = C * N  # stages of all chains
        self.C, self.N, self.b, self.bw, self.M = C, N, b, b - 1, K * b
        self.x0 = x0
        U_, L_, X_ = slice(0, m), slice(m, m + n), slice(m + n, b)
        Bf = B.reshape(K, n, m)
        D = np.zeros((K, b, b))
        D[:, U_, U_] = R.reshape(K, m, m)
        D[:, U_, L_] = -np.swapaxes(Bf, 1, 2)
        D[:, L_, U_] = -Bf
        D[:, L_, X_] = np.eye(n)
        D[:, X_, L_] = np.eye(n)
        lay = _band_layout(C, N, n, m)
        ab = np.zeros((3 * self.bw + 1, self.M), order="F")  # LAPACK's layout
        ab[lay.rows, lay.cols] = D
        negA = -A.reshape(K, n, n)[lay.coupled]
        ab[lay.a_rows, lay.a_cols] = negA
        ab[lay.at_rows, lay.at_cols] = negA
        self.ab = ab
        self.q_rows, self.q_cols = lay.q_rows, lay.q_cols
        self.rhs = np.zeros((C, N, b))
        self.rhs[:, 0, L_] = np.einsum("cij,cj->ci", A[:, 0], x0)
        self.slices = (U_, X_)

    def solve(self, Q: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """X (C, N+1, n), U (C, N, m) minimising each LQ problem with state cost Q
        (C, N+1, n, n), q (C, N+1, n)."""
        U_, X_ = self.slices
        C, N, n = self.C, self.N, Q.shape[-1]
        ab = self.ab.copy(order="F")
        ab[self.q_rows, self.q_cols] = Q[:, 1:].reshape(C * N, n, n)
        rhs = self.rhs.copy()
        rhs[:, :, X_] = -q[:, 1:]
        _, _, sol, info = _GBSV(
            self.bw, self.bw, ab, rhs.reshape(self.M, 1), overwrite_ab=1, overwrite_b=1
        )
        if info != 0:
            raise PlannerError(f"stage 1: singular KKT system (LAPACK gbsv info {info})")
        sol = sol.reshape(C, N, self.b)
        X = np.concatenate([self.x0[:, None, :], sol[:, :, X_]], axis=1)
        return X, sol[:, :, U_]


class _BandedSolver:
    """The banded KKT solve of the x-y problem.

    When no foothold is rotated (every bound axis is a world axis) the cost is separable in x
    and y and the dynamics are the same per axis, so the x and y problems (n = 4, m = 2) are
    two independent chains: the band is half as wide, about 4x less work. Otherwise one
    coupled chain (n = 8, m = 4).
    """

    def __init__(self, prob: _Problem) -> None:
        g = prob.g
        self.separable = bool(np.all(g[..., 0, 1] == 0.0) and np.all(g[..., 1, 0] == 0.0))
        if self.separable:
            self.kkt = _BandedKKT(
                *(np.stack([M[:, a::2, a::2] for a in range(2)]) for M in (prob.A, prob.B, prob.R)),
                np.stack([prob.x0[a::2] for a in range(2)]),
            )
        else:
            self.kkt = _BandedKKT(prob.A[None], prob.B[None], prob.R[None], prob.x0[None])

    def solve(self, Q: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.separable:
            X, U = self.kkt.solve(Q[None], q[None])
            return X[0], U[0]
        Qa = np.stack([Q[:, a::2, a::2] for a in range(2)])
        qa = np.stack([q[:, a::2] for a in range(2)])
        Xa, Ua = self.kkt.solve(Qa, qa)
        X = np.empty((Q.shape[0], _N_X))
        U = np.empty((Q.shape[0] - 1, _N_U))
        X[:, 0::2], X[:, 1::2] = Xa[0], Xa[1]
        U[:, 0::2], U[:, 1::2] = Ua[0], Ua[1]
        return X, U


class _DenseKKT:
    """Reference: the KKT system of the same LQ problem, dense (see _solve_lq_dense)."""

    def __init__(self, prob: _Problem) -> None:
        self.prob = prob

    def solve(self, Q: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return _solve_lq_dense(self.prob, Q, q)


_LQ_SOLVERS = {"banded": _BandedSolver, "dense": _DenseKKT}


def _gauss_newton(prob: _Problem, solver: str) -> tuple[np.ndarray, np.ndarray, int, float, bool]:
    """Gauss-Newton with an exact line search on the true penalised cost (module docstring).

    With ``penalty_start`` < ``penalty_weight`` it first converges with the softer penalty
    and continues from there: the soft problem's active set is close to the final one, which
    saves iterations. ``iterations`` counts the linear solves after the first.
    """
    lq = _LQ_SOLVERS[solver](prob).solve
    p = prob.params
    weights = [p.penalty_weight]
    if 0.0 < p.penalty_start < p.penalty_weight:
        weights.insert(0, p.penalty_start)
    X, U = lq(*_model(prob, np.zeros((2, *prob.b_lo.shape), dtype=bool), weights[0]))
    # r (residuals) and v (violations) are affine in (X, U): along a step they interpolate.
    r, v = _residuals(prob, X, U), _violations(prob, X)
    it = 0
    for W in weights:
        cost = _penalised(r, v, W)
        converged = False
        while it < p.max_iterations:
            it += 1
            active = v > 0.0  # strictly violated only
            Xc, Uc = lq(*_model(prob, active, W))
            rc, vc = _residuals(prob, Xc, Uc), _violations(prob, Xc)
            if np.array_equal(vc > 0.0, active):
                # Xc minimises the model and violates exactly the bounds the model penalises:
                # the true cost's gradient vanishes there, so (convexity) it is the optimum.
                X, U, r, v, cost = Xc, Uc, rc, vc, _penalised(rc, vc, W)
                converged = True
                break
            dr, dv = rc - r, vc - v
            alpha = _line_search(r, dr, v, dv, W)
            X = X + alpha * (Xc - X)
            U = U + alpha * (Uc - U)
            r, v = r + alpha * dr, v + alpha * dv
            new_cost = _penalised(r, v, W)
            if cost - new_cost <= 1e-13 * cost:  # no progress left at machine precision
                converged = True
                cost = min(cost, new_cost)
                break
            cost = new_cost
    return X, U, it, cost, converged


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
    if solver not in SOLVERS:
        raise PlannerError(f"solver: {solver!r}; allowed: {', '.join(SOLVERS)}")
    if not (math.isfinite(com_height) and com_height > 0.0):
        raise PlannerError(f"com_height: {com_height!r}; must be a finite height > 0 m")
    if len(phases) != 2 * len(steps) - 1 or phases[-1].foothold_r >= len(steps):
        raise PlannerError(
            f"phases: {len(phases)} phases do not match {len(steps)} footsteps; "
            "use planner.phases.make_phases"
        )
    T = time_constant(com_height)
    bounds = zmp_bounds(steps, phases, sole, params)
    prob = _build_problem(steps, phases, bounds, T, params)
    Xy, Uy, iterations, cost, converged = _gauss_newton(prob, solver)

    N = prob.n_phases
    x = np.zeros((N + 1, 12))
    u = np.zeros((N, 6))
    for blk in range(4):  # [p_com, v_com, p_r, p_l]
        x[:, 3 * blk : 3 * blk + 2] = Xy[:, 2 * blk : 2 * blk + 2]
    x[:, 2] = com_height
    for blk in range(2):
        u[:, 3 * blk : 3 * blk + 2] = Uy[:, 2 * blk : 2 * blk + 2]
    t_knots = np.array([p.t_start for p in phases] + [phases[-1].t_end])
    return ComZmpTrajectory(
        steps, phases, bounds, float(com_height), T, x, u, t_knots,
        iterations, float(cost), bool(converged), solver,
    )  # fmt: skip

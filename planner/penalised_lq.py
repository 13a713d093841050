"""Linear-quadratic optimal control with quadratic bound penalties: the solver of stage 1.

The problem over N stages (knots k = 0..N, inputs k = 0..N-1) is

    minimise   1/2 sum_{k=1}^{N} |S_k x_k - s_k|^2
             + 1/2 sum_{k=0}^{N-1} (u_k - u_ref,k)^T diag(r_k) (u_k - u_ref,k)
             + 1/2 W sum_{k=1}^{N} sum_j scale_kj max(0, lo_kj - G_kj x_k, G_kj x_k - hi_kj)^2
    subject to x_{k+1} = A_k x_k + B_k u_k + c_k,   x_0 fixed,

with the residual rows ``S`` and the bound rows ``G`` acting on one knot each, so that the
KKT system keeps the banded, stage-wise structure. ``planner.com_zmp`` builds it for the
CoM and per-foot ZMPs (eqs. (11)-(13)), with or without the footholds as decision variables.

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
  ...] is banded with half-bandwidth m + 2n - 1, solved by LAPACK gbsv in O(N). States and
  inputs come in (x, y) pairs (even index x, odd index y); when no dynamics, residual or
  bound row couples the two, the x and y problems are solved as two chains of half the size.
- ``"dense"``: the same KKT system assembled as a dense matrix in the plain order [x, u,
  lambda] and solved by ``numpy.linalg.solve``, O(N^3); the reference.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from planner.errors import PlannerError

SOLVERS = ("banded", "dense")


@dataclass(frozen=True)
class LqProblem:
    """The penalised LQ problem of the module docstring.

    Attributes:
        A: (N, n, n), B: (N, n, m), c: (N, n) dynamics.
        x0: (n,) fixed initial state.
        S: (N+1, nr, n), s: (N+1, nr) residual rows per knot (knot 0 unused).
        r_diag: (N, m) diagonal input weights (> 0 wherever an input does not reach the
            states).
        G: (N+1, nb, n), lo, hi: (N+1, nb) bound rows per knot (knot 0 unused).
        scale: (N+1, nb) factor of each bound's penalty weight (1: the weight W).
        penalty_weight: W; penalty_start: W of the first, softer pass (0: none).
        max_iterations: Gauss-Newton iteration limit.
        u_ref: (N, m) input targets (None: zero).
    """

    A: np.ndarray
    B: np.ndarray
    c: np.ndarray
    x0: np.ndarray
    S: np.ndarray
    s: np.ndarray
    r_diag: np.ndarray
    G: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    scale: np.ndarray
    penalty_weight: float
    penalty_start: float
    max_iterations: int
    u_ref: np.ndarray | None = None

    @property
    def n_phases(self) -> int:
        return self.A.shape[0]

    @functools.cached_property
    def hess0(self) -> np.ndarray:
        """(N+1, n, n) state Hessian of the residual rows."""
        return np.einsum("kri,krj->kij", self.S, self.S)

    @functools.cached_property
    def grad0(self) -> np.ndarray:
        """(N+1, n) state gradient of the residual rows at x = 0."""
        return -np.einsum("kri,kr->ki", self.S, self.s)

    @functools.cached_property
    def separable(self) -> bool:
        """No row couples the x (even) and y (odd) components."""

        def cross(M: np.ndarray) -> bool:
            return bool(np.any(M[..., 0::2, 1::2]) or np.any(M[..., 1::2, 0::2]))

        rows = (self.S, self.G)
        return not (
            cross(self.A)
            or cross(self.B)
            or any(np.any((r[..., 0::2] != 0).any(-1) & (r[..., 1::2] != 0).any(-1)) for r in rows)
        )


def residuals(prob: LqProblem, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Residual vector r (affine in X, U) with unpenalised cost 1/2 |r|^2."""
    rx = np.einsum("kri,ki->kr", prob.S[1:], X[1:]) - prob.s[1:]
    du = U if prob.u_ref is None else U - prob.u_ref
    return np.concatenate([rx.ravel(), (np.sqrt(prob.r_diag) * du).ravel()])


def violations(prob: LqProblem, X: np.ndarray) -> np.ndarray:
    """Signed bound violations (2, N+1, nb) [lo/hi, knot, row] (> 0: violated).

    Knot 0 is fixed and not penalised (its entries are -1).
    """
    ell = np.einsum("kbi,ki->kb", prob.G, X)
    v = np.stack([prob.lo - ell, ell - prob.hi])
    v[:, 0] = -1.0
    return v


def penalised(r: np.ndarray, v: np.ndarray, W: np.ndarray | float) -> float:
    """1/2 |r|^2 + 1/2 sum W max(0, v)^2 for residuals r, signed violations v and weights W
    (scalar or of v's shape)."""
    vp = np.maximum(v, 0.0)
    return 0.5 * float(r @ r) + 0.5 * float(np.sum(W * vp * vp))


def cost(prob: LqProblem, X: np.ndarray, U: np.ndarray) -> float:
    """True penalised cost of a trajectory (the final weight W)."""
    return penalised(residuals(prob, X, U), violations(prob, X), prob.penalty_weight * prob.scale)


def line_search(r0: np.ndarray, dr: np.ndarray, v0: np.ndarray, dv: np.ndarray, W) -> float:
    """Exact minimiser over [0, 1] of phi(a) = |r0 + a dr|^2 / 2 + 1/2 sum W max(0, v0 + a dv)^2.

    phi is convex and C^1 with a piecewise linear derivative
    phi'(a) = r0.dr + a |dr|^2 + sum_j W_j dv_j max(0, v0_j + a dv_j), whose kinks are where a
    bound starts or stops being violated. The kinks are sorted (O(n log n)) and the root of
    phi' is found in the piece where it changes sign. ``W``: scalar or of v0's shape.
    """
    g0, g1 = float(r0 @ dr), float(dr @ dr)
    Wv = np.broadcast_to(W, v0.shape).ravel()
    v0, dv = v0.ravel(), dv.ravel()
    nz = dv != 0.0
    v0, dv, Wv = v0[nz], dv[nz], Wv[nz]
    with np.errstate(divide="ignore"):
        cross = -v0 / dv  # where v0 + a dv = 0
    # each violated piece [start, end) adds W dv (v0 + a dv) to phi'
    on_now = v0 > 0.0
    start = np.where(on_now, 0.0, np.where(dv > 0.0, cross, np.inf))
    end = np.where(on_now & (dv < 0.0), cross, np.inf)
    c0, c1 = Wv * dv * v0, Wv * dv * dv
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


def model(prob: LqProblem, active: np.ndarray, W: float) -> tuple[np.ndarray, np.ndarray]:
    """State Hessian and gradient (N+1, n, n), (N+1, n) with the penalties of the bounds in
    ``active`` (2, N+1, nb) [lo/hi, ...] added with weight W times their scale."""
    act_lo, act_hi = active[0], active[1]
    wa = W * prob.scale * (act_lo | act_hi)
    b = np.where(act_lo, prob.lo, prob.hi)
    Gw = prob.G * wa[..., None]
    Q = prob.hess0 + np.einsum("kbi,kbj->kij", Gw, prob.G)
    q = prob.grad0 - np.einsum("kbi,kb->ki", Gw, b)
    return Q, q


def solve_lq_dense(prob: LqProblem, Q: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Reference: dense KKT of the LQ problem over z = [x_1..x_N, u_0..u_{N-1}]."""
    N, n, m = prob.B.shape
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
        H[us, us] = np.diag(prob.r_diag[k])
        if prob.u_ref is not None:
            h[us] = -prob.r_diag[k] * prob.u_ref[k]
        # x_{k+1} - A_k x_k - B_k u_k = c_k
        C[xs, xs] = np.eye(n)
        C[xs, us] = -prob.B[k]
        d[xs] = prob.c[k]
        if k == 0:
            d[xs] += prob.A[0] @ prob.x0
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
        A: (C, N, n, n), B: (C, N, n, m), c: (C, N, n), r_diag: (C, N, m) of C LQ problems;
        x0: (C, n); u_ref: (C, N, m) or None.
    """

    def __init__(
        self,
        A: np.ndarray,
        B: np.ndarray,
        c: np.ndarray,
        r_diag: np.ndarray,
        x0: np.ndarray,
        u_ref: np.ndarray | None = None,
    ) -> None:
        C, N, n, m = B.shape
        b = m + 2 * n
        K = C * N  # stages of all chains
        self.C, self.N, self.b, self.bw, self.M = C, N, b, b - 1, K * b
        self.x0 = x0
        U_, L_, X_ = slice(0, m), slice(m, m + n), slice(m + n, b)
        Bf = B.reshape(K, n, m)
        D = np.zeros((K, b, b))
        D[:, U_, U_] = r_diag.reshape(K, m)[:, :, None] * np.eye(m)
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
        if u_ref is not None:
            self.rhs[:, :, U_] = r_diag * u_ref
        self.rhs[:, :, L_] = c
        self.rhs[:, 0, L_] += np.einsum("cij,cj->ci", A[:, 0], x0)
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


class BandedSolver:
    """The banded KKT solve; two chains (x and y) when the problem is separable."""

    def __init__(self, prob: LqProblem) -> None:
        self.separable = prob.separable
        if self.separable:
            self.kkt = _BandedKKT(
                np.stack([prob.A[:, a::2, a::2] for a in range(2)]),
                np.stack([prob.B[:, a::2, a::2] for a in range(2)]),
                np.stack([prob.c[:, a::2] for a in range(2)]),
                np.stack([prob.r_diag[:, a::2] for a in range(2)]),
                np.stack([prob.x0[a::2] for a in range(2)]),
                None if prob.u_ref is None else np.stack([prob.u_ref[:, a::2] for a in range(2)]),
            )
        else:
            self.kkt = _BandedKKT(
                prob.A[None],
                prob.B[None],
                prob.c[None],
                prob.r_diag[None],
                prob.x0[None],
                None if prob.u_ref is None else prob.u_ref[None],
            )

    def solve(self, Q: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not self.separable:
            X, U = self.kkt.solve(Q[None], q[None])
            return X[0], U[0]
        Qa = np.stack([Q[:, a::2, a::2] for a in range(2)])
        qa = np.stack([q[:, a::2] for a in range(2)])
        Xa, Ua = self.kkt.solve(Qa, qa)
        X = np.empty((Q.shape[0], Q.shape[1]))
        U = np.empty((Q.shape[0] - 1, 2 * Ua.shape[2]))
        X[:, 0::2], X[:, 1::2] = Xa[0], Xa[1]
        U[:, 0::2], U[:, 1::2] = Ua[0], Ua[1]
        return X, U


class DenseSolver:
    """Reference: the KKT system of the same LQ problem, dense (see :func:`solve_lq_dense`)."""

    def __init__(self, prob: LqProblem) -> None:
        self.prob = prob

    def solve(self, Q: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return solve_lq_dense(self.prob, Q, q)


LQ_SOLVERS: dict[str, type[BandedSolver] | type[DenseSolver]] = {
    "banded": BandedSolver,
    "dense": DenseSolver,
}


@dataclass(frozen=True)
class GaussNewtonResult:
    """X (N+1, n), U (N, m); iterations (linear solves after the first), final penalised
    cost, whether the stopping rule was met."""

    X: np.ndarray
    U: np.ndarray
    iterations: int
    cost: float
    converged: bool

    def active(self, prob: LqProblem) -> np.ndarray:
        """(2, N+1, nb) the bounds violated at the solution (a warm start of a later solve)."""
        return violations(prob, self.X) > 0.0


def gauss_newton(
    prob: LqProblem,
    solver: str,
    start: tuple[np.ndarray, np.ndarray] | None = None,
    active_start: np.ndarray | None = None,
) -> GaussNewtonResult:
    """Gauss-Newton with an exact line search on the true penalised cost (module docstring).

    With ``penalty_start`` < ``penalty_weight`` it first converges with the softer penalty
    and continues from there: the soft problem's active set is close to the final one, which
    saves iterations. A warm start skips the softer pass: ``start`` (X, U) to start from, or
    ``active_start`` (2, N+1, nb), the active set of the first model (for example that of a
    previous solution of a similar problem) instead of none.
    """
    if solver not in SOLVERS:
        raise PlannerError(f"solver: {solver!r}; allowed: {', '.join(SOLVERS)}")
    lq = LQ_SOLVERS[solver](prob).solve
    warm = start is not None or active_start is not None
    weights = [prob.penalty_weight]
    if not warm and 0.0 < prob.penalty_start < prob.penalty_weight:
        weights.insert(0, prob.penalty_start)
    if start is None:
        act0 = np.zeros((2, *prob.lo.shape), dtype=bool) if active_start is None else active_start
        X, U = lq(*model(prob, act0, weights[0]))
    else:
        X, U = start
    # r (residuals) and v (violations) are affine in (X, U): along a step they interpolate.
    r, v = residuals(prob, X, U), violations(prob, X)
    it = 0
    converged = False
    cost_now = 0.0
    for W in weights:
        Wv = W * prob.scale
        cost_now = penalised(r, v, Wv)
        converged = False
        while it < prob.max_iterations:
            it += 1
            active = v > 0.0  # strictly violated only
            Xc, Uc = lq(*model(prob, active, W))
            rc, vc = residuals(prob, Xc, Uc), violations(prob, Xc)
            if np.array_equal(vc > 0.0, active):
                # Xc minimises the model and violates exactly the bounds the model penalises:
                # the true cost's gradient vanishes there, so (convexity) it is the optimum.
                X, U, r, v, cost_now = Xc, Uc, rc, vc, penalised(rc, vc, Wv)
                converged = True
                break
            dr, dv = rc - r, vc - v
            alpha = line_search(r, dr, v, dv, Wv)
            X = X + alpha * (Xc - X)
            U = U + alpha * (Uc - U)
            r, v = r + alpha * dr, v + alpha * dv
            new_cost = penalised(r, v, Wv)
            if cost_now - new_cost <= 1e-13 * cost_now:  # no progress left at machine precision
                converged = True
                cost_now = min(cost_now, new_cost)
                break
            cost_now = new_cost
    return GaussNewtonResult(X, U, it, float(cost_now), converged)

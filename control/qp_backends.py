"""QP back ends behind one interface.

Every back end solves the same dense problem

    min_x 1/2 x^T P x + q^T x
    s.t.  lo <= C x <= hi     (rows with lo == hi are equalities; +-inf: no bound)
          lb <= x <= ub

Back-end names (``BACKENDS``):

- ``daqp``: DAQP's native dense interface (dual active set), one call per tick.
- ``osqp``: OSQP's native interface, set up once with a fixed (dense) sparsity pattern; each
  tick updates the matrix values and vectors and warm-starts from the previous solution.
- ``qpsolvers:<name>``: any solver known to ``qpsolvers`` (``osqp``, ``daqp``, ``proxqp``,
  ``clarabel``, ...), problem set up afresh every call.

A back end returns a :class:`QpResult`; solver exceptions are rewrapped as status ``"error"``
(never raised), an infeasible or unsolved problem is status ``"infeasible"``. A bad back-end
name raises :class:`QpBackendError`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from planner.errors import HeeltoeError

#: Names accepted by :func:`make_backend` (plus any ``qpsolvers:<solver>``).
BACKENDS = (
    "daqp",
    "osqp",
    "qpsolvers:daqp",
    "qpsolvers:osqp",
    "qpsolvers:proxqp",
    "qpsolvers:clarabel",
)
DEFAULT_BACKEND = "daqp"
_INF = 1.0e20


@njit(cache=True)
def _clip_into(lo, hi, l, u, start) -> None:
    """``l``/``u`` from index ``start`` on: ``lo``/``hi`` clipped to +-1e20 (the solvers'
    infinity)."""
    for i in range(lo.shape[0]):
        l[start + i] = max(lo[i], -_INF)
        u[start + i] = min(hi[i], _INF)


@njit(cache=True)
def _daqp_bounds(lower, upper, bl, bu, sense) -> None:
    """daqp's bounds: ``lower``/``upper`` clipped into ``bl``/``bu`` (:func:`_clip_into`),
    and ``sense`` 5 (active and immutable: an equality) where lower >= upper, else 0."""
    _clip_into(lower, upper, bl, bu, 0)
    for i in range(bl.shape[0]):
        sense[i] = 5 if bl[i] >= bu[i] else 0


@njit(cache=True)
def _osqp_values(P, C, lo, hi, lb, ub, P_flat, A_C_flat, A_C_pos, Px, Px_last, Ax, l, u) -> bool:
    """OSQP's per-tick data: the stored entries of P (flat indices ``P_flat``) into ``Px``,
    those of C (``A_C_flat``) into ``Ax`` at ``A_C_pos``, bounds l = [lo; lb], u = [hi; ub]
    (:func:`_clip_into`). Returns whether P changed since ``Px_last`` (then updated)."""
    _clip_into(lo, hi, l, u, 0)
    _clip_into(lb, ub, l, u, lo.shape[0])
    Pf = P.reshape(-1)
    changed = False
    for k in range(P_flat.shape[0]):
        x = Pf[P_flat[k]]
        Px[k] = x
        if x != Px_last[k]:
            changed = True
    if changed:
        Px_last[:] = Px
    Cf = C.reshape(-1)
    for k in range(A_C_flat.shape[0]):
        Ax[A_C_pos[k]] = Cf[A_C_flat[k]]
    return changed


class QpBackendError(HeeltoeError, ValueError):
    """Unknown or unavailable QP back end."""


@dataclass(frozen=True)
class QpResult:
    """Solution of one QP: ``x`` (n,) or None, ``status`` and the solve wall time (s)."""

    x: np.ndarray | None
    status: str  # "solved" | "infeasible" | "error"
    solve_time_s: float
    message: str = ""


class DaqpBackend:
    """DAQP through its native dense call (no warm start needed: dual active set is fast).

    (``daqp.Model`` with per-tick ``update`` was tried: about 3 us faster per solve, but its
    solutions differ from ``daqp.solve`` by up to 0.3 N at the same settings.)

    ``eq_reduction``: DAQP's setting (-1 off, 0 automatic, 1 forced elimination of the
    equality rows before the active-set iterations). Off by default: on the ID QP
    (diagonal Hessian, 18 equality rows) the automatic mode tests every tick whether to
    eliminate (about 40 % of daqp's setup time) and then solves the same way as off, the
    same solutions to the last digit; forced elimination is slower still."""

    name = "daqp"

    def __init__(
        self, primal_tol: float = 1e-6, iter_limit: int = 1000, eq_reduction: int = -1
    ) -> None:
        import daqp

        self._daqp = daqp
        self.primal_tol = primal_tol
        self.iter_limit = iter_limit
        self.eq_reduction = eq_reduction
        self._nm: tuple[int, int] | None = None

    def solve(self, P, q, C, lo, hi, lb, ub) -> QpResult:
        n = q.size
        m = C.shape[0]
        # daqp's C code reads the arrays without checking their sizes: a mismatch would read
        # past their ends (undefined results), so it is a status here
        if (
            P.shape != (n, n)
            or C.shape != (m, n)
            or lo.size != m
            or hi.size != m
            or (lb.size != n or ub.size != n)
        ):
            shapes = f"P {P.shape}, q ({n},), C {C.shape}, lo/hi ({lo.size}, {hi.size})"
            return QpResult(None, "error", 0.0, f"daqp: inconsistent shapes: {shapes}")
        self._buffers(n, m)
        _daqp_bounds(
            np.concatenate((lb, lo)), np.concatenate((ub, hi)), self._bl, self._bu, self._sense
        )
        return self._solve_clipped(P, q, C)

    def _buffers(self, n: int, m: int) -> None:
        if self._nm != (n, m):
            self._nm = (n, m)
            self._bu = np.empty(n + m)
            self._bl = np.empty(n + m)
            self._sense = np.zeros(n + m, dtype=np.intc)  # = ctypes c_int

    def solve_stacked(self, P, q, C, lower, upper) -> QpResult:
        """:meth:`solve` with the bounds stacked: ``lower`` = [lb; lo], ``upper`` = [ub; hi]
        ((n + m,) each; what daqp takes, so two copies fewer per call)."""
        n, m = q.size, C.shape[0]
        if P.shape != (n, n) or C.shape != (m, n) or lower.size != n + m or upper.size != n + m:
            return QpResult(None, "error", 0.0, "daqp: inconsistent shapes of stacked bounds")
        self._buffers(n, m)
        _daqp_bounds(lower, upper, self._bl, self._bu, self._sense)
        return self._solve_clipped(P, q, C)

    def _solve_clipped(self, P, q, C) -> QpResult:
        """Solve with the bounds and senses set by :func:`_daqp_bounds`."""
        bu, bl, sense = self._bu, self._bl, self._sense
        if not C.flags.c_contiguous:
            C = np.ascontiguousarray(C)
        t0 = time.perf_counter()
        try:
            x, _, exitflag, _ = self._daqp.solve(
                P,
                q,
                C,
                bu,
                bl,
                sense,
                primal_tol=self.primal_tol,
                iter_limit=self.iter_limit,
                eq_reduction=self.eq_reduction,
            )
        except Exception as exc:  # back-end failure becomes a status, not a crash
            return QpResult(None, "error", time.perf_counter() - t0, f"daqp: {exc}")
        dt = time.perf_counter() - t0
        if exitflag > 0:
            return QpResult(np.asarray(x), "solved", dt)
        return QpResult(None, "infeasible", dt, f"daqp exitflag {exitflag}")


class OsqpBackend:
    """OSQP native: fixed sparsity pattern, value updates and warm start each tick.

    The pattern of P and C is fixed at the first solve: the caller may give the structural
    nonzeros with :meth:`set_pattern` (the ID QP does); otherwise P and C are taken dense.

    Termination is checked every ``check_termination`` iterations and rho adapted every
    ``adaptive_rho_interval`` (OSQP's defaults: 25 and automatic). Measured on 3000
    warm-started ID QPs of ``talos_short``: median / p99 15 / 25 iterations instead of
    25 / 50, median 200-235 us instead of 305-370 us per solve, and wrenches within 0.05 N
    of daqp's (p99 0.007 N instead of 0.018 N). ``benchmarks/bench_control.py`` gives the
    loop figures.
    """

    name = "osqp"

    def __init__(
        self,
        eps_abs: float = 1e-5,
        eps_rel: float = 1e-5,
        max_iter: int = 4000,
        check_termination: int = 5,
        adaptive_rho_interval: int = 25,
    ) -> None:
        import osqp
        import scipy.sparse as sp

        self._osqp = osqp
        self._sp = sp
        self.settings = dict(
            eps_abs=eps_abs,
            eps_rel=eps_rel,
            max_iter=max_iter,
            verbose=False,
            polishing=False,
            warm_starting=True,
            adaptive_rho=True,
            adaptive_rho_interval=adaptive_rho_interval,
            check_termination=check_termination,
        )
        self._solver = None
        self._raw = None
        self._shape: tuple[int, int] | None = None
        self._P_mask: np.ndarray | None = None
        self._C_mask: np.ndarray | None = None

    def set_pattern(self, P_mask: np.ndarray, C_mask: np.ndarray) -> None:
        """Structural nonzeros (bool) of P (n, n) and C (m, n); entries outside stay zero."""
        self._P_mask = np.triu(np.asarray(P_mask, bool))
        self._C_mask = np.asarray(C_mask, bool)
        self._solver = None

    def _setup(self, P, q, C, l, u) -> None:
        sp = self._sp
        n, m = q.size, C.shape[0]
        P_mask = self._P_mask if self._P_mask is not None else np.triu(np.ones((n, n), bool))
        C_mask = self._C_mask if self._C_mask is not None else np.ones((m, n), bool)
        A_mask = np.vstack((C_mask, np.eye(n, dtype=bool)))
        # csc order (column-major) of the stored entries; explicit zeros stay in the pattern
        self._P_idx = np.nonzero(P_mask.T)[::-1]
        self._A_idx = np.nonzero(A_mask.T)[::-1]
        P0 = sp.csc_matrix((np.ones(self._P_idx[0].size), self._P_idx), shape=(n, n))
        A0 = sp.csc_matrix((np.ones(self._A_idx[0].size), self._A_idx), shape=(m + n, n))
        P0.data[:] = P[self._P_idx]
        Cfull = np.vstack((C, np.eye(n)))
        A0.data[:] = Cfull[self._A_idx]
        s = self._osqp.OSQP()
        s.setup(P0, q, A0, l, u, **self.settings)
        self._solver = s
        self._shape = (n, m)
        # flat indices of the stored entries for the per-tick value updates: P, and the C
        # part of A (the identity rows of the bounds never change, entries keep their value)
        self._P_flat = np.ravel_multi_index(self._P_idx, (n, n))
        in_C = self._A_idx[0] < m
        self._A_C_pos = np.flatnonzero(in_C)
        self._A_C_flat = np.ravel_multi_index((self._A_idx[0][in_C], self._A_idx[1][in_C]), (m, n))
        self._Px = np.empty(self._P_flat.size)
        self._Px_last = P0.data.copy()  # the P values the solver holds
        self._Ax = A0.data.copy()
        # the C solver object of osqp's Python interface (its update/solve wrappers copy
        # and validate in Python: tens of us per tick); None: use the public interface
        raw = getattr(s, "_solver", None)
        needed = ("update_data_vec", "update_data_mat", "solve", "solution", "info")
        self._raw = raw if raw is not None and all(hasattr(raw, a) for a in needed) else None
        self._l = np.empty(m + n)
        self._u = np.empty(m + n)

    def solve(self, P, q, C, lo, hi, lb, ub) -> QpResult:
        n, m = q.size, C.shape[0]
        t0 = time.perf_counter()
        try:
            if self._solver is None or self._shape != (n, m):
                l, u = np.empty(m + n), np.empty(m + n)
                _clip_into(lo, hi, l, u, 0)
                _clip_into(lb, ub, l, u, m)
                self._setup(P, q, C, l, u)
            else:
                l, u, Px, Ax = self._l, self._u, self._Px, self._Ax
                P_changed = _osqp_values(
                    P,
                    C,
                    lo,
                    hi,
                    lb,
                    ub,
                    self._P_flat,
                    self._A_C_flat,
                    self._A_C_pos,
                    Px,
                    self._Px_last,
                    Ax,
                    l,
                    u,
                )
                raw = self._raw
                if raw is None:
                    self._solver.update(q=q, l=l, u=u, Px=Px, Ax=Ax)
                else:
                    # the C solver's own updates (what OSQP.update calls, without its
                    # Python-side copies; l, u are clipped above): P only when it changed
                    # (it does when a foot's contact changes), A every tick
                    raw.update_data_vec(q=q, l=l, u=u)
                    raw.update_data_mat(P_x=Px if P_changed else None, P_i=None, A_x=Ax, A_i=None)
            if self._raw is None:
                res = self._solver.solve(raise_error=False)
                x, status_name = res.x, res.info.status
            else:
                self._raw.solve()
                x, status_name = self._raw.solution.x, self._raw.info.status
        except Exception as exc:
            self._solver = None
            return QpResult(None, "error", time.perf_counter() - t0, f"osqp: {exc}")
        dt = time.perf_counter() - t0
        status = str(status_name).lower()
        ok = x is not None and np.all(np.isfinite(x))
        if ok and "solved" in status:
            return QpResult(np.array(x, dtype=float), "solved", dt, status)
        return QpResult(None, "infeasible", dt, f"osqp status {status_name}")


class QpsolversBackend:
    """Any ``qpsolvers`` solver, problem set up afresh every call."""

    def __init__(self, solver: str) -> None:
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise QpBackendError(
                f"QP back end 'qpsolvers:{solver}' is not available; installed qpsolvers "
                f"solvers: {', '.join(qpsolvers.available_solvers)}"
            )
        self._qpsolvers = qpsolvers
        self.solver = solver
        self.name = f"qpsolvers:{solver}"

    def solve(self, P, q, C, lo, hi, lb, ub) -> QpResult:
        eq = lo >= hi
        A, b = C[eq], hi[eq]
        Ci, loi, hii = C[~eq], lo[~eq], hi[~eq]
        up = hii < _INF
        dn = loi > -_INF
        G = np.vstack((Ci[up], -Ci[dn]))
        h = np.concatenate((hii[up], -loi[dn]))
        t0 = time.perf_counter()
        try:
            prob = self._qpsolvers.Problem(
                P, q, G, h, A, b, np.maximum(lb, -_INF), np.minimum(ub, _INF)
            )
            sol = self._qpsolvers.solve_problem(prob, solver=self.solver)
        except Exception as exc:
            return QpResult(None, "error", time.perf_counter() - t0, f"{self.name}: {exc}")
        dt = time.perf_counter() - t0
        if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
            return QpResult(np.asarray(sol.x), "solved", dt)
        return QpResult(None, "infeasible", dt, f"{self.name}: not found")


def make_backend(name: str):
    """The QP back end called ``name`` (see :data:`BACKENDS`)."""
    if name == "daqp":
        return DaqpBackend()
    if name == "osqp":
        return OsqpBackend()
    if name.startswith("qpsolvers:"):
        return QpsolversBackend(name.split(":", 1)[1])
    raise QpBackendError(
        f"unknown QP back end {name!r}; allowed: {', '.join(BACKENDS)} "
        "or qpsolvers:<any installed qpsolvers solver>"
    )


_BOX = None


def solve_box_qp(P: np.ndarray, q: np.ndarray, lb: np.ndarray, ub: np.ndarray):
    """min 1/2 x'Px + q'x s.t. lb <= x <= ub with DAQP; (n,) solution or None."""
    global _BOX
    if _BOX is None:
        _BOX = DaqpBackend()
    res = _BOX.solve(P, q, np.zeros((0, q.size)), np.zeros(0), np.zeros(0), lb, ub)
    return res.x

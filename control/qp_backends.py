"""QP back ends behind one interface.

Every back end solves the same dense problem

    min_x 1/2 x^T P x + q^T x
    s.t.  lo <= C x <= hi     (rows 0..n_eq-1 are equalities: lo == hi)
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
from ctypes import c_int
from dataclasses import dataclass

import numpy as np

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
    """DAQP through its native dense call (no warm start needed: dual active set is fast)."""

    name = "daqp"

    def __init__(self, primal_tol: float = 1e-6, iter_limit: int = 1000) -> None:
        import daqp

        self._daqp = daqp
        self.primal_tol = primal_tol
        self.iter_limit = iter_limit

    def solve(self, P, q, C, lo, hi, lb, ub, n_eq) -> QpResult:
        n = q.size
        m = C.shape[0]
        bu = np.empty(n + m)
        bl = np.empty(n + m)
        bu[:n] = np.minimum(ub, _INF)
        bl[:n] = np.maximum(lb, -_INF)
        bu[n:] = np.minimum(hi, _INF)
        bl[n:] = np.maximum(lo, -_INF)
        sense = np.zeros(n + m, dtype=c_int)
        sense[n : n + n_eq] = 5  # equality: active + immutable
        fixed = lb >= ub
        sense[:n][fixed] = 5
        t0 = time.perf_counter()
        try:
            x, _, exitflag, _ = self._daqp.solve(
                P,
                q,
                np.ascontiguousarray(C),
                bu,
                bl,
                sense,
                primal_tol=self.primal_tol,
                iter_limit=self.iter_limit,
            )
        except Exception as exc:  # back-end failure becomes a status, not a crash
            return QpResult(None, "error", time.perf_counter() - t0, f"daqp: {exc}")
        dt = time.perf_counter() - t0
        if exitflag > 0:
            return QpResult(np.asarray(x), "solved", dt)
        return QpResult(None, "infeasible", dt, f"daqp exitflag {exitflag}")


class OsqpBackend:
    """OSQP native: fixed dense sparsity pattern, value updates and warm start each tick."""

    name = "osqp"

    def __init__(self, eps_abs: float = 1e-5, eps_rel: float = 1e-5, max_iter: int = 4000) -> None:
        import osqp
        import scipy.sparse as sp

        self._osqp = osqp
        self._sp = sp
        self.settings = dict(
            eps_abs=eps_abs,
            eps_rel=eps_rel,
            max_iter=max_iter,
            verbose=False,
            polishing=True,
            warm_starting=True,
            adaptive_rho=True,
        )
        self._solver = None
        self._shape: tuple[int, int] | None = None

    def _setup(self, P, q, Cfull, l, u) -> None:
        sp = self._sp
        n = q.size
        m = Cfull.shape[0]
        # dense patterns (explicit ones so that zeros now do not vanish from the structure)
        self._P_pattern = sp.csc_matrix(np.triu(np.ones((n, n))))
        self._A_pattern = sp.csc_matrix(np.ones((m, n)))
        # csc data order: column-major over the stored entries
        Pp = self._P_pattern.tocoo()
        self._P_rows, self._P_cols = Pp.row, Pp.col
        Ap = self._A_pattern.tocoo()
        self._A_rows, self._A_cols = Ap.row, Ap.col
        # copies of the patterns keep explicit zeros in the structure
        P0 = self._P_pattern.copy()
        P0.data = P[self._P_rows, self._P_cols].astype(float)
        A0 = self._A_pattern.copy()
        A0.data = Cfull[self._A_rows, self._A_cols].astype(float)
        s = self._osqp.OSQP()
        s.setup(P0, q, A0, l, u, **self.settings)
        self._solver = s
        self._shape = (n, m)

    def solve(self, P, q, C, lo, hi, lb, ub, n_eq) -> QpResult:
        n = q.size
        Cfull = np.vstack((C, np.eye(n)))
        l = np.maximum(np.concatenate((lo, lb)), -_INF)
        u = np.minimum(np.concatenate((hi, ub)), _INF)
        t0 = time.perf_counter()
        try:
            if self._solver is None or self._shape != (n, Cfull.shape[0]):
                self._setup(P, q, Cfull, l, u)
            else:
                self._solver.update(
                    q=q,
                    l=l,
                    u=u,
                    Px=P[self._P_rows, self._P_cols],
                    Ax=Cfull[self._A_rows, self._A_cols],
                )
            res = self._solver.solve()
        except Exception as exc:
            self._solver = None
            return QpResult(None, "error", time.perf_counter() - t0, f"osqp: {exc}")
        dt = time.perf_counter() - t0
        status = str(res.info.status).lower()
        if res.x is not None and "solved" in status and "inaccurate" not in status:
            return QpResult(np.asarray(res.x).copy(), "solved", dt)
        if res.x is not None and "inaccurate" in status and np.all(np.isfinite(res.x)):
            return QpResult(np.asarray(res.x).copy(), "solved", dt, status)
        return QpResult(None, "infeasible", dt, f"osqp status {res.info.status}")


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

    def solve(self, P, q, C, lo, hi, lb, ub, n_eq) -> QpResult:
        A, b = C[:n_eq], hi[:n_eq]
        Ci, loi, hii = C[n_eq:], lo[n_eq:], hi[n_eq:]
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
    res = _BOX.solve(P, q, np.zeros((0, q.size)), np.zeros(0), np.zeros(0), lb, ub, 0)
    return res.x

"""``qpsolvers:<solver>``: any solver known to the ``qpsolvers`` package (``osqp``, ``daqp``,
``proxqp``, ``clarabel``, ...), the problem set up afresh every solve."""

from __future__ import annotations

import time

import numpy as np

from control.qp.base import INF, QpBackend, QpBackendError, QpProblem, QpSolution

PREFIX = "qpsolvers:"


class QpsolversBackend(QpBackend):
    """One ``qpsolvers`` solver: two-sided rows split into equalities and one-sided
    inequalities (qpsolvers' G x <= h, A x = b form)."""

    def __init__(self, solver: str) -> None:
        try:
            import qpsolvers
        except ImportError as exc:
            msg = f"QP back end '{PREFIX}{solver}' is not available: {exc}"
            raise QpBackendError(msg) from None
        if solver not in qpsolvers.available_solvers:
            raise QpBackendError(
                f"QP back end '{PREFIX}{solver}' is not available; installed qpsolvers "
                f"solvers: {', '.join(qpsolvers.available_solvers)}"
            )
        self._qpsolvers = qpsolvers
        self.solver = solver
        self.name = f"{PREFIX}{solver}"

    def _solve(self, problem: QpProblem) -> QpSolution:
        C, lo, hi = problem.C, problem.lo, problem.hi
        eq = lo >= hi
        A, b = C[eq], hi[eq]
        Ci, loi, hii = C[~eq], lo[~eq], hi[~eq]
        up = hii < INF
        dn = loi > -INF
        G = np.vstack((Ci[up], -Ci[dn]))
        h = np.concatenate((hii[up], -loi[dn]))
        t0 = time.perf_counter()
        prob = self._qpsolvers.Problem(
            problem.P,
            problem.q,
            G,
            h,
            A,
            b,
            np.maximum(problem.lb, -INF),
            np.minimum(problem.ub, INF),
        )
        sol = self._qpsolvers.solve_problem(prob, solver=self.solver)
        dt = time.perf_counter() - t0
        if sol.found and sol.x is not None and np.all(np.isfinite(sol.x)):
            return QpSolution(np.asarray(sol.x), "solved", dt)
        return QpSolution(None, "infeasible", dt, f"{self.name}: not found")

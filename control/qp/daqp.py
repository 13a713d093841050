"""``daqp``: DAQP (dual active set) through its native dense call, one call per solve.

No warm start is needed: the dual active set is fast on the ID QP. (``daqp.Model`` with
per-tick ``update`` was tried: about 3 us faster per solve, but its solutions differ from
``daqp.solve`` by up to 0.3 N at the same settings.)
"""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from control.qp.base import QpBackend, QpBackendError, QpProblem, QpSolution, clip_into


@njit(cache=True)
def _daqp_bounds(lower, upper, bl, bu, sense) -> None:
    """daqp's bounds: ``lower``/``upper`` clipped into ``bl``/``bu`` (:func:`clip_into`),
    and ``sense`` 5 (active and immutable: an equality) where lower >= upper, else 0."""
    clip_into(lower, upper, bl, bu, 0)
    for i in range(bl.shape[0]):
        sense[i] = 5 if bl[i] >= bu[i] else 0


class DaqpBackend(QpBackend):
    """DAQP's dense solve; bounds as DAQP takes them (stacked, the problem's own layout).

    ``eq_reduction``: DAQP's setting (-1 off, 0 automatic, 1 forced elimination of the
    equality rows before the active-set iterations). Off by default: on the ID QP
    (diagonal Hessian, 18 equality rows) the automatic mode tests every tick whether to
    eliminate (about 40 % of daqp's setup time) and then solves the same way as off, the
    same solutions to the last digit; forced elimination is slower still."""

    name = "daqp"

    def __init__(
        self, primal_tol: float = 1e-6, iter_limit: int = 1000, eq_reduction: int = -1
    ) -> None:
        try:
            import daqp
        except ImportError as exc:
            raise QpBackendError(f"QP back end 'daqp' is not available: {exc}") from None
        self._daqp = daqp
        self.primal_tol = primal_tol
        self.iter_limit = iter_limit
        self.eq_reduction = eq_reduction
        self._size = -1
        self._bu = self._bl = np.empty(0)
        self._sense = np.zeros(0, dtype=np.intc)

    def _solve(self, problem: QpProblem) -> QpSolution:
        size = problem.lower.shape[0]
        if self._size != size:
            self._size = size
            self._bu = np.empty(size)
            self._bl = np.empty(size)
            self._sense = np.zeros(size, dtype=np.intc)  # = ctypes c_int
        bu, bl, sense = self._bu, self._bl, self._sense
        _daqp_bounds(problem.lower, problem.upper, bl, bu, sense)
        C = problem.C
        if not C.flags.c_contiguous:
            C = np.ascontiguousarray(C)
        t0 = time.perf_counter()
        x, _, exitflag, _ = self._daqp.solve(
            problem.P,
            problem.q,
            C,
            bu,
            bl,
            sense,
            primal_tol=self.primal_tol,
            iter_limit=self.iter_limit,
            eq_reduction=self.eq_reduction,
        )
        dt = time.perf_counter() - t0
        if exitflag > 0:
            return QpSolution(np.asarray(x), "solved", dt)
        return QpSolution(None, "infeasible", dt, f"daqp exitflag {exitflag}")


_BOX: DaqpBackend | None = None


def solve_box_qp(P: np.ndarray, q: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> np.ndarray | None:
    """min 1/2 x'Px + q'x s.t. lb <= x <= ub with DAQP; (n,) solution or None."""
    global _BOX
    if _BOX is None:
        _BOX = DaqpBackend()
    res = _BOX.solve(QpProblem(P, q, np.zeros((0, q.size)), lb, ub))
    return res.x

"""``osqp``: OSQP's native interface, set up once with a fixed sparsity pattern; each solve
updates the matrix values and vectors in place and warm-starts from the previous solution."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numba import njit

from control.qp.base import QpBackend, QpBackendError, QpProblem, QpSolution, clip_into


@njit(cache=True)
def _osqp_values(P, C, lo, hi, lb, ub, P_flat, A_C_flat, A_C_pos, Px, Px_last, Ax, l, u) -> bool:
    """OSQP's per-tick data: the stored entries of P (flat indices ``P_flat``) into ``Px``,
    those of C (``A_C_flat``) into ``Ax`` at ``A_C_pos``, bounds l = [lo; lb], u = [hi; ub]
    (:func:`clip_into`). Returns whether P changed since ``Px_last`` (then updated)."""
    clip_into(lo, hi, l, u, 0)
    clip_into(lb, ub, l, u, lo.shape[0])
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


class OsqpBackend(QpBackend):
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
        try:
            import osqp
            import scipy.sparse as sp
        except ImportError as exc:
            raise QpBackendError(f"QP back end 'osqp' is not available: {exc}") from None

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
        self._solver: Any = None
        self._raw: Any = None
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

    def _reset(self) -> None:
        self._solver = None

    def _solve(self, problem: QpProblem) -> QpSolution:
        P, q, C = problem.P, problem.q, problem.C
        lo, hi, lb, ub = problem.lo, problem.hi, problem.lb, problem.ub
        n, m = q.size, C.shape[0]
        t0 = time.perf_counter()
        if self._solver is None or self._shape != (n, m):
            l, u = np.empty(m + n), np.empty(m + n)
            clip_into(lo, hi, l, u, 0)
            clip_into(lb, ub, l, u, m)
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
        dt = time.perf_counter() - t0
        status = str(status_name).lower()
        ok = x is not None and np.all(np.isfinite(x))
        if ok and "solved" in status:
            return QpSolution(np.array(x, dtype=float), "solved", dt, status)
        return QpSolution(None, "infeasible", dt, f"osqp status {status_name}")

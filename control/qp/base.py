"""The interface every QP back end implements.

A back end solves the dense problem

    min_x 1/2 x^T P x + q^T x
    s.t.  lo <= C x <= hi     (rows with lo == hi are equalities; +-inf: no bound)
          lb <= x <= ub

with P (n, n) symmetric positive (semi)definite, C (m, n). The bounds come stacked as the
:class:`QpProblem` holds them, ``lower`` = [lb; lo] and ``upper`` = [ub; hi] ((n + m,) each),
with views for each part. It returns a :class:`QpSolution`: ``status`` "solved" with ``x``
(n,), "infeasible" (the solver found none, or stopped without one) or "error" (malformed
problem, or the solver raised: the exception is rewrapped into the solution's ``message``,
never raised to the loop). A back end that cannot be made (unknown name, solver not
installed) raises :class:`QpBackendError` when it is created.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numba import njit

from planner.errors import HeeltoeError

#: the solvers' infinity: bounds beyond it are clipped to it
INF = 1.0e20


class QpBackendError(HeeltoeError, ValueError):
    """Unknown or unavailable QP back end."""


@dataclass(frozen=True)
class QpProblem:
    """One QP (the module docstring). The arrays may be the caller's buffers, rewritten
    between solves; a back end reads them during :meth:`QpBackend.solve` only.

    Attributes:
        P: (n, n) Hessian.
        q: (n,) linear term.
        C: (m, n) constraint matrix.
        lower: (n + m,) [lb; lo] (-inf: no bound).
        upper: (n + m,) [ub; hi] (+inf: no bound).
    """

    P: np.ndarray
    q: np.ndarray
    C: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    @property
    def n(self) -> int:
        return int(self.q.shape[0])

    @property
    def m(self) -> int:
        return int(self.C.shape[0])

    @property
    def lb(self) -> np.ndarray:
        return self.lower[: self.n]

    @property
    def ub(self) -> np.ndarray:
        return self.upper[: self.n]

    @property
    def lo(self) -> np.ndarray:
        return self.lower[self.n :]

    @property
    def hi(self) -> np.ndarray:
        return self.upper[self.n :]

    def shape_problem(self) -> str:
        """ "" if the shapes fit together, else what does not."""
        n, m = self.n, self.m
        if self.P.shape == (n, n) and self.C.shape[1:] == (n,):
            if self.lower.shape == (n + m,) and self.upper.shape == (n + m,):
                return ""
        return (
            f"inconsistent shapes: P {self.P.shape}, q ({n},), C {self.C.shape}, "
            f"lower {self.lower.shape}, upper {self.upper.shape}"
        )

    @classmethod
    def from_parts(cls, P, q, C, lo, hi, lb, ub) -> QpProblem:
        """A problem from separate bounds (copied into the stacked arrays)."""
        return cls(P, q, C, np.concatenate((lb, lo)), np.concatenate((ub, hi)))


@dataclass(frozen=True)
class QpSolution:
    """Solution of one QP: ``x`` (n,) or None, ``status`` ("solved", "infeasible", "error"),
    the solve wall time (s) and the solver's message."""

    x: np.ndarray | None
    status: str
    solve_time_s: float
    message: str = ""


class QpBackend(ABC):
    """A QP back end: :meth:`solve` checks the shapes, calls :meth:`_solve` and rewraps any
    exception the solver raises into an "error" solution."""

    #: the registry name (``control.qp.make_backend``)
    name: str = ""

    def set_pattern(self, P_mask: np.ndarray, C_mask: np.ndarray) -> None:  # noqa: B027
        """Structural nonzeros (bool) of P (n, n) and C (m, n) that every later problem keeps
        (entries outside are zero). Back ends with a fixed sparsity pattern use it; the
        default ignores it."""

    def solve(self, problem: QpProblem) -> QpSolution:
        bad = problem.shape_problem()
        if bad:
            return QpSolution(None, "error", 0.0, f"{self.name}: {bad}")
        t0 = time.perf_counter()
        try:
            return self._solve(problem)
        except Exception as exc:  # a back-end failure is a result, not a crash
            self._reset()
            return QpSolution(
                None, "error", time.perf_counter() - t0, f"{self.name}: {type(exc).__name__}: {exc}"
            )

    @abstractmethod
    def _solve(self, problem: QpProblem) -> QpSolution:
        """Solve a problem whose shapes fit (may raise: :meth:`solve` rewraps)."""

    def _reset(self) -> None:  # noqa: B027
        """Forget any state kept between solves (after an exception)."""


@njit(cache=True)
def clip_into(lo, hi, l, u, start) -> None:
    """``l``/``u`` from index ``start`` on: ``lo``/``hi`` clipped to +-1e20 (the solvers'
    infinity)."""
    for i in range(lo.shape[0]):
        l[start + i] = max(lo[i], -INF)
        u[start + i] = min(hi[i], INF)

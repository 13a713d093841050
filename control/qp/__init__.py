"""QP back ends behind one interface (:class:`control.qp.base.QpBackend`), one module each,
found through one registry.

Names accepted by :func:`make_backend`:

- ``daqp`` (default, :mod:`control.qp.daqp`): DAQP's native dense interface, one call per
  tick;
- ``osqp`` (:mod:`control.qp.osqp`): OSQP's native interface, fixed sparsity pattern, values
  updated in place and warm-started;
- ``qpsolvers:<solver>`` (:mod:`control.qp.qpsolvers`): any solver installed for
  ``qpsolvers``.

Adding a back end: a module here with a :class:`QpBackend` subclass (its ``name``, a
``_solve(problem) -> QpSolution``, optionally ``set_pattern`` and ``_reset``) and one line in
``_REGISTRY`` below (or a family entry in ``_FAMILIES`` for a prefix such as
``qpsolvers:``).
"""

from __future__ import annotations

from collections.abc import Callable

from control.qp.base import QpBackend, QpBackendError, QpProblem, QpSolution


def _daqp() -> QpBackend:
    from control.qp.daqp import DaqpBackend

    return DaqpBackend()


def _osqp() -> QpBackend:
    from control.qp.osqp import OsqpBackend

    return OsqpBackend()


def _qpsolvers(solver: str) -> QpBackend:
    from control.qp.qpsolvers import QpsolversBackend

    return QpsolversBackend(solver)


#: back-end name -> factory
_REGISTRY: dict[str, Callable[[], QpBackend]] = {"daqp": _daqp, "osqp": _osqp}
#: name prefix -> factory of the rest of the name (``qpsolvers:proxqp``)
_FAMILIES: dict[str, Callable[[str], QpBackend]] = {"qpsolvers:": _qpsolvers}

DEFAULT_BACKEND = "daqp"
#: the names the tests and benchmarks use (any installed ``qpsolvers:<solver>`` works too)
BACKENDS = (
    "daqp",
    "osqp",
    "qpsolvers:daqp",
    "qpsolvers:osqp",
    "qpsolvers:proxqp",
    "qpsolvers:clarabel",
)


def backend_names() -> tuple[str, ...]:
    """The registered names and families (``qpsolvers:<solver>``), for messages."""
    return tuple(_REGISTRY) + tuple(f"{p}<solver>" for p in _FAMILIES)


def make_backend(name: str) -> QpBackend:
    """The QP back end called ``name``.

    Raises:
        QpBackendError: unknown name (the message lists the valid ones) or a solver that is
            not installed.
    """
    if name in _REGISTRY:
        return _REGISTRY[name]()
    for prefix, factory in _FAMILIES.items():
        if name.startswith(prefix) and len(name) > len(prefix):
            return factory(name[len(prefix) :])
    raise QpBackendError(f"unknown QP back end {name!r}; allowed: {', '.join(backend_names())}")


__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "QpBackend",
    "QpBackendError",
    "QpProblem",
    "QpSolution",
    "backend_names",
    "make_backend",
]

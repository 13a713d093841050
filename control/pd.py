"""PD joint drive with a one-period delay (Section 4 of the paper).

tau = tau_des + Kp (q_des - q) + Kd (qd_des - qd), clipped to the motor limits. The torque
computed from the state at step k is applied to the simulator at step k+1, as in the paper
("control input computed in each simulation step was input to the simulator in the next
simulation step").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class PdGains:
    """Joint PD gains, (n_joints,) arrays in the actuated-joint order (N m/rad, N m s/rad)."""

    kp: np.ndarray
    kd: np.ndarray


def pd_torque_from_errors(
    gains: PdGains,
    tau_limit: np.ndarray,
    tau_des: np.ndarray,
    e_q: np.ndarray,
    e_qd: np.ndarray,
) -> np.ndarray:
    """(n,) tau_des + Kp e_q + Kd e_qd, clipped to +-tau_limit (n,), from the errors
    e_q = q_des - q and e_qd = qd_des - qd (n,)."""
    return _pd_clipped(gains.kp, gains.kd, tau_limit, tau_des, e_q, e_qd)


@njit(cache=True)
def _pd_clipped(kp, kd, tau_limit, tau_des, e_q, e_qd) -> np.ndarray:
    tau = np.empty(tau_des.shape[0])
    for i in range(tau.shape[0]):
        t = tau_des[i] + kp[i] * e_q[i] + kd[i] * e_qd[i]
        tau[i] = min(max(t, -tau_limit[i]), tau_limit[i])
    return tau


class DelayedDrive:
    """Holds the command for one period: :meth:`push` returns what to apply now.

    ``push(tau_k)`` stores the command computed at step k and returns the one computed at
    step k-1 (zeros, or ``initial``, before the first), so the simulator applies the torque
    of step k at step k+1.
    """

    def __init__(self, n: int, initial: np.ndarray | None = None) -> None:
        self._pending = np.zeros(n) if initial is None else np.asarray(initial, float).copy()

    @property
    def pending(self) -> np.ndarray:
        """The command that the next :meth:`push` will return (apply at the next step)."""
        return self._pending

    def push(self, tau: np.ndarray) -> np.ndarray:
        applied = self._pending
        self._pending = np.asarray(tau, dtype=float).copy()
        return applied

"""A first-order low-pass on the IK's feed-forward acceleration, joint by joint.

The IK's feed-forward acceleration ``a_ff = (v_k - v_(k-1)) / dt`` steps whenever one of its
bounds becomes active or inactive: the arms, at their acceleration limit tick after tick,
switch between +-a_max, and the ID QP's torque with them. Filtered, joint j tracks

    a_k = a_(k-1) + alpha_j (a_ff,k - a_(k-1)),    alpha_j = dt / (tau_j + dt),

the backward-Euler discretisation of tau_j a' + a = a_ff (a unit step reaches
1 - (1 - alpha_j)^n after n ticks, 1 - exp(-t / tau_j) as dt -> 0). Joints with tau_j = 0,
the floating base and every joint by default pass unchanged; the first call passes its input
and starts the filter there. The joint PD (``AccelerationParams.kp_joint``) still tracks the
IK's position and velocity, so only the feed-forward's high frequencies are lost.
"""

from __future__ import annotations

import numpy as np


class FeedForwardFilter:
    """First-order low-pass of the (nv,) feed-forward acceleration (module docstring).

    Args:
        tau: (nv - 6,) time constant per joint (s, 0: unfiltered), in the model's joint order.
        dt: control period (s).
    """

    def __init__(self, tau: np.ndarray, dt: float) -> None:
        tau = np.asarray(tau, dtype=float)
        if tau.ndim != 1 or not np.all(np.isfinite(tau) & (tau >= 0.0)):
            raise ValueError(f"FeedForwardFilter: tau must be (n,) finite and >= 0, got {tau!r}")
        self.index = 6 + np.flatnonzero(tau > 0.0)
        self.alpha = dt / (tau[tau > 0.0] + dt)
        self._state: np.ndarray | None = None

    @property
    def active(self) -> bool:
        """Whether some joint is filtered."""
        return self.index.size > 0

    def reset(self) -> None:
        """Forget the state: the next call passes its input."""
        self._state = None

    def __call__(self, a_ff: np.ndarray) -> np.ndarray:
        """The filtered acceleration (nv,) (a new array)."""
        out = np.array(a_ff, dtype=float)
        if not self.active:
            return out
        x = out[self.index]
        if self._state is None:
            self._state = x.copy()
        else:
            self._state += self.alpha * (x - self._state)
        out[self.index] = self._state
        return out

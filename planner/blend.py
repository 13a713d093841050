"""Quintic blending functions: how a replanned reference joins the one it replaces.

On sigma in [0, 1] (time over a window), with value, first and second derivative (in sigma):

- ``fade``: a correction that starts with value e0 and rate e1 (per window length) and is
  gone at the end with zero rate and acceleration: e0 H0 + e1 H1, H0(0) = 1, H1'(0) = 1,
  every other end value and derivative (up to the second) zero;
- ``rise``: a correction that starts at zero with zero rate and acceleration and ends with
  value e0 and rate e1: e0 P + e1 V, P(1) = 1, V'(1) = 1, every other end value and
  derivative zero.

Both keep a trajectory continuous in position, velocity and acceleration where they start
(``rise``) or end (``fade``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def rise(sigma: ArrayLike) -> tuple[np.ndarray, ...]:
    """(P, P', P'', V, V', V'') at sigma (clipped to [0, 1]); derivatives in sigma.

    P = 10 s^3 - 15 s^4 + 6 s^5, V = -4 s^3 + 7 s^4 - 3 s^5.
    """
    s = np.clip(np.asarray(sigma, dtype=float), 0.0, 1.0)
    s2 = s * s
    s3 = s2 * s
    P = s3 * (10.0 - 15.0 * s + 6.0 * s2)
    dP = s2 * (30.0 - 60.0 * s + 30.0 * s2)
    ddP = s * (60.0 - 180.0 * s + 120.0 * s2)
    V = s3 * (-4.0 + 7.0 * s - 3.0 * s2)
    dV = s2 * (-12.0 + 28.0 * s - 15.0 * s2)
    ddV = s * (-24.0 + 84.0 * s - 60.0 * s2)
    return P, dP, ddP, V, dV, ddV


def fade(sigma: ArrayLike) -> tuple[np.ndarray, ...]:
    """(H0, H0', H0'', H1, H1', H1'') at sigma (clipped to [0, 1]); derivatives in sigma.

    H0 = 1 - P, H1 = s - 6 s^3 + 8 s^4 - 3 s^5 (``rise``'s P).
    """
    s = np.clip(np.asarray(sigma, dtype=float), 0.0, 1.0)
    P, dP, ddP, _, _, _ = rise(s)
    s2 = s * s
    H1 = s - s2 * s * (6.0 - 8.0 * s + 3.0 * s2)
    dH1 = 1.0 - s2 * (18.0 - 32.0 * s + 15.0 * s2)
    ddH1 = -s * (36.0 - 96.0 * s + 60.0 * s2)
    return 1.0 - P, -dP, -ddP, H1, dH1, ddH1

"""Balance feedback: a moment that regulates the base link's angular velocity (Section 4).

n_bal = -K_w (omega_base - omega_ref), with omega_base the base angular rate measured by the
IMU gyro, expressed in world axes, and omega_ref the reference (zero: the IK keeps the trunk
upright and its yaw changes slowly). The moment is added to the desired contact wrenches,
shared between the feet by their weights (:mod:`control.wrench`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BalanceParams:
    """Gains of the angular-rate feedback (N m s/rad), per world axis x, y, z."""

    k_roll: float = 40.0
    k_pitch: float = 40.0
    k_yaw: float = 0.0


def balance_moment(
    params: BalanceParams,
    base_rot: np.ndarray,
    gyro: np.ndarray,
    omega_ref: np.ndarray | None = None,
) -> np.ndarray:
    """(3,) balance moment (N m, world axes).

    Args:
        base_rot: (3, 3) base orientation (from the IMU), body to world.
        gyro: (3,) base angular rate in the base BODY frame (rad/s), as the gyro reads it.
        omega_ref: (3,) reference angular rate, world axes (default zero).
    """
    omega = base_rot @ gyro
    if omega_ref is not None:
        omega = omega - omega_ref
    return -np.array([params.k_roll, params.k_pitch, params.k_yaw]) * omega

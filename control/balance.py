"""Balance feedback: a moment that regulates the base link's angular velocity (Section 4).

n_bal = -K_w (omega_base - omega_ref) - K_R e_R, with omega_base the base angular rate measured
by the IMU gyro, expressed in world axes, omega_ref the reference (zero: the IK keeps the trunk
upright and its yaw changes slowly), and e_R = log(R_base R_ref^T) the base orientation error
(world axes) against the IK's base orientation R_ref. The paper feeds back the angular rate
only (K_R = 0); the orientation term is our addition. The moment is added to the desired
contact wrenches, shared between the feet by their weights (:mod:`control.wrench`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numba import njit

from control.wrench import mat_vec


@dataclass(frozen=True)
class BalanceParams:
    """Gains of the angular-rate feedback (N m s/rad) and of the orientation feedback
    (N m/rad), per world axis x (roll), y (pitch), z (yaw)."""

    k_roll: float = 40.0
    k_pitch: float = 40.0
    k_yaw: float = 0.0
    kr_roll: float = 1000.0
    kr_pitch: float = 1000.0
    kr_yaw: float = 0.0


def balance_moment(
    params: BalanceParams,
    base_rot: np.ndarray,
    gyro: np.ndarray,
    omega_ref: np.ndarray | None = None,
    rot_ref: np.ndarray | None = None,
    rot_err: tuple[float, float, float] | None = None,
) -> np.ndarray:
    """(3,) balance moment (N m, world axes).

    Args:
        base_rot: (3, 3) base orientation (from the IMU), body to world.
        gyro: (3,) base angular rate in the base BODY frame (rad/s), as the gyro reads it.
        omega_ref: (3,) reference angular rate, world axes (default zero).
        rot_ref: (3, 3) reference base orientation (default: no orientation feedback).
        rot_err: e_R = log(R_base R_ref^T) (world axes) if the caller has it (instead of
            ``rot_ref``).
    """
    if rot_err is None and rot_ref is not None:
        rot_err = pin.log3(np.asarray(base_rot) @ rot_ref.T)
    out = np.empty(3)
    balance_law(
        balance_gains(params),
        base_rot,
        gyro,
        _ZERO3 if omega_ref is None else omega_ref,
        _ZERO3 if rot_err is None else rot_err,
        out,
    )
    return out


_ZERO3 = (0.0, 0.0, 0.0)


def balance_gains(params: BalanceParams) -> np.ndarray:
    """(6,) the gains of :func:`balance_law`: rate (roll, pitch, yaw), orientation (same)."""
    p = params
    return np.array((p.k_roll, p.k_pitch, p.k_yaw, p.kr_roll, p.kr_pitch, p.kr_yaw))


@njit(cache=True)
def balance_law(gains, base_rot, gyro, omega_ref, rot_err, out) -> None:
    """out (3,) = -K_w (R_base gyro - omega_ref) - K_R e_R (the module docstring), ``gains``
    (6,) = (K_w, K_R) diagonals (:func:`balance_gains`)."""
    w = mat_vec(base_rot, gyro)
    for i in range(3):
        out[i] = -gains[i] * (w[i] - omega_ref[i]) - gains[3 + i] * rot_err[i]

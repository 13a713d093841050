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
    ox, oy, oz = mat_vec(base_rot, gyro)
    if omega_ref is not None:
        rx, ry, rz = omega_ref.tolist()
        ox, oy, oz = ox - rx, oy - ry, oz - rz
    n0, n1, n2 = -params.k_roll * ox, -params.k_pitch * oy, -params.k_yaw * oz
    if rot_err is None and rot_ref is not None:
        rot_err = pin.log3(np.asarray(base_rot) @ rot_ref.T).tolist()
    if rot_err is not None and (params.kr_roll or params.kr_pitch or params.kr_yaw):
        e0, e1, e2 = rot_err
        n0 -= params.kr_roll * e0
        n1 -= params.kr_pitch * e1
        n2 -= params.kr_yaw * e2
    return np.array((n0, n1, n2))

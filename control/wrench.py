"""Desired contact wrenches from the plan (Section 4, Fig. 6 of the paper).

Each foot i carries the weight share w_i of the total contact force that the planned CoM
motion needs, f_i = w_i m (c''_ref + g), with its centre of pressure at that foot's reference
ZMP, in double support as well. The balance moment (see :mod:`control.balance`) is added in
proportion to the weights.

Wrench convention used across ``control``: a (6,) vector [force (3,); moment (3,)] in WORLD
axes, the moment taken about the MEASURED sole-frame origin of the foot, which is the point
of Pinocchio's ``LOCAL_WORLD_ALIGNED`` sole-frame Jacobian, so that ``J^T w`` is the
generalized force of the wrench.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Gravity vector (m/s^2), world frame.
GRAVITY = np.array([0.0, 0.0, -9.81])
_GRAVITY_Z = float(GRAVITY[2])

# The functions below run every control tick on 3-vectors; compiled (numba), each call costs
# well under a microsecond where numpy's call overhead alone is several. Vectors may be
# arrays or tuples of three floats, rotations (3, 3) arrays.


@njit(cache=True)
def mat_vec(R, x) -> tuple[float, float, float]:
    """R x for a rotation ``R`` (3, 3) and a (3,) ``x``, as a tuple."""
    return (
        R[0, 0] * x[0] + R[0, 1] * x[1] + R[0, 2] * x[2],
        R[1, 0] * x[0] + R[1, 1] * x[1] + R[1, 2] * x[2],
        R[2, 0] * x[0] + R[2, 1] * x[1] + R[2, 2] * x[2],
    )


@njit(cache=True)
def mat_t_vec(R, x) -> tuple[float, float, float]:
    """R^T x for a rotation ``R`` (3, 3) and a (3,) ``x``, as a tuple."""
    return (
        R[0, 0] * x[0] + R[1, 0] * x[1] + R[2, 0] * x[2],
        R[0, 1] * x[0] + R[1, 1] * x[1] + R[2, 1] * x[2],
        R[0, 2] * x[0] + R[1, 2] * x[1] + R[2, 2] * x[2],
    )


@njit(cache=True)
def in_frame(R, p, origin) -> tuple[float, float, float]:
    """R^T (p - origin): the (3,) point ``p`` in the frame at ``origin`` (3,) with rotation
    ``R`` (3, 3), as a tuple."""
    return mat_t_vec(R, (p[0] - origin[0], p[1] - origin[1], p[2] - origin[2]))


@njit(cache=True)
def cop_in_sole(zmp_ref, pos_ref, rot_ref) -> np.ndarray:
    """(3,) reference CoP of a foot in its REFERENCE sole frame: R_ref^T (zmp_ref - p_ref)."""
    x, y, z = in_frame(rot_ref, zmp_ref, pos_ref)
    return np.array((x, y, z))


@njit(cache=True)
def desired_wrench(weight, total_force, cop_sole, rot_meas, balance_moment) -> np.ndarray:
    """(6,) desired wrench of one foot (world axes, moment about the measured sole origin).

    Args:
        weight: the foot's planned weight ratio w_i in [0, 1].
        total_force: (3,) m (c''_ref - g), the total contact force of the plan (N).
        cop_sole: (3,) the foot's reference CoP in its sole frame (:func:`cop_in_sole`).
        rot_meas: (3, 3) measured sole-frame rotation (the CoP is carried with the foot).
        balance_moment: (3,) balance moment (N m, world), shared by weight.
    """
    fx, fy, fz = weight * total_force[0], weight * total_force[1], weight * total_force[2]
    rx, ry, rz = mat_vec(rot_meas, cop_sole)
    return np.array(
        (
            fx,
            fy,
            fz,
            (ry * fz - rz * fy) + weight * balance_moment[0],
            (rz * fx - rx * fz) + weight * balance_moment[1],
            (rx * fy - ry * fx) + weight * balance_moment[2],
        )
    )


@njit(cache=True)
def dcm_zmp_shift(k_dcm, omega, com, com_vel, com_ref, com_vel_ref) -> np.ndarray:
    """(3,) horizontal shift of the desired ZMP from divergent-component-of-motion feedback.

    With xi = c + c'/omega (LIPM, omega = sqrt(g/h), eq. (1)), xi' = omega (xi - p); choosing
    p = p_ref + (1 + k_dcm/omega) (xi - xi_ref) makes the DCM error decay as exp(-k_dcm t).
    This feedback is OUR addition to the paper's balance law (which only feeds back the base
    angular rate): without it nothing brings the measured CoM back to the plan.
    """
    gain = 1.0 + k_dcm / omega
    return np.array(
        (
            gain * (com[0] - com_ref[0] + (com_vel[0] - com_vel_ref[0]) / omega),
            gain * (com[1] - com_ref[1] + (com_vel[1] - com_vel_ref[1]) / omega),
            0.0,
        )
    )


@njit(cache=True)
def plan_force(mass, com, com_ref, com_acc_ref, zmp_z, shift, com_acc_z) -> np.ndarray:
    """(3,) total contact force: the plan's CoM acceleration plus LIPM feedback.

    f_z = m (c''_z + g) and f_xy = m c''_ref,xy + (f_z / (c_z - p_z)) (c - c_ref - shift)_xy,
    with ``shift`` the DCM shift of the desired ZMP (:func:`dcm_zmp_shift`). For a LIPM plan,
    c''_ref = omega^2 (c_ref - p_ref) (eq. (1)), this is the force along the line from the
    shifted ZMP p_ref + shift to the CoM (to the ratio of the measured to the planned height),
    with no moment about the CoM; for a plan whose CoM
    carries the whole-body correction of :mod:`control.dynamics_filter` it keeps the
    horizontal force that the corrected CoM motion needs instead of pointing it at the CoM.
    """
    fz = mass * (com_acc_z - _GRAVITY_Z)
    s = fz / (com[2] - zmp_z)
    return np.array(
        (
            mass * com_acc_ref[0] + s * (com[0] - com_ref[0] - shift[0]),
            mass * com_acc_ref[1] + s * (com[1] - com_ref[1] - shift[1]),
            fz,
        )
    )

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

#: Gravity vector (m/s^2), world frame.
GRAVITY = np.array([0.0, 0.0, -9.81])
_GRAVITY_Z = float(GRAVITY[2])


def floats(x) -> list[float] | tuple[float, ...]:
    """The entries of a (3,) vector as Python floats: ``x.tolist()`` for an array, ``x``
    itself for a sequence of floats (callers that have floats pass them)."""
    return x.tolist() if isinstance(x, np.ndarray) else x


def mat_vec(R, x, transpose: bool = False) -> tuple[float, float, float]:
    """R x (R^T x with ``transpose``) for a (3, 3) ``R`` (array or nested rows) and a (3,)
    ``x`` (array or floats), as Python floats: a numpy matmul costs several microseconds of
    call overhead on (3,) vectors."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = (
        R.tolist() if isinstance(R, np.ndarray) else R
    )
    if transpose:
        r01, r02, r10, r12, r20, r21 = r10, r20, r01, r21, r02, r12
    x0, x1, x2 = floats(x)
    return (
        r00 * x0 + r01 * x1 + r02 * x2,
        r10 * x0 + r11 * x1 + r12 * x2,
        r20 * x0 + r21 * x1 + r22 * x2,
    )


def mat_t_vec(R, x) -> tuple[float, float, float]:
    """R^T x for a (3, 3) ``R`` (array or nested rows) and a (3,) ``x``, as Python floats."""
    return mat_vec(R, x, True)


def in_frame(R, p: np.ndarray, origin: np.ndarray) -> tuple[float, float, float]:
    """R^T (p - origin): the (3,) point ``p`` in the frame at ``origin`` (3,) with rotation
    ``R`` (3, 3, array or nested rows), as Python floats."""
    px, py, pz = p.tolist()
    ox, oy, oz = origin.tolist()
    return mat_t_vec(R, (px - ox, py - oy, pz - oz))


def cop_in_sole(zmp_ref: np.ndarray, pos_ref: np.ndarray, rot_ref: np.ndarray) -> np.ndarray:
    """(3,) reference CoP of a foot in its REFERENCE sole frame: R_ref^T (zmp_ref - p_ref)
    (``rot_ref`` (3, 3) an array or its nested rows)."""
    return np.array(in_frame(rot_ref, zmp_ref, pos_ref))


def desired_wrench(
    weight: float,
    total_force: np.ndarray,
    cop_sole: np.ndarray,
    rot_meas: np.ndarray,
    balance_moment: np.ndarray,
) -> np.ndarray:
    """(6,) desired wrench of one foot (world axes, moment about the measured sole origin).

    Args:
        weight: the foot's planned weight ratio w_i in [0, 1].
        total_force: (3,) m (c''_ref - g), the total contact force of the plan (N).
        cop_sole: (3,) the foot's reference CoP in its sole frame (:func:`cop_in_sole`).
        rot_meas: (3, 3) measured sole-frame rotation (the CoP is carried with the foot).
        balance_moment: (3,) balance moment (N m, world), shared by weight.
    """
    fx, fy, fz = (weight * c for c in floats(total_force))
    rx, ry, rz = mat_vec(rot_meas, cop_sole)
    nx, ny, nz = floats(balance_moment)
    return np.array(
        (
            fx,
            fy,
            fz,
            (ry * fz - rz * fy) + weight * nx,
            (rz * fx - rx * fz) + weight * ny,
            (rx * fy - ry * fx) + weight * nz,
        )
    )


def dcm_zmp_shift(
    k_dcm: float,
    omega: float,
    com: np.ndarray,
    com_vel: np.ndarray,
    com_ref: np.ndarray | tuple[float, float, float],
    com_vel_ref: np.ndarray,
) -> np.ndarray:
    """(3,) horizontal shift of the desired ZMP from divergent-component-of-motion feedback.

    With xi = c + c'/omega (LIPM, omega = sqrt(g/h), eq. (1)), xi' = omega (xi - p); choosing
    p = p_ref + (1 + k_dcm/omega) (xi - xi_ref) makes the DCM error decay as exp(-k_dcm t).
    This feedback is OUR addition to the paper's balance law (which only feeds back the base
    angular rate): without it nothing brings the measured CoM back to the plan.
    """
    cx, cy, _ = floats(com)
    rx, ry, _ = floats(com_ref)
    vx, vy, _ = floats(com_vel)
    ux, uy, _ = floats(com_vel_ref)
    gain = 1.0 + k_dcm / omega
    return np.array(
        (gain * (cx - rx + (vx - ux) / omega), gain * (cy - ry + (vy - uy) / omega), 0.0)
    )


def plan_force(
    mass: float,
    com: np.ndarray,
    com_ref: np.ndarray | tuple[float, float, float],
    com_acc_ref: np.ndarray,
    zmp_z: float,
    shift: np.ndarray,
    com_acc_z: float,
) -> np.ndarray:
    """(3,) total contact force: the plan's CoM acceleration plus LIPM feedback.

    f_z = m (c''_z + g) and f_xy = m c''_ref,xy + (f_z / (c_z - p_z)) (c - c_ref - shift)_xy,
    with ``shift`` the DCM shift of the desired ZMP (:func:`dcm_zmp_shift`). For a LIPM plan,
    c''_ref = omega^2 (c_ref - p_ref) (eq. (1)), this is the force along the line from the
    shifted ZMP p_ref + shift to the CoM (to the ratio of the measured to the planned height),
    with no moment about the CoM; for a plan whose CoM
    carries the whole-body correction of :mod:`control.dynamics_filter` it keeps the
    horizontal force that the corrected CoM motion needs instead of pointing it at the CoM.
    """
    cx, cy, cz = floats(com)
    rx, ry, _ = floats(com_ref)
    ax, ay, _ = floats(com_acc_ref)
    sx, sy, _ = floats(shift)
    fz = mass * (com_acc_z - _GRAVITY_Z)
    s = fz / (cz - zmp_z)
    return np.array((mass * ax + s * (cx - rx - sx), mass * ay + s * (cy - ry - sy), fz))

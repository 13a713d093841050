"""Compiled (numba) arithmetic of the 1 kHz loop.

The controller's per-tick work is many small vector operations on 3-vectors, 3 x 3
rotations and 38-column Jacobians. In numpy each costs a microsecond of call overhead,
more than its arithmetic; here they are loops compiled once (``cache=True``: the machine
code is kept in ``__pycache__`` and reused by the next process).

Everything here is plain arithmetic on arrays; the Pinocchio calls stay with the callers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

#: below this angle (rad) log3 uses theta / sin(theta) ~ 1 + theta^2 / 6 (Pinocchio's
#: threshold, the cube root of the machine epsilon)
LOG3_TAYLOR = float(np.finfo(float).eps) ** (1.0 / 3.0)
#: above pi minus this angle (rad) log3 takes the axis from the symmetric part of R
LOG3_NEAR_PI = 1e-2


@njit(cache=True)
def log3_mul_t(A: np.ndarray, B: np.ndarray) -> tuple[float, float, float]:
    """``log3(A @ B.T)`` for rotations A, B (3, 3): the rotation vector (rad) of A B^T.

    theta from the trace; away from pi the axis is the skew part / (2 sin theta), near pi
    (where sin theta vanishes) it is the unit vector u of the symmetric part
    (R + R^T) / 2 = cos(theta) I + (1 - cos(theta)) u u^T, its sign from the skew part."""
    r00 = A[0, 0] * B[0, 0] + A[0, 1] * B[0, 1] + A[0, 2] * B[0, 2]
    r11 = A[1, 0] * B[1, 0] + A[1, 1] * B[1, 1] + A[1, 2] * B[1, 2]
    r22 = A[2, 0] * B[2, 0] + A[2, 1] * B[2, 1] + A[2, 2] * B[2, 2]
    r01 = A[0, 0] * B[1, 0] + A[0, 1] * B[1, 1] + A[0, 2] * B[1, 2]
    r10 = A[1, 0] * B[0, 0] + A[1, 1] * B[0, 1] + A[1, 2] * B[0, 2]
    r02 = A[0, 0] * B[2, 0] + A[0, 1] * B[2, 1] + A[0, 2] * B[2, 2]
    r20 = A[2, 0] * B[0, 0] + A[2, 1] * B[0, 1] + A[2, 2] * B[0, 2]
    r12 = A[1, 0] * B[2, 0] + A[1, 1] * B[2, 1] + A[1, 2] * B[2, 2]
    r21 = A[2, 0] * B[1, 0] + A[2, 1] * B[1, 1] + A[2, 2] * B[1, 2]
    s0, s1, s2 = r21 - r12, r02 - r20, r10 - r01
    c = 0.5 * ((r00 + r11 + r22) - 1.0)
    if c >= 1.0:
        theta = 0.0
    elif c <= -1.0:
        theta = math.pi
    else:
        theta = math.acos(c)
    if theta < math.pi - LOG3_NEAR_PI:
        if theta > LOG3_TAYLOR:
            t = 0.5 * theta / math.sin(theta)
        else:
            t = 0.5 * (1.0 + theta * theta / 6.0)
        return t * s0, t * s1, t * s2
    # near pi: u_i^2 = (R_ii - cos) / (1 - cos), the largest first for accuracy
    one_c = 1.0 - c
    d0, d1, d2 = r00 - c, r11 - c, r22 - c
    if d0 >= d1 and d0 >= d2:
        u0 = math.sqrt(max(d0, 0.0) / one_c)
        u1 = 0.5 * (r01 + r10) / (one_c * u0)
        u2 = 0.5 * (r02 + r20) / (one_c * u0)
        sign = 1.0 if s0 >= 0.0 else -1.0
    elif d1 >= d2:
        u1 = math.sqrt(max(d1, 0.0) / one_c)
        u0 = 0.5 * (r01 + r10) / (one_c * u1)
        u2 = 0.5 * (r12 + r21) / (one_c * u1)
        sign = 1.0 if s1 >= 0.0 else -1.0
    else:
        u2 = math.sqrt(max(d2, 0.0) / one_c)
        u0 = 0.5 * (r02 + r20) / (one_c * u2)
        u1 = 0.5 * (r12 + r21) / (one_c * u2)
        sign = 1.0 if s2 >= 0.0 else -1.0
    n = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    t = sign * theta / n
    return t * u0, t * u1, t * u2


# reassociation lets the inner products vectorise (about 20 % faster on 38 x 38); NaN and inf
# keep their meaning, so a non-positive pivot is still found
@njit(cache=True, fastmath={"reassoc", "contract"}, error_model="numpy")
def cholesky_solve(H: np.ndarray, g: np.ndarray, x: np.ndarray) -> bool:
    """Solve H x = g for symmetric positive definite H (n, n); ``H`` is overwritten by its
    lower Cholesky factor (read from its lower triangle). False if H is not positive
    definite (``x`` then undefined)."""
    n = H.shape[0]
    for j in range(n):
        s = H[j, j]
        for k in range(j):
            s -= H[j, k] * H[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        H[j, j] = d
        for i in range(j + 1, n):
            s = H[i, j]
            for k in range(j):
                s -= H[i, k] * H[j, k]
            H[i, j] = s / d
    for i in range(n):  # L y = g
        s = g[i]
        for k in range(i):
            s -= H[i, k] * x[k]
        x[i] = s / H[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= H[k, i] * x[k]
        x[i] = s / H[i, i]
    return True


@njit(cache=True)
def yaw_rotation(yaw: float) -> np.ndarray:
    """(3, 3) rotation about world z by ``yaw`` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array(((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))


@njit(cache=True)
def quat_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    """(3, 3) rotation of the unit quaternion w + x i + y j + z k, with the arithmetic of
    Eigen's ``toRotationMatrix`` (``pinocchio.Quaternion(...).matrix()``)."""
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    return np.array(
        (
            (1.0 - (tyy + tzz), txy - twz, txz + twy),
            (txy + twz, 1.0 - (txx + tzz), tyz - twx),
            (txz - twy, tyz + twx, 1.0 - (txx + tyy)),
        )
    )


@njit(cache=True)
def matrix_quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation ``R`` (3, 3): the algorithm of
    ``pinocchio.Quaternion(R)`` (Eigen's: from the trace when it is positive, else from the
    largest diagonal entry), normalised."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        t = math.sqrt(t + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        x, y, z = (R[2, 1] - R[1, 2]) * t, (R[0, 2] - R[2, 0]) * t, (R[1, 0] - R[0, 1]) * t
    else:
        i = 1 if R[1, 1] > R[0, 0] else 0
        if R[2, 2] > R[i, i]:
            i = 2
        j, k = (i + 1) % 3, (i + 2) % 3
        t = math.sqrt(R[i, i] - R[j, j] - R[k, k] + 1.0)
        c = np.empty(3)
        c[i] = 0.5 * t
        t = 0.5 / t
        w = (R[k, j] - R[j, k]) * t
        c[j] = (R[j, i] + R[i, j]) * t
        c[k] = (R[k, i] + R[i, k]) * t
        x, y, z = c[0], c[1], c[2]
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


@njit(cache=True)
def rotation_yaw(R: np.ndarray) -> float:
    """Yaw (rad) of the x axis of rotation ``R`` (3, 3) projected on the ground."""
    return math.atan2(R[1, 0], R[0, 0])


@njit(cache=True)
def halfway_yaw(yr, yl):
    """Yaw (rad) halfway between yaws ``yr`` and ``yl`` (shortest way round): floats, or
    arrays of one shape for many pairs at once."""
    return yr + 0.5 * np.arctan2(np.sin(yl - yr), np.cos(yl - yr))


@njit(cache=True)
def mean_foot_yaw(rot_r: np.ndarray, rot_l: np.ndarray) -> float:
    """Yaw (rad) halfway between the yaws of two rotations (3, 3) (shortest way round)."""
    return halfway_yaw(rotation_yaw(rot_r), rotation_yaw(rot_l))


@njit(cache=True)
def _foot_rows(b, r, v_ref, w_ref, p_ref, R_ref, p, R, k) -> None:
    """b[r:r+6] = [v_ref; w_ref] + k [p_ref - p; log3(R_ref R^T)]."""
    e0, e1, e2 = log3_mul_t(R_ref, R)
    for i in range(3):
        b[r + i] = v_ref[i] + k * (p_ref[i] - p[i])
    b[r + 3] = w_ref[0] + k * e0
    b[r + 4] = w_ref[1] + k * e1
    b[r + 5] = w_ref[2] + k * e2


@njit(cache=True)
def ik_velocity(
    A6,
    inv_mass,
    Jr,
    Jl,
    Jb,
    com_vel_ref,
    com_ref,
    com,
    pr_ref,
    Rr_ref,
    vr_ref,
    wr_ref,
    pr,
    Rr,
    pl_ref,
    Rl_ref,
    vl_ref,
    wl_ref,
    pl,
    Rl,
    Rb,
    gains,
    sqrt_w,
    col,
    h_diag,
    q_j,
    v_prev_j,
    q_targets,
    target_gains,
    v_max_j,
    acc_j,
    dt,
    Jw,
    H,
    g,
    bounds,
    v,
) -> float:
    """Velocity of the IK's weighted least squares (``control.ik`` module docstring).

    Task rows (21): CoM 0:3 (``A6[:3] * inv_mass``, the centroidal map's linear rows / m),
    right foot 3:9 and left foot 9:15 (``Jr``, ``Jl`` (6, nv), world-aligned), base
    orientation 15:18 (``Jb`` (6, nv), its angular rows), centroidal angular momentum
    18:21 (``A6[3:]``, target 0). Right-hand sides: reference velocity plus ``gains`` =
    (k_com, k_foot, k_base) times the error; the base's reference is upright at the yaw
    halfway between the reference feet. ``sqrt_w`` (21,): sqrt row weights, ``col`` (nv,):
    the column mask (0: locked joint), J_w = diag(sqrt_w) J diag(col). H = J_w^T J_w +
    diag(``h_diag``), g = J_w^T (b sqrt w) plus the posture term
    ``target_gains[0] (q_targets[0] - q_j)``.

    Bounds (``bounds`` (2, nv), rows upper, lower): the velocity limits ``v_max_j`` and the
    position limits reached at ``target_gains[1:]`` (limit_gain / dt) times the distance
    (``q_targets`` rows: posture, upper, lower limit); for joints with
    an acceleration limit ``acc_j`` a (inf: none), the braking bound
    |v| <= sqrt((a dt / 2)^2 + 2 a (d - a dt^2)) - a dt / 2 (d: distance to the limit) and
    v dt <= d replace the position bound, and |v - v_prev| <= a dt.

    Writes the unconstrained solution clipped to the bounds into ``v`` (nv,) and returns
    the largest bound violation before the clip (rad/s; inf if H is not positive definite).
    ``H`` then holds the Cholesky factor, ``Jw`` the weighted rows, ``g`` the gradient."""
    nv = v.shape[0]
    nj = q_j.shape[0]
    k_com, k_foot, k_base = gains[0], gains[1], gains[2]
    b = np.empty(21)
    for i in range(3):
        b[i] = com_vel_ref[i] + k_com * (com_ref[i] - com[i])
    _foot_rows(b, 3, vr_ref, wr_ref, pr_ref, Rr_ref, pr, Rr, k_foot)
    _foot_rows(b, 9, vl_ref, wl_ref, pl_ref, Rl_ref, pl, Rl, k_foot)
    # upright base at the mean reference yaw (shortest way round)
    e0, e1, e2 = log3_mul_t(yaw_rotation(mean_foot_yaw(Rr_ref, Rl_ref)), Rb)
    b[15], b[16], b[17] = k_base * e0, k_base * e1, k_base * e2
    b[18] = b[19] = b[20] = 0.0
    for i in range(3):
        w_c, w_a, w_b = sqrt_w[i] * inv_mass, sqrt_w[18 + i], sqrt_w[15 + i]
        for c in range(nv):
            Jw[i, c] = A6[i, c] * w_c * col[c]
            Jw[18 + i, c] = A6[3 + i, c] * w_a * col[c]
            Jw[15 + i, c] = Jb[3 + i, c] * w_b * col[c]
    for i in range(6):
        w_r, w_l = sqrt_w[3 + i], sqrt_w[9 + i]
        for c in range(nv):
            Jw[3 + i, c] = Jr[i, c] * w_r * col[c]
            Jw[9 + i, c] = Jl[i, c] * w_l * col[c]
    np.dot(Jw.T, Jw, H)
    for i in range(nv):
        H[i, i] += h_diag[i]
        g[i] = 0.0
    for r in range(21):
        br = b[r] * sqrt_w[r]
        for i in range(nv):
            g[i] += Jw[r, i] * br
    # joints: posture term, bounds (target_gains[1:] = limit_gain / dt)
    for i in range(6):
        bounds[0, i] = np.inf
        bounds[1, i] = -np.inf
    for j in range(nj):
        qj = q_j[j]
        g[6 + j] += target_gains[0, j] * (q_targets[0, j] - qj)
        ub = target_gains[1, j] * (q_targets[1, j] - qj)
        lb = target_gains[2, j] * (q_targets[2, j] - qj)
        a = acc_j[j]
        if a < np.inf:
            h = 0.5 * a * dt
            margin = a * dt * dt
            d_up = max(q_targets[1, j] - qj, 0.0)
            d_lo = max(qj - q_targets[2, j], 0.0)
            m_up = math.sqrt(2.0 * a * max(d_up - margin, 0.0) + h * h) - h
            m_lo = math.sqrt(2.0 * a * max(d_lo - margin, 0.0) + h * h) - h
            ub = min(min(m_up, d_up / dt), v_prev_j[j] + a * dt)
            lb = max(-min(m_lo, d_lo / dt), v_prev_j[j] - a * dt)
        ub = min(v_max_j[j], ub)
        lb = max(-v_max_j[j], lb)
        bounds[0, 6 + j] = ub
        bounds[1, 6 + j] = min(lb, ub)
    if not cholesky_solve(H, g, v):
        return np.inf
    violation = -np.inf
    for i in range(nv):
        ub, lb = bounds[0, i], bounds[1, i]
        violation = max(violation, v[i] - ub, lb - v[i])
        v[i] = min(max(v[i], lb), ub)
    return violation

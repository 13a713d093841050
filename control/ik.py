"""Whole-body inverse kinematics on generalized velocity (Section 4, Fig. 6 of the paper).

Every control tick the IK solves one weighted least-squares problem on the generalized
velocity ``v`` (Pinocchio tangent space, size ``nv``) of its own internal, purely kinematic
configuration (open loop: it is never re-anchored on the measured robot):

    min_v   w_com  |J_com v - (c'_ref + K_com (c_ref - c))|^2
          + w_foot |J_foot,i v - ([v_ref; w_ref]_i + K_foot e_i)|^2      (i = right, left)
          + w_base |J_base,rot v - K_base e_base|^2                      (upright trunk)
          + w_am   |A_ang v|^2                                           (centroidal ang. mom.)
          + w_post |v_j - K_post (q_j,ref - q_j)|^2                      (posture, joints only)
          + w_damp |v|^2
    s.t.    v_min <= v <= v_max   (joint velocity limits and position limits over one period,
                                   optionally acceleration limits: |v - v_prev| <= a_max dt)

``A_ang`` are the angular rows of the centroidal momentum matrix (``computeCentroidalMap``):
penalising them makes the arms swing against the legs without any scripted arm motion.
The solution is integrated with ``pinocchio.integrate`` over the control period; its output is
the desired joint configuration and velocity for the inverse dynamics and the PD drive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from control.qp_backends import solve_box_qp

_ZERO_AM = [0.0, 0.0, 0.0]


def cholesky_solve(L: np.ndarray, g: np.ndarray) -> np.ndarray | None:
    """Solve H x = g for symmetric positive definite H (n, n), given in ``L`` (C order),
    which is overwritten by its Cholesky factor (MuJoCo's ``mju_cholFactor`` /
    ``mju_cholSolve``: on 38 x 38 about half the time of LAPACK ``dposv`` through scipy,
    most of which is call overhead). Returns x (n,), or None if H is not positive definite."""
    if mujoco.mju_cholFactor(L, 0.0) < L.shape[0]:
        return None
    x = np.empty(L.shape[0])
    mujoco.mju_cholSolve(x, L, g)
    return x


@dataclass(frozen=True)
class IkParams:
    """Weights (dimensionless relative weights) and feedback gains (1/s) of the IK."""

    w_com: float = 1.0e4
    w_foot: float = 1.0e4
    w_base: float = 10.0
    w_am: float = 0.05  # yaw (vertical) component of the centroidal angular momentum
    #: roll and pitch components: 0 by default, the plan's CoM carries them instead
    #: (control.dynamics_filter); penalising them leans the torso into its pitch stop
    w_am_xy: float = 0.0
    w_posture: float = 1.0e-2
    w_damp: float = 1.0e-6
    k_com: float = 200.0
    k_foot: float = 200.0
    k_base: float = 20.0
    k_posture: float = 2.0
    #: fraction of the distance to a joint position limit that may be covered in one period
    limit_gain: float = 0.5
    #: joint velocity limits are scaled by this factor (margin against the hardware limit)
    velocity_limit_scale: float = 1.0
    #: further scale of the velocity limit of joints whose name starts with a prefix
    velocity_scale_by_prefix: tuple[tuple[str, float], ...] = (("arm_", 1.0),)
    #: joint acceleration limits (rad/s^2) by joint-name prefix: the velocity may change by at
    #: most this times the period per tick. The arms' 50 rad/s^2 is about what Talos's
    #: shoulder motors (22-45 N m) can give them; unlimited, the IK swung them (against the
    #: yaw momentum, and into their velocity limits) with many times that torque, and the
    #: saturated arms shook the trunk
    acc_limit_by_prefix: tuple[tuple[str, float], ...] = (("arm_", 50.0),)


def frame_chain(model: pin.Model, frame_id: int) -> list[int]:
    """Ids of the joints that move frame ``frame_id``, from the root outwards, without the
    universe and the floating base (joints 0 and 1)."""
    return [j for j in model.supports[model.frames[frame_id].parentJoint] if j > 1]


def yaw_rows(yaw: float) -> tuple[tuple[float, float, float], ...]:
    """Rows of the rotation about world z by ``yaw`` (rad), as Python floats."""
    c, s = math.cos(yaw), math.sin(yaw)
    return (c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)


def yaw_rotation(yaw: float) -> np.ndarray:
    """(3, 3) rotation about world z by ``yaw`` (rad): :func:`yaw_rows` as an array."""
    return np.array(yaw_rows(yaw))


def quat_rows(q: np.ndarray) -> tuple[tuple[float, float, float], ...]:
    """Rows of the rotation of a unit quaternion ``q`` (4,) in Pinocchio's order x y z w, as
    Python floats; the same arithmetic as ``pinocchio.Quaternion(q).matrix()``."""
    x, y, z, w = q.tolist()
    tx, ty, tz = 2.0 * x, 2.0 * y, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    return (
        (1.0 - (tyy + tzz), txy - twz, txz + twy),
        (txy + twz, 1.0 - (txx + tzz), tyz - twx),
        (txz - twy, tyz + twx, 1.0 - (txx + tyy)),
    )


#: below this angle (rad) log3 uses theta / sin(theta) ~ 1 + theta^2 / 6 (Pinocchio's
#: threshold, the cube root of the machine epsilon)
_LOG3_TAYLOR = float(np.finfo(float).eps) ** (1.0 / 3.0)


def log3_mul_t(A, B) -> tuple[float, float, float]:
    """``pinocchio.log3(A @ B.T)`` for rotations ``A``, ``B`` given as nested rows (3 x 3
    Python floats), as Python floats: Pinocchio's algorithm (theta from the trace, axis from
    the skew part), without the array conversions and products that cost several
    microseconds on 3 x 3 matrices. Near theta = pi it calls ``pinocchio.log3``."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = A
    (b00, b01, b02), (b10, b11, b12), (b20, b21, b22) = B
    # R = A B^T: R_ij = A_i . B_j; the trace and the skew part only
    tr = (
        (a00 * b00 + a01 * b01 + a02 * b02)
        + (a10 * b10 + a11 * b11 + a12 * b12)
        + (a20 * b20 + a21 * b21 + a22 * b22)
    )
    s0 = (a20 * b10 + a21 * b11 + a22 * b12) - (a10 * b20 + a11 * b21 + a12 * b22)
    s1 = (a00 * b20 + a01 * b21 + a02 * b22) - (a20 * b00 + a21 * b01 + a22 * b02)
    s2 = (a10 * b00 + a11 * b01 + a12 * b02) - (a00 * b10 + a01 * b11 + a02 * b12)
    c = 0.5 * (tr - 1.0)
    if c >= 1.0:
        theta = 0.0
    elif c <= -1.0:
        theta = math.pi
    else:
        theta = math.acos(c)
    if theta >= math.pi - 1e-2:  # axis from the symmetric part: Pinocchio's own branch
        return tuple(pin.log3(np.array(A) @ np.array(B).T).tolist())
    t = 0.5 * (theta / math.sin(theta) if theta > _LOG3_TAYLOR else 1.0 + theta * theta / 6.0)
    return t * s0, t * s1, t * s2


def transpose_rows(R) -> tuple[tuple[float, float, float], ...]:
    """Rows of R^T for a rotation ``R`` given as nested rows."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R
    return (r00, r10, r20), (r01, r11, r21), (r02, r12, r22)


def matrix_quat(R) -> tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w) of a rotation ``R`` (3, 3) (array or nested rows): the
    algorithm of ``pinocchio.Quaternion(R)`` (Eigen's), normalised, in Python floats."""
    (m00, m01, m02), (m10, m11, m12), (m20, m21, m22) = (
        R.tolist() if isinstance(R, np.ndarray) else R
    )
    t = m00 + m11 + m22
    if t > 0.0:
        t = math.sqrt(t + 1.0)
        w = 0.5 * t
        t = 0.5 / t
        x, y, z = (m21 - m12) * t, (m02 - m20) * t, (m10 - m01) * t
    else:
        m = ((m00, m01, m02), (m10, m11, m12), (m20, m21, m22))
        i = 1 if m11 > m00 else 0
        if m22 > m[i][i]:
            i = 2
        j, k = (i + 1) % 3, (i + 2) % 3
        t = math.sqrt(m[i][i] - m[j][j] - m[k][k] + 1.0)
        c = [0.0, 0.0, 0.0]
        c[i] = 0.5 * t
        t = 0.5 / t
        w = (m[k][j] - m[j][k]) * t
        c[j] = (m[j][i] + m[i][j]) * t
        c[k] = (m[k][i] + m[i][k]) * t
        x, y, z = c
    n = math.sqrt(x * x + y * y + z * z + w * w)
    return x / n, y / n, z / n, w / n


def rotation_yaw(R) -> float:
    """Yaw (rad) of the x axis of rotation ``R`` (3, 3) projected on the ground (``R`` an
    array or its nested rows)."""
    if isinstance(R, np.ndarray):
        return math.atan2(R[1, 0], R[0, 0])
    return math.atan2(R[1][0], R[0][0])


def mean_foot_yaw(rot_r: np.ndarray, rot_l: np.ndarray) -> float:
    """Yaw (rad) halfway between the two feet's yaws (shortest way round)."""
    yr, yl = rotation_yaw(rot_r), rotation_yaw(rot_l)
    return yr + 0.5 * math.atan2(math.sin(yl - yr), math.cos(yl - yr))


class WholeBodyIk:
    """Kinematic whole-body IK on its own configuration, one least-squares solve per tick.

    Args:
        model: Pinocchio model with a free-flyer root (``nq = nv + 1``, revolute joints).
        foot_frames: names of the right and left SOLE frames (x forward, z out of the sole).
        base_frame: name of the frame whose orientation is kept upright (the base link).
        q_posture: (nq,) posture reference (e.g. ``half_sitting``); its base part is unused.
        dt: control period (s).
        params: weights and gains.
        locked: names of joints held at their posture (v = 0), e.g. grippers.
    """

    def __init__(
        self,
        model: pin.Model,
        foot_frames: tuple[str, str],
        base_frame: str,
        q_posture: np.ndarray,
        dt: float,
        params: IkParams | None = None,
        locked: tuple[str, ...] = (),
    ) -> None:
        self._settings = (model, foot_frames, base_frame, q_posture, dt, params, locked)
        self.model = model
        self.data = model.createData()
        self.params = params or IkParams()
        self.dt = float(dt)
        self.foot_ids = tuple(model.getFrameId(n) for n in foot_frames)
        self.base_id = model.getFrameId(base_frame)
        for name, fid in zip(
            (*foot_frames, base_frame), (*self.foot_ids, self.base_id), strict=True
        ):
            if fid >= model.nframes:
                raise ValueError(f"IK: frame {name!r} is not in the Pinocchio model")
        self.q_posture = np.asarray(q_posture, dtype=float).copy()
        nv = model.nv
        self.q = self.q_posture.copy()
        self.v = np.zeros(nv)
        self.v_prev = np.zeros(nv)
        self.a_ff = np.zeros(nv)
        # joint limits, revolute joints: q index = v index + 1
        vmax = np.asarray(model.velocityLimit, dtype=float).copy()
        vmax[:6] = np.inf
        vmax[vmax > 1e6] = 1e6
        self.v_max = vmax * self.params.velocity_limit_scale
        for prefix, scale in self.params.velocity_scale_by_prefix:
            for j in range(2, model.njoints):
                if model.names[j].startswith(prefix):
                    self.v_max[model.joints[j].idx_v] *= scale
        self._init_acceleration_limits(model)
        self.q_lower = np.asarray(model.lowerPositionLimit, dtype=float)[7:].copy()
        self.q_upper = np.asarray(model.upperPositionLimit, dtype=float)[7:].copy()
        p = self.params
        # constant part of the Hessian: posture (joints) and damping
        self._h_const = np.eye(nv) * p.w_damp
        self._h_const[6:, 6:] += np.eye(nv - 6) * p.w_posture
        self.limit_hits = 0
        self.locked = np.array([model.joints[model.getJointId(n)].idx_v for n in locked], int)
        if self.locked.size:
            self.v_max[self.locked] = 0.0
        self._mass = float(pin.computeTotalMass(model))
        self._J = np.zeros((21, nv))
        w = np.empty(21)
        w[0:3] = p.w_com
        w[3:15] = p.w_foot
        w[15:18] = p.w_base
        w[18:20] = p.w_am_xy
        w[20] = p.w_am
        self._sqrt_w = np.sqrt(w)
        # preallocated work arrays of solve_velocity
        self._am = p.w_am > 0.0 or p.w_am_xy > 0.0
        col = np.ones(nv)
        if self.locked.size:
            col[self.locked] = 0.0
        self._W = self._sqrt_w[:, None] * col[None, :]
        self._Jw = np.empty((21, nv))
        self._bw = np.empty(21)
        self._H = np.empty((nv, nv))
        self._g = np.empty(nv)
        self._w_post_k = p.w_posture * p.k_posture
        self._neg_v_max = -self.v_max
        self._bounds = np.stack((self.v_max, self._neg_v_max))  # rows: ub, lb
        self._q_targets = np.stack((self.q_posture[7:], self.q_upper, self.q_lower))
        # rows: posture, upper, lower limit (the limits' fraction per period as a rate)
        self._target_gains = np.empty((3, nv - 6))
        self._target_gains[0] = self._w_post_k
        self._target_gains[1:] = p.limit_gain / self.dt
        self._tmp = np.empty((3, nv - 6))
        # joint parts (views) of the work arrays above, taken once
        self._v_max_j, self._neg_v_max_j = self.v_max[6:], self._neg_v_max[6:]
        self._ub_j, self._lb_j = self._bounds[0, 6:], self._bounds[1, 6:]
        self._g_j = self._g[6:]
        self._excess = np.empty((2, nv))

    def fresh(self) -> WholeBodyIk:
        """A new IK with the same model, frames, posture, period, weights and locked joints,
        at the posture (for replays that must not disturb this one)."""
        return WholeBodyIk(*self._settings)

    def reset(self, q: np.ndarray) -> None:
        """Restart from configuration ``q`` (nq,) at rest."""
        self.q = np.asarray(q, dtype=float).copy()
        self.v[:] = 0.0
        self.v_prev[:] = 0.0
        self.a_ff[:] = 0.0

    # ------------------------------------------------------------------ tasks
    def _foot_error(self, fid: int, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """(6,) [position error; rotation error (world, log map)] of frame ``fid``."""
        oMf = self.data.oMf[fid]
        e = np.empty(6)
        e[:3] = pos - oMf.translation
        e[3:] = pin.log3(rot @ oMf.rotation.T)
        return e

    def errors(self, sample) -> dict[str, np.ndarray]:
        """Task errors of the current internal configuration against ``sample`` (after a step)."""
        pin.framesForwardKinematics(self.model, self.data, self.q)
        com = pin.centerOfMass(self.model, self.data, self.q, False)
        return {
            "com": sample.com - com,
            "foot_r": self._foot_error(self.foot_ids[0], sample.foot_r_pos, sample.foot_r_rot),
            "foot_l": self._foot_error(self.foot_ids[1], sample.foot_l_pos, sample.foot_l_rot),
        }

    def solve_velocity(self, sample) -> np.ndarray:
        """(nv,) generalized velocity of the weighted least-squares problem at the current q."""
        model, data, p, q = self.model, self.data, self.params, self.q
        J = self._J  # stacked task rows, filled in place; right-hand sides b as floats
        if self._am:
            # centroidal map first: its forward pass serves the joint Jacobians below, its
            # linear rows are the CoM Jacobian times the mass (and it leaves the CoM in
            # data.com[0])
            Ag = pin.computeCentroidalMap(model, data, q)
            J[18:21] = Ag[3:]
            np.divide(Ag[:3], self._mass, out=J[0:3])
            pin.computeJointJacobians(model, data)
        else:
            pin.computeJointJacobians(model, data, q)
            J[0:3] = pin.jacobianCenterOfMass(model, data, False)
        # CoM (rows 0:3); the right-hand sides are built from Python floats (a numpy call on
        # a (3,) vector costs more than its arithmetic). Frame placements: getFrameJacobian
        # and updateFramePlacement compute one frame each (no updateFramePlacements: the
        # other frames are not used); updateFramePlacement returns the SE3 by value, cheaper
        # to read than an element of data.oMf
        k = p.k_com
        b = [
            v + k * (r - c)
            for v, r, c in zip(
                sample.com_vel.tolist(), sample.com.tolist(), data.com[0].tolist(), strict=True
            )
        ]
        # feet (rows 3:9 right, 9:15 left): [v_ref; w_ref] + K_foot [position; rotation error]
        fr, fl = self.foot_ids
        J[3:9] = pin.getFrameJacobian(model, data, fr, pin.LOCAL_WORLD_ALIGNED)
        J[9:15] = pin.getFrameJacobian(model, data, fl, pin.LOCAL_WORLD_ALIGNED)
        Mr = pin.updateFramePlacement(model, data, fr)
        Ml = pin.updateFramePlacement(model, data, fl)
        k = p.k_foot
        e = [
            r - m for r, m in zip(sample.foot_r_pos.tolist(), Mr.translation.tolist(), strict=True)
        ]
        e += log3_mul_t(sample.foot_r_rot.tolist(), Mr.rotation.tolist())
        e += [
            r - m for r, m in zip(sample.foot_l_pos.tolist(), Ml.translation.tolist(), strict=True)
        ]
        e += log3_mul_t(sample.foot_l_rot.tolist(), Ml.rotation.tolist())
        vf = (
            sample.foot_r_vel.tolist()
            + sample.foot_r_angvel.tolist()
            + sample.foot_l_vel.tolist()
            + sample.foot_l_angvel.tolist()
        )
        b += [v + k * x for v, x in zip(vf, e, strict=True)]
        # upright base, yaw halfway between the feet (rows 15:18)
        J[15:18] = pin.getFrameJacobian(model, data, self.base_id, pin.LOCAL_WORLD_ALIGNED)[3:]
        R_base_ref = yaw_rows(mean_foot_yaw(sample.foot_r_rot, sample.foot_l_rot))
        k = p.k_base
        R_b = pin.updateFramePlacement(model, data, self.base_id).rotation.tolist()
        b += [k * x for x in log3_mul_t(R_base_ref, R_b)]
        b += _ZERO_AM  # rows 18:21: zero centroidal angular momentum
        # sqrt weights per row; the columns of the locked joints are zero
        Jw, bw, H, g = self._Jw, self._bw, self._H, self._g
        np.multiply(J, self._W, out=Jw)
        np.multiply(b, self._sqrt_w, out=bw)
        np.matmul(Jw.T, Jw, out=H)
        H += self._h_const  # H is factored in place below (rebuilt if the box QP needs it)
        np.matmul(Jw.T, bw, out=g)
        # posture (row 0) and the position limits reached within limit_gain of a period (rows
        # 1, 2: upper, lower), one pass over the joints
        tmp = self._tmp
        np.subtract(self._q_targets, q[7:], out=tmp)
        tmp *= self._target_gains
        self._g_j += tmp[0]
        # bounds: velocity limits and those position limits
        bounds = self._bounds
        ub, lb = bounds[0], bounds[1]
        if self._acc_on:
            self._acceleration_bounds(tmp)
        np.minimum(self._v_max_j, tmp[1], out=self._ub_j)
        np.maximum(self._neg_v_max_j, tmp[2], out=self._lb_j)
        np.minimum(lb, ub, out=lb)
        v = cholesky_solve(H, g)
        if v is None:  # not positive definite (cannot happen with w_damp > 0)
            v = np.linalg.lstsq(self._hessian(), g, rcond=None)[0]
        # largest of v - ub and lb - v: one reduction over both rows
        excess = self._excess
        np.subtract(v, ub, out=excess[0])
        np.subtract(lb, v, out=excess[1])
        violation = excess.max()
        if violation > 1e-3:  # rad/s; smaller excursions are simply clipped
            self.limit_hits += 1
            vb = solve_box_qp(self._hessian(), -g, lb.copy(), ub.copy())
            if vb is not None:
                return vb
        if violation > 0.0:  # = np.clip(v, lb, ub) (lb <= ub), without its overhead
            np.maximum(v, lb, out=v)
            np.minimum(v, ub, out=v)
        return v

    def _init_acceleration_limits(self, model: pin.Model) -> None:
        """Per-joint constants of :meth:`_acceleration_bounds` from
        ``params.acc_limit_by_prefix`` (rows: upper, lower side)."""
        nv = model.nv
        acc = np.full(nv - 6, np.inf)
        for prefix, a_max in self.params.acc_limit_by_prefix:
            for j in range(2, model.njoints):
                if model.names[j].startswith(prefix):
                    acc[model.joints[j].idx_v - 6] = a_max
        limited = np.isfinite(acc)
        self._acc_on = bool(limited.any())
        if not self._acc_on:
            return
        gain = self.params.limit_gain
        if not gain > 0.0:
            raise ValueError(f"IK: acceleration limits need limit_gain > 0, got {gain!r}")
        # joints without a limit get finite stand-ins (a = 1) and are masked out
        dt = self.dt
        a_fin = np.where(limited, acc, 1.0)
        h = 0.5 * a_fin * dt
        self._acc_mask = np.tile(limited, (2, 1))
        self._acc_dv = np.where(limited, acc * dt, np.inf)  # (nj,) a dt, inf: no limit
        self._acc_two_a = np.tile(2.0 * a_fin, (2, 1))
        self._acc_h = np.tile(h, (2, 1))
        self._acc_h2 = self._acc_h**2
        self._acc_margin = np.tile(a_fin * dt * dt, (2, 1))
        self._acc_buf = np.empty((2, 2, nv - 6))  # work arrays (distance, bound)
        self._acc_vbuf = np.empty(nv - 6)
        self._acc_sign = np.array([[1.0], [-1.0]])
        self._acc_d_scale = self._acc_sign * (dt / gain)
        # beyond this distance to a limit both the braking bound and the position bound exceed
        # the velocity limit, which alone then bounds the joint (-inf: joints without a limit)
        vm = self.v_max[6:]
        far = np.maximum(((vm + h) ** 2 - h**2) / (2.0 * a_fin) + a_fin * dt**2, vm * dt / gain)
        self._acc_d_far = np.tile(np.where(limited, far * (1.0 + 1e-9), -np.inf), (2, 1))

    def _acceleration_bounds(self, tmp: np.ndarray) -> None:
        """Narrow the velocity bounds of the joints with an acceleration limit a: within a dt
        of the last velocity, and slow enough to stop at a position limit at a (replacing the
        position bounds, which would demand a harder stop). Braking by a dt per tick from v
        covers at most v^2 / (2a) + v dt / 2, so |v| <= sqrt((a dt / 2)^2 + 2 a d) - a dt / 2
        with d the distance to the limit, less a dt^2 (the most this continuous bound misjudges
        the discrete braking); and never past the limit within one tick, v dt <= d.

        ``tmp[1:]`` are the position bounds of :meth:`solve_velocity`, limit_gain (q_limit - q)
        / dt (upper, lower), from which d comes; the braking bounds replace them in place
        (masked) and the rate bounds narrow them, before they meet the velocity limits."""
        d, m = self._acc_buf
        np.multiply(tmp[1:], self._acc_d_scale, out=d)  # distances to the upper / lower limit
        if (d < self._acc_d_far).any():  # else the velocity limits alone bound these joints
            np.maximum(d, 0.0, out=d)
            np.subtract(d, self._acc_margin, out=m)
            np.maximum(m, 0.0, out=m)
            m *= self._acc_two_a
            m += self._acc_h2
            np.sqrt(m, out=m)
            m -= self._acc_h
            d *= 1.0 / self.dt
            np.minimum(m, d, out=m)
            m *= self._acc_sign
            np.copyto(tmp[1:], m, where=self._acc_mask)
        # within a dt of the last velocity (dv = inf for the joints without a limit)
        vj, u = self.v[6:], self._acc_vbuf
        np.add(vj, self._acc_dv, out=u)
        np.minimum(tmp[1], u, out=tmp[1])
        np.subtract(vj, self._acc_dv, out=u)
        np.maximum(tmp[2], u, out=tmp[2])

    def _hessian(self) -> np.ndarray:
        """(nv, nv) the Hessian of the last :meth:`solve_velocity` (a new array; the work
        buffer holds its Cholesky factor)."""
        H = self._Jw.T @ self._Jw
        H += self._h_const
        return H

    def step(self, sample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired state at the sample's time, then advance the configuration one period.

        The internal configuration q_k (integrated at the previous tick) is the IK's pose at
        the sample's time t_k; the velocity v_k tracks the sample from there, and
        q_{k+1} = integrate(q_k, v_k dt) is the pose for the next tick.

        Returns:
            q_des (nq,) = q_k, v_des (nv,) = v_k, a_ff (nv,): feed-forward acceleration
            (v_k - v_{k-1}) / dt. The arrays are fresh copies.
        """
        v = self.solve_velocity(sample)
        q_k = self.q
        self.q = pin.integrate(self.model, q_k, v * self.dt)
        self.a_ff = (v - self.v) / self.dt
        self.v_prev = self.v
        self.v = v
        return q_k, v, self.a_ff

    def converge(self, sample, iterations: int = 200) -> np.ndarray:
        """Solve the IK for a fixed ``sample`` to convergence (initialisation); returns q."""
        for _ in range(iterations):
            self.step(sample)
        self.v[:] = 0.0
        self.a_ff[:] = 0.0
        return self.q

"""Whole-body inverse kinematics on generalized velocity (Section 4, Fig. 6 of the paper).

Every control tick the IK solves one weighted least-squares problem on the generalized
velocity ``v`` (Pinocchio tangent space, size ``nv``) of its own internal, purely kinematic
configuration (open loop: it is never re-anchored on the measured robot):

    min_v   w_com  |J_com v - (c'_ref + K_com (c_ref - c))|^2
          + w_foot |J_foot,i v - ([v_ref; w_ref]_i + K_foot e_i)|^2      (i = right, left)
          + w_base |J_base,rot v - K_base e_base|^2                      (upright trunk;
                                                                          its yaw row: w_base_yaw)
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

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from control.kernels import ik_velocity
from control.qp.daqp import solve_box_qp
from planner.footsteps import GroundMotion, rot_z
from planner.plan import PlanSample


@dataclass(frozen=True)
class IkParams:
    """Weights (dimensionless relative weights) and feedback gains (1/s) of the IK."""

    w_com: float = 1.0e4
    w_foot: float = 1.0e4
    w_base: float = 10.0
    #: weight of the base's yaw row (world z) in place of ``w_base``: a small one lets the
    #: pelvis turn about the vertical, which lengthens the reach of a long step
    #: (docs/controller.md, "Letting the pelvis turn")
    w_base_yaw: float = 10.0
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
    #: joint acceleration limits (rad/s^2) by joint group, replacing the robot's
    #: (``models.RobotDescription.acc_limits``; resolved by :func:`control.joints.joint_setup`)
    acc_limits: tuple[tuple[str, float], ...] = ()
    #: joints held at the posture, replacing the robot's ``ik_locked`` (None: the robot's)
    locked_joints: tuple[str, ...] | None = None
    #: posture weights by joint group, replacing ``w_posture`` for that group's joints
    #: (resolved by :func:`control.joints.joint_setup`); a stiffer posture makes a group's
    #: joints dearer to the least squares, so that the others meet the CoM and foot rows
    posture_weights: tuple[tuple[str, float], ...] = ()


def frame_chain(model: pin.Model, frame_id: int) -> list[int]:
    """Ids of the joints that move frame ``frame_id``, from the root outwards, without the
    universe and the floating base (joints 0 and 1)."""
    return [j for j in model.supports[model.frames[frame_id].parentJoint] if j > 1]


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
        acc_limit: (nv - 6,) joint acceleration limits (rad/s^2, inf: none): the velocity
            changes by at most this times the period per tick, with a braking bound at the
            position limits (:func:`control.kernels.ik_velocity`).
        posture_weight: (nv - 6,) each joint's posture weight (None: ``params.w_posture``
            for every joint).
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
        acc_limit: np.ndarray | None = None,
        posture_weight: np.ndarray | None = None,
    ) -> None:
        self._settings = (
            model, foot_frames, base_frame, q_posture, dt, params, locked, acc_limit,
            posture_weight,
        )  # fmt: skip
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
        self.v_max = vmax
        self._init_acceleration_limits(model, acc_limit)
        self.q_lower = np.asarray(model.lowerPositionLimit, dtype=float)[7:].copy()
        self.q_upper = np.asarray(model.upperPositionLimit, dtype=float)[7:].copy()
        p = self.params
        # constant (diagonal) part of the Hessian: posture (joints) and damping
        w_post = np.full(nv - 6, p.w_posture)
        if posture_weight is not None:
            w_post = np.asarray(posture_weight, dtype=float).copy()
            if w_post.shape != (nv - 6,) or not (np.isfinite(w_post).all() and (w_post >= 0).all()):
                raise ValueError(f"IK: posture_weight must be finite, >= 0, of shape ({nv - 6},)")
        self._h_diag = np.full(nv, p.w_damp)
        self._h_diag[6:] += w_post
        self.limit_hits = 0
        #: whether the last solve's bounds changed its velocity by more than 1e-3 rad/s (it
        #: was solved again as a box QP: a joint at its velocity, position or acceleration
        #: bound, the other joints re-optimised around it)
        self.bounded = False
        self.locked = np.array([model.joints[model.getJointId(n)].idx_v for n in locked], int)
        if self.locked.size:
            self.v_max[self.locked] = 0.0
        self._mass = float(pin.computeTotalMass(model))
        w = np.empty(21)
        w[0:3] = p.w_com
        w[3:15] = p.w_foot
        w[15:17] = p.w_base
        w[17] = p.w_base_yaw
        w[18:20] = p.w_am_xy
        w[20] = p.w_am
        self._sqrt_w = np.sqrt(w)
        # preallocated work arrays of solve_velocity
        self._am = p.w_am > 0.0 or p.w_am_xy > 0.0
        col = np.ones(nv)
        if self.locked.size:
            col[self.locked] = 0.0
        self._col = col
        self._Jw = np.empty((21, nv))
        self._H = np.empty((nv, nv))
        self._g = np.empty(nv)
        self._w_post_k = w_post * p.k_posture
        self._bounds = np.stack((self.v_max, -self.v_max))  # rows: ub, lb
        self._q_targets = np.stack((self.q_posture[7:], self.q_upper, self.q_lower))
        # rows: posture, upper, lower limit (the limits' fraction per period as a rate)
        self._target_gains = np.empty((3, nv - 6))
        self._target_gains[0] = self._w_post_k
        self._target_gains[1:] = p.limit_gain / self.dt
        self._v_max_j = self.v_max[6:]
        self._gains = np.array((p.k_com, p.k_foot, p.k_base))
        self._inv_mass = 1.0 / self._mass
        self._A6 = np.zeros((6, nv))  # CoM rows (times the mass) without the centroidal map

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

    def move(self, motion: GroundMotion) -> None:
        """Move the internal configuration rigidly by ``motion`` without moving any joint:
        the IK's world follows a reference that was moved (a replanned plan re-anchored on
        the measured feet). The base's velocities are in its own frame (Pinocchio's
        free-flyer tangent): unchanged."""
        q = self.q
        q[:3] = motion.point(q[:3])
        if motion.yaw:
            rot = pin.Quaternion(q[6], q[3], q[4], q[5]).toRotationMatrix()
            quat = pin.Quaternion(rot_z(motion.yaw) @ rot)
            q[3:7] = quat.coeffs()

    # ------------------------------------------------------------------ tasks
    def _foot_error(self, fid: int, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
        """(6,) [position error; rotation error (world, log map)] of frame ``fid``."""
        oMf = self.data.oMf[fid]
        e = np.empty(6)
        e[:3] = pos - oMf.translation
        e[3:] = pin.log3(rot @ oMf.rotation.T)
        return e

    def errors(self, sample: PlanSample) -> dict[str, np.ndarray]:
        """Task errors of the current internal configuration against ``sample`` (after a step)."""
        pin.framesForwardKinematics(self.model, self.data, self.q)
        com = pin.centerOfMass(self.model, self.data, self.q, False)
        return {
            "com": sample.com - com,
            "foot_r": self._foot_error(self.foot_ids[0], sample.foot_r_pos, sample.foot_r_rot),
            "foot_l": self._foot_error(self.foot_ids[1], sample.foot_l_pos, sample.foot_l_rot),
        }

    def solve_velocity(self, sample: PlanSample) -> np.ndarray:
        """(nv,) generalized velocity of the weighted least-squares problem at the current q."""
        model, data, q = self.model, self.data, self.q
        if self._am:
            # centroidal map first: its forward pass serves the joint Jacobians below, its
            # linear rows are the CoM Jacobian times the mass (and it leaves the CoM in
            # data.com[0])
            A6 = pin.computeCentroidalMap(model, data, q)
            pin.computeJointJacobians(model, data)
        else:
            pin.computeJointJacobians(model, data, q)
            A6 = self._A6  # angular rows stay zero (their weights are zero)
            np.multiply(pin.jacobianCenterOfMass(model, data, False), self._mass, out=A6[:3])
        # frame Jacobians and placements: getFrameJacobian and updateFramePlacement compute
        # one frame each (no updateFramePlacements: the other frames are not used)
        fr, fl, fb = self.foot_ids[0], self.foot_ids[1], self.base_id
        lwa = pin.LOCAL_WORLD_ALIGNED
        Mr = pin.updateFramePlacement(model, data, fr)
        Ml = pin.updateFramePlacement(model, data, fl)
        v = np.empty(model.nv)
        s = sample
        violation = ik_velocity(
            A6,
            self._inv_mass,
            pin.getFrameJacobian(model, data, fr, lwa),
            pin.getFrameJacobian(model, data, fl, lwa),
            pin.getFrameJacobian(model, data, fb, lwa),
            s.com_vel,
            s.com,
            data.com[0],
            s.foot_r_pos,
            s.foot_r_rot,
            s.foot_r_vel,
            s.foot_r_angvel,
            Mr.translation,
            Mr.rotation,
            s.foot_l_pos,
            s.foot_l_rot,
            s.foot_l_vel,
            s.foot_l_angvel,
            Ml.translation,
            Ml.rotation,
            pin.updateFramePlacement(model, data, fb).rotation,
            self._gains,
            self._sqrt_w,
            self._col,
            self._h_diag,
            q[7:],
            self.v[6:],
            self._q_targets,
            self._target_gains,
            self._v_max_j,
            self._acc_j,
            self.dt,
            self._Jw,
            self._H,
            self._g,
            self._bounds,
            v,
        )
        ub, lb = self._bounds
        self.bounded = False
        if violation == np.inf:  # H not positive definite (cannot happen with w_damp > 0)
            v = np.linalg.lstsq(self._hessian(), self._g, rcond=None)[0]
            violation = max(float((v - ub).max()), float((lb - v).max()))
            np.clip(v, lb, ub, out=v)
        if violation > 1e-3:  # rad/s; smaller excursions are simply clipped (by ik_velocity)
            self.limit_hits += 1
            self.bounded = True
            vb = solve_box_qp(self._hessian(), -self._g, lb.copy(), ub.copy())
            if vb is not None:
                return vb
        return v

    def _init_acceleration_limits(self, model: pin.Model, acc_limit: np.ndarray | None) -> None:
        """``self._acc_j`` (nv - 6,): each joint's acceleration limit (rad/s^2, inf: none),
        for :func:`ik_velocity`."""
        nj = model.nv - 6
        acc = np.full(nj, np.inf) if acc_limit is None else np.asarray(acc_limit, float).copy()
        if acc.shape != (nj,):
            raise ValueError(f"IK: acc_limit must have shape ({nj},), got {acc.shape}")
        gain = self.params.limit_gain
        if np.isfinite(acc).any() and not gain > 0.0:
            raise ValueError(f"IK: acceleration limits need limit_gain > 0, got {gain!r}")
        self._acc_j = acc

    def _hessian(self) -> np.ndarray:
        """(nv, nv) the Hessian of the last :meth:`solve_velocity` (a new array; the work
        buffer holds its Cholesky factor)."""
        H = self._Jw.T @ self._Jw
        H[np.diag_indices_from(H)] += self._h_diag
        return H

    def step(self, sample: PlanSample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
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

    def converge(self, sample: PlanSample, iterations: int = 200) -> np.ndarray:
        """Solve the IK for a fixed ``sample`` to convergence (initialisation); returns q."""
        for _ in range(iterations):
            self.step(sample)
        self.v[:] = 0.0
        self.a_ff[:] = 0.0
        return self.q

"""MuJoCo <-> Pinocchio state and torque conversion, by joint name.

Conventions (both models have a free-flyer root, then 1-DoF joints in different orders):

- MuJoCo ``qpos = [p (3), quat w x y z (4), joints...]``, ``qvel = [v (3) WORLD frame,
  w (3) BODY frame, joints...]``.
- Pinocchio ``q = [p (3), quat x y z w (4), joints...]``, ``v = [v (3) BODY frame, w (3) BODY
  frame, joints...]`` (the free flyer's spatial velocity expressed in the base frame).

So ``v_lin_pin = R^T qvel[0:3]`` with R the base orientation, angular velocities are equal,
and joint coordinates are permuted by name.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
from numba import njit

from control.kernels import matrix_quat, quat_matrix
from planner.errors import HeeltoeError


@njit(cache=True)
def quat_wxyz_to_matrix(q: np.ndarray) -> np.ndarray:
    """(4,) unit quaternion w x y z (MuJoCo's order) -> (3, 3) rotation matrix."""
    return quat_matrix(q[1], q[2], q[3], q[0])


@njit(cache=True)
def base_from_imu(
    site_quat: np.ndarray,
    R_bS: np.ndarray,
    site_gyro: np.ndarray,
    w_rel: np.ndarray,
    vel_world: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
) -> None:
    """The base's orientation and velocity from an IMU on a link above it.

    ``site_quat`` (4,) w x y z: the IMU's orientation (world); ``R_bS`` (3, 3): the IMU axes
    in the base frame and ``w_rel`` (3,): the IMU's rate relative to the base, in base axes
    (both from the joints between them); ``site_gyro`` (3,): the gyro (IMU axes);
    ``vel_world`` (3,): the base's linear velocity (world). Writes the base orientation
    R_site R_bS^T into ``q[3:7]`` (x y z w), its rate R_bS gyro - w_rel (base axes) into
    ``v[3:6]`` and the linear velocity R_base^T vel_world into ``v[0:3]``."""
    R_site = quat_wxyz_to_matrix(site_quat)
    R = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            R[i, j] = (
                R_site[i, 0] * R_bS[j, 0] + R_site[i, 1] * R_bS[j, 1] + R_site[i, 2] * R_bS[j, 2]
            )
    q[3], q[4], q[5], q[6] = matrix_quat(R)
    for i in range(3):
        v[3 + i] = (
            R_bS[i, 0] * site_gyro[0] + R_bS[i, 1] * site_gyro[1] + R_bS[i, 2] * site_gyro[2]
        ) - w_rel[i]
        v[i] = R[0, i] * vel_world[0] + R[1, i] * vel_world[1] + R[2, i] * vel_world[2]


@njit(cache=True)
def _gather(dst: np.ndarray, dst_idx: np.ndarray, src: np.ndarray, src_idx: np.ndarray) -> None:
    for i in range(dst_idx.shape[0]):
        dst[dst_idx[i]] = src[src_idx[i]]


class JointMap:
    """Index maps between a MuJoCo model and a Pinocchio model of the same robot.

    Attributes:
        joint_names: actuated (1-DoF) joint names in Pinocchio order.
        n_joints: their number.
        mj_qadr, mj_dadr: (n_joints,) MuJoCo qpos / qvel index of each joint (Pinocchio order).
        pin_qadr, pin_dadr: (n_joints,) Pinocchio q / v index of each joint.
        ctrl_index: (n_joints,) MuJoCo actuator index driving each joint (Pinocchio order).
    """

    def __init__(self, mj_model: mujoco.MjModel, pin_model: pin.Model) -> None:
        if mj_model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or mj_model.jnt_qposadr[0] != 0:
            raise HeeltoeError("MuJoCo model: joint 0 must be the free root joint")
        if pin_model.joints[1].shortname() != "JointModelFreeFlyer":
            raise HeeltoeError("Pinocchio model: joint 1 must be a free flyer")
        self.nq_mj, self.nv_mj = mj_model.nq, mj_model.nv
        self.nq_pin, self.nv_pin = pin_model.nq, pin_model.nv
        self.nu = mj_model.nu
        names = []
        mj_q, mj_d, pin_q, pin_d = [], [], [], []
        for jid in range(2, pin_model.njoints):
            name = pin_model.names[jid]
            jm = pin_model.joints[jid]
            if jm.nq != 1 or jm.nv != 1:
                raise HeeltoeError(f"Pinocchio joint {name!r}: only 1-DoF joints are supported")
            mid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)
            if mid < 0:
                raise HeeltoeError(
                    f"joint {name!r} of the Pinocchio model is not in the MuJoCo model"
                )
            names.append(name)
            mj_q.append(mj_model.jnt_qposadr[mid])
            mj_d.append(mj_model.jnt_dofadr[mid])
            pin_q.append(jm.idx_q)
            pin_d.append(jm.idx_v)
        if len(names) != mj_model.njnt - 1:
            raise HeeltoeError(
                f"MuJoCo model has {mj_model.njnt - 1} non-root joints, Pinocchio {len(names)}"
            )
        self.joint_names: tuple[str, ...] = tuple(names)
        self.n_joints = len(names)
        self.mj_qadr = np.array(mj_q, dtype=np.int64)
        self.mj_dadr = np.array(mj_d, dtype=np.int64)
        self.pin_qadr = np.array(pin_q, dtype=np.int64)
        self.pin_dadr = np.array(pin_d, dtype=np.int64)
        # actuator driving each joint (gear must be 1 so ctrl is the joint torque)
        ctrl = np.full(self.n_joints, -1, dtype=np.int64)
        dof_of = {
            int(mj_model.jnt_dofadr[mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, n)]): i
            for i, n in enumerate(names)
        }
        for a in range(mj_model.nu):
            if mj_model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
                continue
            j = mj_model.actuator_trnid[a, 0]
            i = dof_of.get(int(mj_model.jnt_dofadr[j]))
            if i is not None:
                if mj_model.actuator_gear[a, 0] != 1.0:
                    raise HeeltoeError(f"actuator {a}: gear must be 1 for torque control")
                ctrl[i] = a
        missing = [names[i] for i in np.flatnonzero(ctrl < 0)]
        if missing:
            raise HeeltoeError(f"MuJoCo model has no actuator for joints: {', '.join(missing)}")
        self.ctrl_index = ctrl
        self._qbuf = np.zeros(4)
        self._vbuf = np.zeros(3)

    def encoders_to_pin(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The joint part of :meth:`mj_to_pin`: q (nq,) with the base position and the joint
        angles, v (nv,) with the joint rates. The base orientation ``q[3:7]`` and the base
        velocity ``v[0:6]`` are left UNSET (the caller fills them, e.g. from an IMU)."""
        q = np.empty(self.nq_pin)
        v = np.empty(self.nv_pin)
        q[0:3] = qpos[0:3]
        _gather(q, self.pin_qadr, qpos, self.mj_qadr)
        _gather(v, self.pin_dadr, qvel, self.mj_dadr)
        return q, v

    def mj_to_pin(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo (qpos (nq_mj,), qvel (nv_mj,)) -> Pinocchio (q (nq,), v (nv,))."""
        q, v = self.encoders_to_pin(qpos, qvel)
        quat = qpos[3:7]
        q[3:6] = quat[1:4]
        q[6] = quat[0]
        mujoco.mju_negQuat(self._qbuf, quat / np.sqrt(quat @ quat))  # conjugate: world -> base
        mujoco.mju_rotVecQuat(self._vbuf, qvel[0:3], self._qbuf)
        v[0:3] = self._vbuf
        v[3:6] = qvel[3:6]
        return q, v

    def pin_to_mj(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio (q (nq,), v (nv,)) -> MuJoCo (qpos (nq_mj,), qvel (nv_mj,))."""
        qpos = np.empty(self.nq_mj)
        qvel = np.empty(self.nv_mj)
        qpos[0:3] = q[0:3]
        quat = np.array([q[6], q[3], q[4], q[5]])
        qpos[3:7] = quat
        mujoco.mju_rotVecQuat(
            self._vbuf, np.ascontiguousarray(v[0:3], dtype=float), quat / np.sqrt(quat @ quat)
        )
        qvel[0:3] = self._vbuf
        qvel[3:6] = v[3:6]
        qpos[self.mj_qadr] = q[self.pin_qadr]
        qvel[self.mj_dadr] = v[self.pin_dadr]
        return qpos, qvel

    def joint_positions_mj(self, qpos: np.ndarray) -> np.ndarray:
        """(n_joints,) joint angles in Pinocchio order from MuJoCo qpos."""
        return qpos[self.mj_qadr]

    def joint_velocities_mj(self, qvel: np.ndarray) -> np.ndarray:
        """(n_joints,) joint rates in Pinocchio order from MuJoCo qvel."""
        return qvel[self.mj_dadr]

    def tau_to_ctrl(self, tau: np.ndarray) -> np.ndarray:
        """(n_joints,) joint torques in Pinocchio's actuated order -> MuJoCo ctrl (nu,)."""
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.n_joints,):
            raise HeeltoeError(f"tau has shape {tau.shape}; expected ({self.n_joints},)")
        ctrl = np.zeros(self.nu)
        self.write_ctrl(ctrl, tau)
        return ctrl

    def write_ctrl(self, ctrl: np.ndarray, tau: np.ndarray) -> None:
        """Write (n_joints,) joint torques into MuJoCo ``ctrl`` (nu,) in place, unchecked (the
        per-tick form of :meth:`tau_to_ctrl`; actuators that drive no joint are not touched)."""
        ctrl[self.ctrl_index] = tau

    def ctrl_to_tau(self, ctrl: np.ndarray) -> np.ndarray:
        """MuJoCo ctrl (nu,) -> (n_joints,) torques in Pinocchio's actuated order."""
        return np.asarray(ctrl, dtype=float)[self.ctrl_index]

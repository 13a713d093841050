"""The 1 ms whole-body controller (Fig. 6 of the paper): IK -> wrench -> ID QP -> PD.

One :meth:`WholeBodyController.step` per control tick takes the plan sample and the measured
state (Pinocchio ``q`` (nq,), ``v`` (nv,) built from the joint encoders, the base IMU for the
orientation and angular rate, and the simulator for base position and linear velocity) and
returns the joint torques to apply ONE PERIOD LATER (the caller applies them through
:class:`control.pd.DelayedDrive`).

Order of the actuated joints: Pinocchio's joint order (``model.names[2:]``), one DoF each.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numba import njit

from control.balance import BalanceParams, balance_gains, balance_law
from control.ff_filter import FeedForwardFilter
from control.id_qp import ContactGeometry, IdQp, IdQpInput, IdQpParams
from control.ik import IkParams, frame_chain
from control.joints import joint_setup, robot_ik
from control.kernels import log3_mul_t, quat_matrix, rotation_yaw, yaw_rotation
from control.pd import pd_torque_from_errors
from control.qp import DEFAULT_BACKEND, make_backend
from control.reach_height import ReachHeightParams
from control.wrench import (
    GRAVITY,
    cop_in_sole,
    dcm_zmp_shift,
    desired_wrench,
    mat_t_vec,
    mat_vec,
    plan_force,
)
from models.description import RobotDescription
from planner.footsteps import GroundMotion
from planner.plan import PlanSample

_G = -float(GRAVITY[2])  # m/s^2
_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False


@dataclass(frozen=True)
class AccelerationParams:
    """Feedback in the accelerations the ID QP tracks (Section 4 of the paper's Fig. 6 loop:
    IK -> inverse dynamics).

    qdd_des = a_ff + kp_joint (q_des - q) + kd_joint (qd_des - qd) for the joints (1/s^2,
    1/s); the base orientation gets the same law towards the IK's upright base with
    ``kp_base``/``kd_base`` (weighted by ``IdQpParams.w_qdd_base_ang``); ``kd_contact`` (1/s)
    damps the loaded soles' velocity error in their desired acceleration. ``ff_filter_s``:
    (joint group, time constant tau (s)) of a first-order low-pass on the IK's ``a_ff`` of
    that group's joints (:mod:`control.ff_filter`; none listed: unfiltered)."""

    kp_joint: float = 200.0
    kd_joint: float = 28.0
    kp_base: float = 100.0
    kd_base: float = 20.0
    kd_contact: float = 20.0
    ff_filter_s: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class ComFeedbackParams:
    """CoM feedback in the desired contact wrenches (our addition to the paper's law).

    ``k_dcm`` (1/s): DCM feedback on the desired ZMP (:func:`control.wrench.dcm_zmp_shift`; 0
    leaves the paper's law). ``kp_z``/``kd_z`` (1/s^2, 1/s): CoM height feedback in the
    vertical force. ``feet_relative``: the plan is taken relative to the measured support
    feet (the weighted displacement of the loaded soles from their planned positions), not in
    absolute world coordinates."""

    k_dcm: float = 3.0
    kp_z: float = 100.0
    kd_z: float = 20.0
    feet_relative: bool = True


@dataclass(frozen=True)
class ContactParams:
    """Which feet the ID QP treats as loaded, and their contact regions.

    ``early_touchdown``: a swing foot that the plan lowers and that already touches the
    ground is loaded with a zero desired wrench (see :meth:`WholeBodyController.step`).
    ``rolling_pitch_rad``: above this planned |pitch| a foot's contact region is its contact
    line instead of the flat rectangle; ``rolling_blend_rad`` > 0: the region shrinks from the
    rectangle to the line over this much more pitch (linearly in |pitch|), so that the
    contact's constraints change continuously instead of switching in one tick (0: switch;
    0.02 rad against 0: talos_heeltoe / talos_fast_hold ZMP RMS 10.7 / 13.5 -> 10.5 / 13.8 mm,
    torque variance above 20 Hz unchanged)."""

    early_touchdown: bool = True
    rolling_pitch_rad: float = 0.005
    rolling_blend_rad: float = 0.02


@dataclass(frozen=True)
class ControllerParams:
    """The whole controller's parameters, one set per stage of the loop.

    ``ik``: the IK's tasks; ``accel``: the accelerations the ID QP tracks; ``com`` and
    ``balance``: feedback in the desired wrenches; ``contact``: loaded feet and contact
    regions; ``qp``: the ID QP's weights and contact model; ``reach``: the plan's CoM lowered
    where it takes a leg beyond its reach, before the loop (:mod:`control.reach_height`);
    ``pd_gains``: (gain group, kp
    (N m/rad), kd (N m s/rad)) replacing the robot's PD gains of that group
    (``models.RobotDescription.pd_gains``); ``qp_backend``: the QP back end
    (:func:`control.qp.make_backend`)."""

    ik: IkParams = field(default_factory=IkParams)
    accel: AccelerationParams = field(default_factory=AccelerationParams)
    com: ComFeedbackParams = field(default_factory=ComFeedbackParams)
    balance: BalanceParams = field(default_factory=BalanceParams)
    contact: ContactParams = field(default_factory=ContactParams)
    qp: IdQpParams = field(default_factory=IdQpParams)
    reach: ReachHeightParams = field(default_factory=ReachHeightParams)
    pd_gains: tuple[tuple[str, float, float], ...] = ()
    #: (joint group, share of its motors' limits) replacing ``QP_TORQUE_LIMITS`` group by
    #: group: the ID QP's torques stay within that share of the limits (0: no bound)
    qp_torque_limits: tuple[tuple[str, float], ...] = ()
    qp_backend: str = DEFAULT_BACKEND


#: the ID QP's torque bounds by joint group, as shares of the motors' limits (groups not
#: listed: no bound; the drive clips at the limits anyway). The legs plan with up to twice
#: their limits: bounded at 1.0, talos_fast_hold and six variants of it fall (the plan asks
#: the stance hip for more than its motor gives), at 1.5 they walk with talos_fast_hold's
#: ZMP RMS 17.3 mm instead of 14.6, at 2.0 with 13.8. The arms are not bounded: the arm
#: swing the IK asks for is beyond their motors, and bounded at 1.0 (4.0) talos_heeltoe's
#: ZMP RMS goes from 10.3 to 20.7 mm and four (one) of the shipped walks fall
#: (docs/controller.md, "Torques within the motors' limits").
QP_TORQUE_LIMITS: dict[str, float] = {"legs": 2.0, "torso": 1.0}


def qp_torque_bounds(
    robot: RobotDescription,
    names: tuple[str, ...],
    tau_limit: np.ndarray,
    params: ControllerParams,
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The ID QP's torque bounds (n_j,) (N m; inf where a joint's group has none) and the PD
    torque they keep room for (n_j,) (``IdQpParams.pd_share`` of the limits where bounded,
    0 elsewhere), from ``QP_TORQUE_LIMITS`` with ``params.qp_torque_limits``; (None, None)
    when no joint is bounded. ``names``: the joints, in the order of ``tau_limit``."""
    shares = dict(QP_TORQUE_LIMITS)
    shares.update(params.qp_torque_limits)
    share = np.array([shares.get(robot.joint_group(n), 0.0) for n in names])
    bounded = share > 0.0
    if not bounded.any():
        return None, None
    bounds = np.where(bounded, share * tau_limit, np.inf)
    room = np.where(bounded, params.qp.pd_share * tau_limit, 0.0)
    return bounds, room


@dataclass(frozen=True)
class SoleRegion:
    """Flat contact region of a sole in its sole frame (m): x_min..x_max, |y| <= half_width."""

    x_min: float
    x_max: float
    half_width: float


@dataclass(frozen=True)
class ControlOutput:
    """One tick's output, joint arrays in Pinocchio joint order (n_joints = nv - 6)."""

    tau: np.ndarray  # PD + feed-forward, clipped: apply at the NEXT step
    tau_des: np.ndarray  # ID QP torque
    tau_pd: np.ndarray  # the PD feedback's torque Kp e_q + Kd e_v (before the clip)
    q_des: np.ndarray  # (nq,) IK configuration
    v_des: np.ndarray  # (nv,) IK velocity
    wrench: np.ndarray  # (12,) QP contact wrenches [right; left]
    wrench_des: np.ndarray  # (12,) desired wrenches
    qp_status: str
    qp_solve_time_s: float
    stage_times_s: tuple[float, float, float, float]  # ik, dynamics terms, qp, pd
    ik_bounded: bool = False  # the IK's bounds changed its velocity (WholeBodyIk.bounded)


@njit(cache=True)
def centroidal_targets(
    a_ff,
    q,
    v,
    q_des,
    v_des,
    base_rot,
    gyro,
    com,
    com_vel,
    com_plan,
    com_vel_ref,
    com_acc_ref,
    zmp_z,
    p_r,
    p_l,
    p_r_plan,
    p_l_plan,
    w_r,
    w_l,
    gains,
    balance,
    qdd_des,
    e_q,
    e_v,
    out,
) -> None:
    """The loop's whole-body targets between the IK and the ID QP.

    ``gains`` (9,): kp_acc, kd_acc, kp_base, kd_base, k_dcm, kp_com_z, kd_com_z, mass,
    feet_relative (1 or 0); ``balance`` (6,): :func:`control.balance.balance_gains`.
    Writes the joint errors ``e_q`` = q_des - q, ``e_v`` = v_des - v (joints); ``qdd_des``
    (nv,): the IK's feed-forward ``a_ff`` plus joint PD and, for the base rotation, PD
    towards the IK's base orientation (log(R_base^T R_ik), local axes); ``out`` (9,): the
    balance moment (:func:`control.balance.balance_law` with the same orientation error in
    world axes), the total contact force (:func:`control.wrench.plan_force`, vertical with
    CoM height feedback) and the DCM shift of the ZMP (:func:`control.wrench.dcm_zmp_shift`,
    0 with k_dcm = 0). With feet_relative, the plan's CoM moves by the weighted displacement
    of the soles ``p_r``, ``p_l`` (measured) from ``p_r_plan``, ``p_l_plan``."""
    kp_acc, kd_acc, kp_b, kd_b = gains[0], gains[1], gains[2], gains[3]
    k_dcm, kp_z, kd_z, mass = gains[4], gains[5], gains[6], gains[7]
    nj = e_q.shape[0]
    for j in range(nj):
        e_q[j] = q_des[7 + j] - q[7 + j]
        e_v[j] = v_des[6 + j] - v[6 + j]
        qdd_des[6 + j] = a_ff[6 + j] + (kp_acc * e_q[j] + kd_acc * e_v[j])
    # log(R_base^T R_ik) = log(A B^T) with A = R_base^T, B = R_ik^T
    e = log3_mul_t(base_rot.T, quat_matrix(q_des[3], q_des[4], q_des[5], q_des[6]).T)
    for i in range(3):
        qdd_des[i] = a_ff[i]
        qdd_des[3 + i] = a_ff[3 + i] + (kp_b * e[i] + kd_b * (v_des[3 + i] - v[3 + i]))
    # log(R_base R_ik^T) = -R_base log(R_base^T R_ik): the same error in world axes
    r0, r1, r2 = mat_vec(base_rot, e)
    n_bal = np.empty(3)
    balance_law(balance, base_rot, gyro, (0.0, 0.0, 0.0), (-r0, -r1, -r2), n_bal)
    omega = math.sqrt(_G / max(com_plan[2] - zmp_z, 0.1))
    if gains[8] > 0.0:
        d0 = w_r * (p_r[0] - p_r_plan[0]) + w_l * (p_l[0] - p_l_plan[0])
        d1 = w_r * (p_r[1] - p_r_plan[1]) + w_l * (p_l[1] - p_l_plan[1])
    else:
        d0 = d1 = 0.0
    com_ref = (com_plan[0] + d0, com_plan[1] + d1, com_plan[2])
    if k_dcm > 0.0:
        shift = dcm_zmp_shift(k_dcm, omega, com, com_vel, com_ref, com_vel_ref)
    else:
        shift = np.zeros(3)
    # vertical: planned CoM acceleration plus height feedback (our addition)
    acc_z = com_acc_ref[2] + kp_z * (com_plan[2] - com[2]) + kd_z * (com_vel_ref[2] - com_vel[2])
    f_tot = plan_force(mass, com, com_ref, com_acc_ref, zmp_z, shift, acc_z)
    for i in range(3):
        out[i] = n_bal[i]
        out[3 + i] = f_tot[i]
        out[6 + i] = shift[i]


@njit(cache=True)
def foot_targets(
    J,
    v,
    vel_ref,
    angvel_ref,
    prev_ref,
    has_prev,
    dt,
    kd_contact,
    rot_ref,
    rot_meas,
    zmp_ref,
    pos_ref,
    weight,
    f_tot,
    shift,
    n_bal,
    early,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(a_des (6,), w_des (6,), cop (3,)) of one foot for the ID QP.

    a_des: the sole's desired spatial acceleration (world-aligned, [linear; angular]): the
    reference's finite-difference acceleration (v_ref - ``prev_ref``) / dt (0 on the first
    tick, ``has_prev`` False) plus ``kd_contact`` (v_ref - J v). ``prev_ref`` (6,) is
    overwritten with this tick's v_ref.
    cop: the reference CoP in the reference sole frame (:func:`control.wrench.cop_in_sole`);
    w_des: :func:`control.wrench.desired_wrench` with the CoP moved by the DCM ``shift``
    (world, into the measured sole frame). ``early`` (an early touchdown): zero wrench and
    a_des = -kd_contact J v (the foot is brought to rest on the ground)."""
    a = np.empty(6)
    for r in range(6):
        v_ref = vel_ref[r] if r < 3 else angvel_ref[r - 3]
        s = 0.0
        for c in range(v.shape[0]):
            s += J[r, c] * v[c]
        ff = (v_ref - prev_ref[r]) / dt if has_prev else 0.0
        a[r] = ff + kd_contact * (v_ref - s) if not early else -kd_contact * s
        prev_ref[r] = v_ref
    cop = cop_in_sole(zmp_ref, pos_ref, rot_ref)
    u0, u1, u2 = mat_t_vec(rot_meas, shift)
    if early:
        w = np.zeros(6)
    else:
        w = desired_wrench(weight, f_tot, (cop[0] + u0, cop[1] + u1, cop[2] + u2), rot_meas, n_bal)
    return a, w, cop


class _Measured(NamedTuple):
    """The measured robot at this tick, from one pass of Pinocchio over (q, v)."""

    M: np.ndarray  # (nv, nv) joint-space inertia (view on the controller's data)
    h: np.ndarray  # (nv,) nonlinear effects
    J: tuple[np.ndarray, np.ndarray]  # (6, nv) sole-frame Jacobians (world-aligned)
    Jdv: tuple[np.ndarray, np.ndarray]  # (6,) sole-frame drift accelerations
    base_rot: np.ndarray  # (3, 3) base orientation
    com: np.ndarray  # (3,) CoM (m)
    com_vel: np.ndarray  # (3,) CoM velocity (m/s)
    foot_pos: tuple[np.ndarray, np.ndarray]  # (3,) sole-frame origins (m)
    foot_rot: tuple[np.ndarray, np.ndarray]  # (3, 3) sole-frame rotations


class _Targets(NamedTuple):
    """What the wrench stage hands to the ID QP (besides the feet's targets)."""

    qdd_des: np.ndarray  # (nv,) desired accelerations
    e_q: np.ndarray  # (nv - 6,) joint position errors q_des - q (also the PD's)
    e_v: np.ndarray  # (nv - 6,) joint velocity errors
    n_bal: np.ndarray  # (3,) balance moment (N m, world)
    f_tot: np.ndarray  # (3,) total contact force (N, world)
    shift: np.ndarray  # (3,) DCM shift of the ZMP (m, world)


class WholeBodyController:
    """IK -> desired wrenches -> ID QP -> PD, on a Pinocchio model with a free-flyer root.

    Args:
        model: Pinocchio model of ``robot`` (free flyer, revolute joints), the simulator's
            joints.
        robot: the robot's description: sole frames (right, left), base link (kept upright
            by the IK; carries the IMU), and the joint settings (:func:`joint_setup`).
        q_posture: (nq,) posture reference for the IK.
        sole: flat contact region of the soles.
        tau_limit: (nv - 6,) motor torque limits (N m).
        dt: control period (s).
        params: gains; ``params.qp_backend`` names the QP back end.
    """

    def __init__(
        self,
        model: pin.Model,
        robot: RobotDescription,
        q_posture: np.ndarray,
        sole: SoleRegion,
        tau_limit: np.ndarray,
        dt: float = 1e-3,
        params: ControllerParams | None = None,
    ) -> None:
        self.model = model
        self.params = p = params or ControllerParams()
        self.dt = dt
        self.data = model.createData()
        self.joints = joint_setup(model, robot, p)
        self.ik = robot_ik(model, robot, q_posture, dt, p)
        self._ff_filter = FeedForwardFilter(self.joints.ff_filter_s, dt)
        self.foot_ids = self.ik.foot_ids
        base = model.frames[self.ik.base_id]
        at_root = base.parentJoint == 1 and np.array_equal(base.placement.homogeneous, np.eye(4))
        self._base_fid = self.ik.base_id if at_root else None
        lim = np.asarray(tau_limit, dtype=float)
        qp_tau, self._pd_room = qp_torque_bounds(robot, self.joints.names, lim, p)
        self.qp = IdQp(model.nv, make_backend(p.qp_backend), p.qp, self._leg_dofs(), qp_tau)
        self.mass = float(pin.computeTotalMass(model))
        self._packed_params: ControllerParams | None = None
        self._centroidal = np.empty(9)
        self.sole = sole
        self.tau_limit = np.asarray(tau_limit, dtype=float)
        self.gains = self.joints.gains
        # the per-tick path reads M from computeAllTerms, which fills the whole symmetric
        # matrix in Pinocchio 4 (3 filled the upper triangle only): checked once here
        d0 = model.createData()
        pin.computeAllTerms(model, d0, np.asarray(q_posture, dtype=float), np.ones(model.nv))
        if not np.array_equal(d0.M, d0.M.T):
            raise RuntimeError("pinocchio.computeAllTerms left M unsymmetric (Pinocchio < 4?)")
        self._prev_ref_vel = (np.zeros(6), np.zeros(6))  # [v; w] of the last sample per foot
        self._has_prev_ref = False
        #: (right, left) reference CoP (3,) of each foot in its reference sole frame, last step
        self.cop_ref: tuple[np.ndarray, np.ndarray] = (np.zeros(3), np.zeros(3))
        #: measured CoM position and velocity of the last step (m, m/s)
        self.com_meas = np.zeros(3)
        self.com_vel_meas = np.zeros(3)

    def _leg_dofs(self) -> tuple[np.ndarray, np.ndarray]:
        """v indices (besides the base) of the joints that move each sole frame."""
        m = self.model
        out = [
            np.array([m.joints[j].idx_v for j in frame_chain(m, f)], dtype=int)
            for f in self.foot_ids
        ]
        return out[0], out[1]

    def reset(self, q_init: np.ndarray, sample: PlanSample, iterations: int = 300) -> np.ndarray:
        """Initialise the IK on ``q_init`` and converge it on ``sample``; returns q (nq,)."""
        self.ik.reset(q_init)
        self.ik.converge(sample, iterations)
        self._ff_filter.reset()
        self._has_prev_ref = False
        return self.ik.q.copy()

    def move_world(self, motion: GroundMotion) -> None:
        """The reference was moved rigidly by ``motion`` (a replan re-anchored on the
        measured feet): the IK's configuration moves with it, so that its joint targets and
        velocities stay continuous, and so do the feet's last reference velocities (world
        axes, for their finite-difference accelerations)."""
        self.ik.move(motion)
        for prev in self._prev_ref_vel:
            prev[:3] = motion.vector(prev[:3])
            prev[3:] = motion.vector(prev[3:])

    def _geometry(self, cop_sole: np.ndarray, pitch: float, R: np.ndarray) -> ContactGeometry:
        """Contact region of a loaded foot: the flat rectangle, or, when the plan rolls it
        (|pitch| > ``rolling_pitch_rad``), the contact line through its reference CoP
        ``cop_sole`` (3,) (sole frame). ``R`` (3, 3): the measured sole rotation."""
        rot = yaw_rotation(rotation_yaw(R))
        s, p = self.sole, self.qp.params
        c = self.params.contact
        hw = s.half_width * p.cop_margin
        x_lo, x_hi = s.x_min * p.cop_margin, s.x_max * p.cop_margin
        excess = abs(pitch) - c.rolling_pitch_rad
        if excess > 0.0:
            r_c = np.array([cop_sole[0], 0.0, cop_sole[2]])
            tol = p.line_tolerance_m
            a = 1.0 if c.rolling_blend_rad <= 0.0 else min(excess / c.rolling_blend_rad, 1.0)
            # about the contact point: from the rectangle (a = 0) to the line (a = 1)
            lo = (1.0 - a) * (x_lo - cop_sole[0]) - a * tol
            hi = (1.0 - a) * (x_hi - cop_sole[0]) + a * tol
            return ContactGeometry(
                rot, np.array(mat_vec(R, r_c)), min(lo, -tol), max(hi, tol), -hw, hw
            )
        return ContactGeometry(rot, _ZERO3, x_lo, x_hi, -hw, hw)

    def _pack_params(self) -> None:
        """The parameters of :func:`centroidal_targets` as arrays (again when ``params``
        is replaced)."""
        p = self.params
        a, c = p.accel, p.com
        self._gains_packed = np.array(
            (
                a.kp_joint,
                a.kd_joint,
                a.kp_base,
                a.kd_base,
                c.k_dcm,
                c.kp_z,
                c.kd_z,
                self.mass,
                1.0 if c.feet_relative else 0.0,
            )
        )
        self._balance_packed = balance_gains(p.balance)
        self._packed_params = p

    # ------------------------------------------------------------------ the loop's stages
    def step(
        self,
        sample: PlanSample,
        q: np.ndarray,
        v: np.ndarray,
        gyro: np.ndarray,
        contact_meas: tuple[bool, bool] | None = None,
    ) -> ControlOutput:
        """One tick of Fig. 6: ``q`` (nq,), ``v`` (nv,) measured (Pinocchio conventions; base
        angular velocity in ``v[3:6]`` is the gyro), ``gyro`` (3,) body-frame rate.

        ``contact_meas`` (right, left): measured contact (e.g. foot force above a threshold).
        A swing foot that is descending in the plan and already touches the ground (early
        touchdown) is treated as a loaded foot with zero desired wrench, so the dynamics
        account for its contact instead of fighting it."""
        t0 = time.perf_counter()
        meas = self._measure(q, v)
        t_ik = time.perf_counter()
        q_des, v_des, a_ff = self.ik.step(sample)
        if self._ff_filter.active:
            a_ff = self._ff_filter(a_ff)
        t1 = time.perf_counter()
        tg = self._wrench_targets(sample, q, v, gyro, meas, q_des, v_des, a_ff)
        inp = self._foot_targets(sample, v, meas, tg, contact_meas)
        t2 = time.perf_counter()
        tau_pd = pd_feedback(self.gains.kp, self.gains.kd, tg.e_q, tg.e_v)
        if self._pd_room is not None:  # the torque bounds keep room for the PD torque
            inp.tau_offset = np.clip(tau_pd, -self._pd_room, self._pd_room)
        x, res = self.qp.solve(inp)
        t3 = time.perf_counter()
        tau_des = self.qp.torques(inp, x)[6:]
        tau = self._pd_drive(tau_des, tg.e_q, tg.e_v)
        t4 = time.perf_counter()
        nv = self.model.nv
        return ControlOutput(
            tau=tau,
            tau_des=tau_des,
            tau_pd=tau_pd,
            q_des=q_des.copy(),
            v_des=v_des.copy(),
            wrench=x[nv : nv + 12].copy(),
            wrench_des=np.concatenate(inp.w_des),
            qp_status=res.status,
            qp_solve_time_s=res.solve_time_s,
            stage_times_s=(t1 - t_ik, t2 - t1 + t_ik - t0, t3 - t2, t4 - t3),
            ik_bounded=self.ik.bounded,
        )

    def _measure(self, q: np.ndarray, v: np.ndarray) -> _Measured:
        """Measured kinematics and dynamics terms in one pass: forward kinematics with zero
        acceleration (drift terms), joint Jacobians, M (whole, symmetric), h, CoM and its
        velocity; then the soles' Jacobians, drifts and placements and the base rotation."""
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        # getFrameJacobian also sets the feet's data.oMf (the only frames used: no
        # updateFramePlacements)
        fr, fl = self.foot_ids
        lwa = pin.LOCAL_WORLD_ALIGNED
        Js = (
            pin.getFrameJacobian(model, data, fr, lwa),
            pin.getFrameJacobian(model, data, fl, lwa),
        )
        Jdvs = (
            pin.getFrameClassicalAcceleration(model, data, fr, lwa).vector,
            pin.getFrameClassicalAcceleration(model, data, fl, lwa).vector,
        )
        if self._base_fid is None:
            base_rot = data.oMi[1].rotation
        else:  # the base frame sits at the root joint: the same matrix, cheaper to read
            base_rot = pin.updateFramePlacement(model, data, self._base_fid).rotation
        com = data.com[0].copy()
        com_vel = data.vcom[0].copy()
        self.com_meas, self.com_vel_meas = com, com_vel
        M_feet = (
            pin.updateFramePlacement(model, data, fr),
            pin.updateFramePlacement(model, data, fl),
        )
        # M and h are views on self.data, valid until the next computeAllTerms
        return _Measured(
            data.M,
            data.nle,
            Js,
            Jdvs,
            base_rot,
            com,
            com_vel,
            (M_feet[0].translation, M_feet[1].translation),
            (M_feet[0].rotation, M_feet[1].rotation),
        )

    def _wrench_targets(
        self,
        sample: PlanSample,
        q: np.ndarray,
        v: np.ndarray,
        gyro: np.ndarray,
        meas: _Measured,
        q_des: np.ndarray,
        v_des: np.ndarray,
        a_ff: np.ndarray,
    ) -> _Targets:
        """The targets between the IK and the ID QP (:func:`centroidal_targets`): desired
        accelerations (joint PD towards the IK, base orientation towards the IK's upright
        base), the balance moment, the total contact force and the DCM shift of the ZMP; the
        plan's CoM taken relative to where the support feet really are."""
        nv = self.model.nv
        if self.params is not self._packed_params:
            self._pack_params()
        qdd_des = np.empty(nv)
        e_q = np.empty(nv - 6)  # joint errors, shared with the PD drive
        e_v = np.empty(nv - 6)
        cen = self._centroidal
        centroidal_targets(
            a_ff,
            q,
            v,
            q_des,
            v_des,
            meas.base_rot,
            gyro,
            meas.com,
            meas.com_vel,
            sample.com,
            sample.com_vel,
            sample.com_acc,
            float(sample.zmp[2]),
            meas.foot_pos[0],
            meas.foot_pos[1],
            sample.foot_r_pos,
            sample.foot_l_pos,
            sample.w_r,
            sample.w_l,
            self._gains_packed,
            self._balance_packed,
            qdd_des,
            e_q,
            e_v,
            cen,
        )
        return _Targets(qdd_des, e_q, e_v, cen[0:3], cen[3:6], cen[6:9])

    def _foot_targets(
        self,
        sample: PlanSample,
        v: np.ndarray,
        meas: _Measured,
        tg: _Targets,
        contact_meas: tuple[bool, bool] | None,
    ) -> IdQpInput:
        """Each foot's desired sole acceleration and wrench (its share of the total force
        with its CoP at its reference ZMP, plus the balance moment), whether it is loaded,
        and its contact region: the ID QP's input."""
        p = self.params
        refs = (
            (
                sample.w_r,
                sample.zmp_r,
                sample.foot_r_pos,
                sample.foot_r_rot,
                sample.foot_r_vel,
                sample.foot_r_angvel,
                sample.contact_r,
                sample.pitch_r,
            ),
            (
                sample.w_l,
                sample.zmp_l,
                sample.foot_l_pos,
                sample.foot_l_rot,
                sample.foot_l_vel,
                sample.foot_l_angvel,
                sample.contact_l,
                sample.pitch_l,
            ),
        )
        a_des, w_des, loaded, geoms = [], [], [], []
        cops = []
        for i, (w, zmp, pos, rot, vel, angvel, contact, pitch) in enumerate(refs):
            R_meas = meas.foot_rot[i]
            early = bool(
                not contact
                and contact_meas is not None
                and contact_meas[i]
                and vel[2] <= 0.0
                and p.contact.early_touchdown
            )
            a_i, w_i, cop = foot_targets(
                meas.J[i],
                v,
                vel,
                angvel,
                self._prev_ref_vel[i],
                self._has_prev_ref,
                self.dt,
                p.accel.kd_contact,
                rot,
                R_meas,
                zmp,
                pos,
                w,
                tg.f_tot,
                tg.shift,
                tg.n_bal,
                early,
            )
            a_des.append(a_i)
            w_des.append(w_i)
            cops.append(cop)
            loaded.append(bool(contact) or early)
            geoms.append(self._geometry(cop, pitch, R_meas) if loaded[-1] else None)
        self._has_prev_ref = True
        self.cop_ref = (cops[0], cops[1])
        return IdQpInput(
            meas.M,
            meas.h,
            tg.qdd_des,
            meas.J,
            meas.Jdv,
            (a_des[0], a_des[1]),
            (w_des[0], w_des[1]),
            (loaded[0], loaded[1]),
            (geoms[0], geoms[1]),
        )

    def _pd_drive(self, tau_des: np.ndarray, e_q: np.ndarray, e_v: np.ndarray) -> np.ndarray:
        """tau = tau_des + Kp e_q + Kd e_v, clipped to the motor limits (applied a tick late
        by the caller)."""
        return pd_torque_from_errors(self.gains, self.tau_limit, tau_des, e_q, e_v)


@njit(cache=True)
def pd_feedback(kp, kd, e_q, e_v) -> np.ndarray:
    """(n,) the PD drive's feedback torque Kp e_q + Kd e_v (N m) from the joint errors."""
    out = np.empty(e_q.shape[0])
    for j in range(out.shape[0]):
        out[j] = kp[j] * e_q[j] + kd[j] * e_v[j]
    return out

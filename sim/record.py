"""The per-tick record that the run loop fills and the MCAP logger writes.

One :class:`TickRecord` per control tick (1 ms of simulated time). The run loop builds it
from the plan sample, the controller's outputs and the measured MuJoCo state; the logger
(:mod:`sim.log.mcap_log`) turns it into time-series messages. Fields are exactly those listed in
``docs/architecture.md`` ("Per-tick record"). All vectors are world frame unless stated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

if TYPE_CHECKING:
    from planner.plan import PlanSample

#: Allowed values of :attr:`TickRecord.qp_status`.
QP_STATUSES = ("solved", "infeasible", "error")

QpStatus = Literal["solved", "infeasible", "error"]


@dataclass(frozen=True)
class TickRecord:
    """What happened during one control tick.

    Attributes:
        t: simulated time (s) of the state the tick was computed from.
        ref: the plan sample at ``t`` (:class:`planner.plan.PlanSample`, world frame).
        zmp_r_meas, zmp_l_meas: (3,) measured ZMP (centre of pressure) of each foot, world
            frame; NaN where the foot carries no load.
        zmp_r_meas_foot, zmp_l_meas_foot: (3,) the measured ZMP of each foot expressed in that
            foot's MEASURED (actual, simulated) sole frame (x forward along the foot).
        zmp_r_ref_foot, zmp_l_ref_foot: (3,) the reference ZMP of each foot expressed in that
            foot's REFERENCE (planned) sole frame: both are "the ZMP in the local coordinate
            of the support foot" (paper, Fig. 11), so their difference leaves out where the
            foot landed (world-frame ZMPs: ``zmp_*_meas`` and ``ref.zmp_*``).
        w_r_meas, w_l_meas: measured weight ratio of each foot (vertical force of the foot
            over the total vertical contact force; in [0, 1], both sum to 1 when loaded).
        contact_r_meas, contact_l_meas: whether the foot touches the ground.
        com_meas, com_vel_meas: (3,) measured centre of mass position (m) and velocity (m/s).
        base_pos: (3,) base (floating) link position, world frame (m).
        base_quat: (4,) base link orientation, quaternion w x y z.
        base_angvel: (3,) base angular velocity in the BASE BODY frame (rad/s), as an IMU reads.
        pitch_r_meas, pitch_l_meas: measured foot pitch (rad, + rolling on the toe).
        q, qd: (n_joints,) actuated joint positions (rad) and velocities (rad/s), in the
            robot's actuated-joint order (names given to the logger as ``joint_names``).
        tau_des: (n_joints,) controller's desired torques (N m) before the PD and clipping.
        tau_applied: (n_joints,) torques applied to MuJoCo at this tick (N m).
        qp_status: ``"solved"``, ``"infeasible"`` or ``"error"``.
        qp_solve_time_s: wall-clock time of the inverse-dynamics QP solve (s).
        push_force: (3,) the push acting during this tick (N, world; the sum of the pushes
            of ``[[disturbances]]`` / ``--push``), zeros when none.
        push_point: (3,) where it acts: the pushed body's origin (m, world), zeros when none.
        ik_bounded: whether the IK's joint bounds (velocity, position, acceleration limits)
            changed the velocity it commands at this tick (``control.ik.WholeBodyIk.bounded``).
    """

    t: float
    ref: PlanSample
    zmp_r_meas: np.ndarray
    zmp_l_meas: np.ndarray
    zmp_r_meas_foot: np.ndarray
    zmp_l_meas_foot: np.ndarray
    zmp_r_ref_foot: np.ndarray
    zmp_l_ref_foot: np.ndarray
    w_r_meas: float
    w_l_meas: float
    contact_r_meas: bool
    contact_l_meas: bool
    com_meas: np.ndarray
    com_vel_meas: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    base_angvel: np.ndarray
    pitch_r_meas: float
    pitch_l_meas: float
    q: np.ndarray
    qd: np.ndarray
    tau_des: np.ndarray
    tau_applied: np.ndarray
    qp_status: QpStatus
    qp_solve_time_s: float
    push_force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    push_point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    ik_bounded: bool = False

"""The 1 kHz run loop: plan -> sample -> controller -> delayed torque -> mj_step -> measure.

Before the run, the plan's CoM gets the whole-body correction of
:mod:`control.dynamics_filter` (``RunOptions.dynamics_filter``; ``self.plan`` is the corrected
plan, ZMPs, weights and feet as planned). Then every tick k (t = k dt):

1. read the state as a robot would: joint encoders (MuJoCo joint qpos/qvel), base orientation
   from the IMU quaternion sensor and base angular rate from the IMU gyro; base POSITION and
   LINEAR VELOCITY come from the simulator state (a real robot would need an estimator);
2. sample the plan at t, run the controller (IK -> wrench -> ID QP -> PD);
3. apply the torque computed at the PREVIOUS tick (one-period delay, :class:`DelayedDrive`)
   and step MuJoCo;
4. measure per-foot contact (MuJoCo contact forces), fill a :class:`sim.record.TickRecord`,
   check for a fall.

A fall is: the base lower than ``min_base_height_fraction`` of its height in the robot's
reference posture (Talos: 0.703 m of 1.019 m; the G1: 0.537 m of 0.778 m), base tilt beyond
``max_tilt_deg``, or a body other than the soles touching the floor.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np
import pinocchio as pin

import models
from control.controller import ControllerParams, ControlOutput, SoleRegion, WholeBodyController
from control.dynamics_filter import DynamicsFilterParams, filter_plan
from control.ik import frame_chain
from control.pd import DelayedDrive
from control.reach_height import reach_height_offset
from control.wrench import in_frame
from planner.errors import HeeltoeError
from planner.replan import ReplanParams
from planner.scenario import Disturbance
from sim import model_cache
from sim.contact import ContactMeasure
from sim.convert import JointMap, base_from_imu
from sim.disturbance import Pushes
from sim.progress import Progress
from sim.record import TickRecord
from sim.replan import LoopReplanner, ReplanSchedule, ReplanStats, robot_schedule
from sim.summary import RunTrace, summarize
from sim.torque_stats import TorqueTrace, group_columns

if TYPE_CHECKING:
    from models.description import RobotDescription
    from planner.plan import Plan
    from planner.sole import SoleProfile
    from sim.log.mcap_log import McapLogger


@dataclass(frozen=True)
class FallCriteria:
    """When the run counts as a fall."""

    #: of the base's height in the robot's reference posture (standing)
    min_base_height_fraction: float = 0.69
    max_tilt_deg: float = 35.0
    non_sole_contact: bool = True
    #: check the (slower) contact list every this many ticks
    contact_check_every: int = 5


@dataclass(frozen=True)
class RunOptions:
    """Options of a run (the controller gains are in ``controller``)."""

    controller: ControllerParams = field(default_factory=ControllerParams)
    fall: FallCriteria = field(default_factory=FallCriteria)
    #: extra simulated time after the plan ends (standing still on the last sample)
    settle_s: float = 0.5
    #: simulated time before t = 0 in which the robot settles on the first sample
    pre_roll_s: float = 0.05
    records: bool = False  # keep every TickRecord in memory (tests)
    #: whole-body correction of the plan's CoM before the run (iterations 0: the plan as is)
    dynamics_filter: DynamicsFilterParams = field(default_factory=DynamicsFilterParams)
    #: replanning in the loop (sim.replan): the planner's settings, None: the plan as made
    replan: ReplanParams | None = None
    #: when to replan; None: the robot's (``sim.replan.robot_schedule``)
    replan_schedule: ReplanSchedule | None = None
    #: pushes (sim.disturbance), the error field of each (default ``disturbances[i].body``)
    #: and the scenario file they came from
    disturbances: tuple[Disturbance, ...] = ()
    disturbance_fields: tuple[str, ...] = ()
    scenario_path: str = "<scenario>"


def foot_pitch(R: np.ndarray) -> float:
    """Pitch (rad) of a sole frame rotation (3, 3) about its y axis, + when on the toe."""
    return float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])))


class Simulation:
    """One robot, one plan, one MuJoCo model, stepped tick by tick.

    Args:
        plan: the ``planner.plan.Plan`` to walk.
        robot: ``models.RobotDescription``.
        sole: the scenario's ``planner.sole.SoleProfile`` (mesh and contact region).
        options: run options.
    """

    def __init__(
        self,
        plan: Plan,
        robot: RobotDescription,
        sole: SoleProfile,
        options: RunOptions | None = None,
        status: Callable[[str], None] | None = None,
    ) -> None:
        self.plan = plan
        self.robot = robot
        self.sole = sole
        self.options = opt = options or RunOptions()
        say = status or (lambda _text: None)
        say(f"building the {robot.name} models (Pinocchio, MuJoCo with the {sole.kind} soles)")
        self.pin_model, self.mj_model = model_cache.models(robot, sole)
        self.mj_data = mujoco.MjData(self.mj_model)
        self.dt = float(self.mj_model.opt.timestep)
        self.jmap = JointMap(self.mj_model, self.pin_model)
        self.contact = ContactMeasure(self.mj_model, robot)
        mjm = self.mj_model
        tau_limit = np.array([mjm.actuator_ctrlrange[a, 1] for a in self.jmap.ctrl_index])
        self.tau_limit = tau_limit
        feet = tuple(f.sole_frame for f in robot.feet)
        self.foot_sides = tuple(f.side for f in robot.feet)
        if self.foot_sides != ("right", "left"):
            raise HeeltoeError(f"robot {robot.name}: feet must be (right, left)")
        q_ref = models.reference_configuration(robot, self.pin_model)
        say("setting up the controller (its kernels compile on the first run, about 15 s)")
        region = SoleRegion(-sole.l_heel, sole.l_toe, 0.5 * sole.width)
        self.controller = WholeBodyController(
            self.pin_model, robot, q_ref, region, tau_limit, self.dt, opt.controller
        )
        # the plan's CoM lowered where it takes a leg beyond its reach, then corrected for the
        # whole-body dynamics of the IK's motion
        drop = reach_height_offset(
            self.pin_model, q_ref, robot.feet, plan, self.dt, opt.controller.reach
        )
        #: the largest drop of the plan's CoM by ``[controller.reach]`` (m; 0: none)
        self.reach_drop_m = 0.0 if drop is None else float(-drop.pos[:, 2].min())
        if drop is not None:
            say(f"reach: the CoM lowered by up to {1e3 * self.reach_drop_m:.0f} mm")
            plan = plan.with_com_offset(drop)
        passes = opt.dynamics_filter.iterations
        if passes:
            say(f"dynamics filter: {passes} passes of the plan through the IK")
        self.plan, self.dynamics_filter_rms_m = filter_plan(
            plan, self.controller.ik.fresh, opt.dynamics_filter, self.dt
        )
        # IMU: sensors on a site fixed to the base link
        sens = {n: mjm.sensor(n) for n in ("imu_gyro", "imu_quat")}
        self._gyro_adr = int(sens["imu_gyro"].adr[0])
        self._quat_adr = int(sens["imu_quat"].adr[0])
        imu_site = int(sens["imu_gyro"].objid[0])
        # The IMU sits on the torso (Talos: torso_2_link), so the base orientation and rate
        # follow from the IMU through the measured torso joint angles and rates (Pinocchio
        # kinematics with the base fixed at the identity).
        self._imu_frame = self.pin_model.getFrameId(robot.imu_link)
        self._imu_data = self.pin_model.createData()
        d0 = mujoco.MjData(mjm)
        d0.qpos[:] = mjm.qpos0
        d0.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_forward(mjm, d0)
        q0, _ = self.jmap.mj_to_pin(d0.qpos, d0.qvel)
        pin.framesForwardKinematics(self.pin_model, self._imu_data, q0)
        R_frame = self._imu_data.oMf[self._imu_frame].rotation
        R_site = d0.site_xmat[imu_site].reshape(3, 3)
        self._R_off = R_frame.T @ R_site  # MuJoCo IMU site axes in the Pinocchio IMU frame
        # per tick, the IMU's kinematics on the model reduced to the joints between the base
        # and the IMU (the others locked; same joint and frame placements, less work), with
        # a frame "imu_site" on the IMU link in the axes of the MuJoCo IMU site (so that the
        # sensor readings need no further rotation)
        pm = self.pin_model
        chain = frame_chain(pm, self._imu_frame)
        locked = [j for j in range(2, pm.njoints) if j not in chain]
        self._imu_model = pin.buildReducedModel(pm, locked, pin.neutral(pm))
        imu_rframe = self._imu_model.getFrameId(robot.imu_link)
        f_imu = self._imu_model.frames[imu_rframe]
        self._imu_rframe = self._imu_model.addFrame(
            pin.Frame(
                "imu_site",
                f_imu.parentJoint,
                imu_rframe,
                f_imu.placement * pin.SE3(self._R_off, np.zeros(3)),
                pin.FrameType.OP_FRAME,
            )
        )
        self._imu_rdata = self._imu_model.createData()
        kept = [self._imu_model.joints[self._imu_model.getJointId(pm.names[j])] for j in chain]
        self._imu_q_src = np.array([pm.joints[j].idx_q for j in chain], dtype=np.int64)
        self._imu_v_src = np.array([pm.joints[j].idx_v for j in chain], dtype=np.int64)
        self._imu_q_dst = np.array([jm.idx_q for jm in kept], dtype=np.int64)
        self._imu_v_dst = np.array([jm.idx_v for jm in kept], dtype=np.int64)
        self._q_rel = pin.neutral(self._imu_model)  # base at the identity
        self._q_rel[:7] = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
        self._v_rel = np.zeros(self._imu_model.nv)
        self._sole_geoms = frozenset(int(g) for g in self.contact._geom_side)
        self._site_ids = tuple(mujoco.mj_name2id(mjm, mujoco.mjtObj.mjOBJ_SITE, f) for f in feet)
        self._plan_duration = float(self.plan.duration)
        # views on the MjData arrays read or written every tick (MuJoCo's attribute access
        # builds a new view each time)
        d = self.mj_data
        self._state_arrays = (d.qpos, d.qvel, d.sensordata)
        self._ctrl = d.ctrl
        self._site_arrays = (d.site_xmat, d.site_xpos)
        self._cos_max_tilt = math.cos(math.radians(opt.fall.max_tilt_deg))
        #: the base height below which the run is a fall (m)
        self.min_base_height_m = opt.fall.min_base_height_fraction * float(q_ref[2])
        self.k = 0
        self.fell = False
        self.fall_time_s: float | None = None
        self.fall_reason = ""
        self.last_output: ControlOutput | None = None
        self.last_applied = np.zeros(self.jmap.n_joints)
        n_ticks = int(round((plan.duration + opt.settle_s) / self.dt)) + 1
        self.n_ticks = n_ticks
        self.trace = RunTrace.allocate(n_ticks)
        self.torques = TorqueTrace.allocate(n_ticks, self.jmap.n_joints)
        self._torque_columns = group_columns(robot.joint_groups, tuple(self.pin_model.names[2:]))
        self.records: list[TickRecord] = []
        fields = list(opt.disturbance_fields) or None
        self.pushes = Pushes(mjm, robot, opt.disturbances, opt.scenario_path, fields)
        self.replanner = None if opt.replan is None else LoopReplanner(
            self, opt.replan, opt.replan_schedule or robot_schedule(robot)
        )  # fmt: skip
        say("the robot settles on its soles")
        self._init_state()

    # ------------------------------------------------------------------ setup
    def _init_state(self) -> None:
        """IK converged on the first plan sample, set in MuJoCo at rest."""
        s0 = self.plan.sample(0.0)
        q_ref = models.reference_configuration(self.robot, self.pin_model)
        q0 = self.controller.reset(q_ref, s0)
        qpos, qvel = self.jmap.pin_to_mj(q0, np.zeros(self.pin_model.nv))
        d = self.mj_data
        d.qpos[:] = qpos
        d.qvel[:] = 0.0
        mujoco.mj_forward(self.mj_model, d)
        # start with the gravity-compensating torque of the first tick (no kick at t = 0)
        q, v, gyro = self.measure_state()
        out = self.controller.step(s0, q, v, gyro)
        self.controller.reset(q_ref, s0)
        self.drive = DelayedDrive(self.jmap.n_joints, out.tau)
        # pre-roll: the robot settles on its soles under the controller holding the first
        # sample (contacts established before t = 0; not recorded, time restarts at 0)
        contact = None
        for _ in range(int(round(self.options.pre_roll_s / self.dt))):
            q, v, gyro = self.measure_state()
            out = self.controller.step(s0, q, v, gyro, contact)
            self.jmap.write_ctrl(d.ctrl, self.drive.push(out.tau))
            mujoco.mj_step(self.mj_model, d)
            m = self.contact.body_contacts(d)
            contact = (m[0].in_contact, m[1].in_contact)
        self._contact_meas = contact
        d.time = 0.0

    @property
    def dynamics_filter_mm(self) -> list[float]:
        """The dynamics filter's remaining ZMP error after each pass (mm, 2 decimals): the
        summary field ``dynamics_filter_mm``."""
        return [round(1e3 * e, 2) for e in self.dynamics_filter_rms_m]

    # ------------------------------------------------------------------ state
    def measure_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q (nq,), v (nv,), gyro (3,)) in Pinocchio conventions from the sensors."""
        qpos, qvel, sd = self._state_arrays
        # encoders (joints), simulator (base position); base orientation and rates below
        q, v = self.jmap.encoders_to_pin(qpos, qvel)
        # IMU frame relative to the base from the encoders (base at identity, at rest)
        model, idata, frame = self._imu_model, self._imu_rdata, self._imu_rframe
        q_rel, v_rel = self._q_rel, self._v_rel  # base parts stay identity / zero
        q_rel[self._imu_q_dst] = q[self._imu_q_src]
        v_rel[self._imu_v_dst] = v[self._imu_v_src]
        pin.forwardKinematics(model, idata, q_rel, v_rel)
        # R_bS: IMU site axes in the base frame; w_rel: IMU rate relative to the base
        R_bS = pin.updateFramePlacement(model, idata, frame).rotation
        w_rel = pin.getFrameVelocity(model, idata, frame, pin.WORLD).angular
        # IMU readings (site axes): base orientation R_site R_bS^T, rate R_bS w_site - w_rel,
        # base linear velocity (simulator state, world) in the base frame
        a = self._quat_adr
        g = self._gyro_adr
        base_from_imu(sd[a : a + 4], R_bS, sd[g : g + 3], w_rel, qvel[0:3], q, v)
        gyro = v[3:6].copy()
        return q, v, gyro

    # ------------------------------------------------------------------ one tick
    def step(self) -> TickRecord | None:
        """Advance one control period; returns the tick's record (or None when not kept)."""
        d, mjm = self.mj_data, self.mj_model
        clock = time.perf_counter
        replanner = self.replanner
        if replanner is not None:
            why = replanner.due(self.k)
            if why is not None:
                replanner.run(self.k, why)
        t0 = clock()
        t = self.k * self.dt
        s = self.plan.sample(min(t, self._plan_duration))
        t1 = clock()
        q, v, gyro = self.measure_state()
        t2 = clock()
        out = self.controller.step(s, q, v, gyro, self._contact_meas)
        t3 = clock()
        if replanner is not None:
            replanner.watch(s, self.controller.com_meas, self.controller.com_vel_meas)
        applied = self.drive.push(out.tau)
        self.jmap.write_ctrl(self._ctrl, applied)
        self.pushes.apply(self.k, d)
        mujoco.mj_step(mjm, d)
        t4 = clock()
        self.last_output = out
        self.last_applied = applied
        meas = self.contact.body_contacts(d)
        self._contact_meas = (meas[0].in_contact, meas[1].in_contact)
        self.torques.add(self.k, out.tau_des, applied, out.tau_pd, out.ik_bounded)
        rec = self._record(t, s, q, v, gyro, out, applied, meas)
        self._check_fall(t, q)
        self.k += 1
        self.stage_times_s = (t1 - t0, t2 - t1, t3 - t2, t4 - t3, clock() - t4)
        return rec

    #: wall times (s) of the last :meth:`step`'s parts: plan sample, state read, controller
    #: (its own split: ``last_output.stage_times_s``), torque + ``mj_step``, contact
    #: measurement + record + fall check
    stage_times_s: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def _record(self, t, s, q, v, gyro, out, applied, meas) -> TickRecord | None:
        ctrl = self.controller
        cr, cl = meas
        # measured ZMP in the MEASURED sole frame (MuJoCo sole sites), reference ZMP in the
        # reference sole frame (the paper's Fig. 11: ZMP in the support foot's local frame)
        sr, sl = self._site_ids
        xmat, xpos = self._site_arrays
        R_r = xmat[sr].reshape(3, 3)
        R_l = xmat[sl].reshape(3, 3)
        zr_f = in_frame(R_r, cr.zmp, xpos[sr])
        zl_f = in_frame(R_l, cl.zmp, xpos[sl])
        zr_ref, zl_ref = ctrl.cop_ref  # = R_ref^T (zmp_ref - p_ref) of the sample s
        self.trace.add(
            self.k,
            t,
            s,
            q[:3],
            ctrl.com_meas,
            zr_f,
            zl_f,
            zr_ref,
            zl_ref,
            cr.weight_ratio,
            cl.weight_ratio,
            cr.in_contact,
            cl.in_contact,
            out.qp_status != "solved",
            world=(cr.zmp, cl.zmp, s.zmp_r, s.zmp_l),
        )
        if not self.options.records and self.logger is None:
            return None
        pr, pl = foot_pitch(R_r), foot_pitch(R_l)
        quat = np.array([q[6], q[3], q[4], q[5]])
        zr_fa, zl_fa, zr_refa, zl_refa = (np.array(x) for x in (zr_f, zl_f, zr_ref, zl_ref))
        rec = TickRecord(
            t=t,
            ref=s,
            zmp_r_meas=cr.zmp,
            zmp_l_meas=cl.zmp,
            zmp_r_meas_foot=zr_fa,
            zmp_l_meas_foot=zl_fa,
            zmp_r_ref_foot=zr_refa,
            zmp_l_ref_foot=zl_refa,
            w_r_meas=cr.weight_ratio,
            w_l_meas=cl.weight_ratio,
            contact_r_meas=cr.in_contact,
            contact_l_meas=cl.in_contact,
            com_meas=ctrl.com_meas.copy(),
            com_vel_meas=ctrl.com_vel_meas.copy(),
            base_pos=q[:3].copy(),
            base_quat=quat,
            base_angvel=gyro.copy(),
            pitch_r_meas=pr,
            pitch_l_meas=pl,
            q=q[7:].copy(),
            qd=v[6:].copy(),
            tau_des=out.tau_des,
            tau_applied=applied,
            qp_status=out.qp_status,
            qp_solve_time_s=out.qp_solve_time_s,
            push_force=self.pushes.force.copy(),
            push_point=self.pushes.point.copy(),
            ik_bounded=out.ik_bounded,
        )
        if self.options.records:
            self.records.append(rec)
        return rec

    logger: McapLogger | None = None

    def _maybe_non_sole_contact(self) -> bool:
        """Whether some floor contact involves a geom other than the soles' (fast pre-test of
        :meth:`sim.contact.ContactMeasure.non_sole_ground_contacts`, same decision)."""
        d = self.mj_data
        if d.ncon == 0:
            return False
        floor, soles = self.contact.floor_id, self._sole_geoms
        for g1, g2 in d.contact.geom.tolist():
            if g1 == floor:
                if g2 not in soles:
                    return True
            elif g2 == floor and g1 not in soles:
                return True
        return False

    def _check_fall(self, t: float, q: np.ndarray) -> None:
        f = self.options.fall
        reason = ""
        if q[2] < self.min_base_height_m:
            reason = f"base height {q[2]:.3f} m below {self.min_base_height_m:.3f} m"
        else:
            # tilt of the base z axis from R_zz = 1 - 2 (x^2 + y^2), entry (2, 2) of the base
            # rotation; the arccos only near or past the limit
            x, y = float(q[3]), float(q[4])
            r_zz = 1.0 - 2.0 * (x * x + y * y)
            tilt = 0.0
            if r_zz < self._cos_max_tilt + 1e-6:
                tilt = np.degrees(np.arccos(np.clip(r_zz, -1.0, 1.0)))
            if tilt > f.max_tilt_deg:
                reason = f"base tilted {tilt:.1f} deg beyond {f.max_tilt_deg} deg"
            elif (
                f.non_sole_contact
                and self.k % f.contact_check_every == 0
                and self._maybe_non_sole_contact()
            ):
                bodies = self.contact.non_sole_ground_contacts(self.mj_data)
                if bodies:
                    reason = "non-sole ground contact: " + ", ".join(bodies)
        if reason:
            self.fell = True
            self.fall_time_s = t
            self.fall_reason = reason

    # ------------------------------------------------------------------ whole run
    def run(
        self,
        logger: McapLogger | None = None,
        progress: Progress | bool = False,
        step_period_s: float | None = None,
    ) -> dict[str, Any]:
        """Simulate the whole plan (plus ``settle_s``); returns the summary fields that the
        loop measures (see :func:`sim.summary.summarize`). ``progress``: a
        :class:`sim.progress.Progress` to report to (True: a new one on stderr).
        ``step_period_s`` (ssp + dsp) is the averaging window of the peak speed."""
        self.logger = logger
        bar = Progress() if progress is True else (progress or None)
        if bar is not None:
            bar.stage(f"simulating {self.n_ticks * self.dt:.2f} s")
            bar.start(self.n_ticks)
        ended = "completed"
        # Ctrl-C stops the loop at a tick boundary (every simulated tick is also logged)
        stop = []
        try:
            previous = signal.signal(signal.SIGINT, lambda *_: stop.append(True))
        except ValueError:  # not the main thread: Ctrl-C cannot reach this loop anyway
            previous = None
        t0 = time.perf_counter()
        try:
            while self.k < self.n_ticks:
                if stop:
                    ended = "interrupted"
                    break
                rec = self.step()
                if logger is not None:
                    assert rec is not None  # step() keeps the record while a logger is set
                    logger.tick(rec, self.mj_data)
                if bar is not None and self.k % 50 == 0:
                    bar.update(self.k, self.k * self.dt)
                if self.fell:
                    ended = "fell"
                    break
        except KeyboardInterrupt:
            ended = "interrupted"
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        wall = time.perf_counter() - t0
        if bar is not None:
            bar.finish(self.k, self.k * self.dt)
        summary = summarize(
            self.trace,
            self.k,
            self.dt,
            wall,
            ended=ended,
            fell=self.fell,
            fall_time_s=self.fall_time_s,
            fall_reason=self.fall_reason,
            qp_failures=self.controller.qp.failures,
            step_period_s=step_period_s,
        )
        summary.update(self.torques.summary(self.k, self.dt, self.tau_limit, self._torque_columns))
        summary["disturbances"] = self.pushes.summary()
        rp = self.replanner
        summary["replan"] = (rp.stats if rp is not None else ReplanStats()).summary(rp is not None)
        return summary

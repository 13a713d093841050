"""Measured contact in MuJoCo: Talos standing, and a foot rolled onto its toe or heel arc.

Independent references: m g and the static force balance for standing; for the rolled foot,
the point of the planner's profile under the foot's MEASURED pitch (phi^-1 of the pitch
read from the sole frame's orientation) must be where the measured ZMP is. Contact-force and
F/T-sensor estimates are computed from different MuJoCo quantities and must agree.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import models
from sim.contact import ContactMeasure, cop_on_plane
from sim.convert import JointMap
from sim.mjmodel import ROOT_JOINT, build_mujoco_model, build_spec

ROBOT = models.get_robot("talos")
G = 9.81


#: PD gains of the hold: leg joints, other joints (N m/rad); grippers 1; Kd = Kp / 30
KP_LEG = {"talos": 1000.0, "g1": 500.0}
KP_OTHER = {"talos": 300.0, "g1": 100.0}


def _gains(names, robot=ROBOT):
    legs = set(robot.legs)
    kp = np.array(
        [
            KP_LEG[robot.name] if n in legs else (1.0 if "gripper" in n else KP_OTHER[robot.name])
            for n in names
        ]
    )
    return kp, kp / 30.0


def _static_feedforward(pm, q0, robot=ROBOT):
    """Joint torques holding q0 against gravity with each sole carrying a share of the weight
    (least-norm sole wrenches balancing the base's 6 equations): tau = g(q) - J^T w."""
    pd = pm.createData()
    pin.computeJointJacobians(pm, pd, q0)
    pin.framesForwardKinematics(pm, pd, q0)
    g = pin.computeGeneralizedGravity(pm, pd, q0)
    JT = np.hstack(
        [
            pin.getFrameJacobian(pm, pd, pm.getFrameId(f.sole_frame), pin.LOCAL_WORLD_ALIGNED).T
            for f in robot.feet
        ]
    )
    w = np.linalg.lstsq(JT[:6], g[:6], rcond=None)[0]
    return (g - JT @ w)[6:]


@pytest.fixture(
    scope="module",
    params=[
        ("talos", "clothoid", True),
        ("talos", "circular", True),
        ("g1", "clothoid", True),
        ("talos", "clothoid", False),  # pure PD, stiffer legs
    ],
    ids=["talos-clothoid", "talos-circular", "g1-clothoid", "talos-clothoid-pure-pd"],
)
def standing(request):
    """Simulate 5 s of PD hold of the reference posture, plus the static gravity feedforward
    (or a pure PD hold with 3x stiffer legs)."""
    name, kind, feedforward = request.param
    robot = models.get_robot(name)
    sole = robot.default_sole(kind)
    mj = build_mujoco_model(robot, sole)
    pm = models.build_pinocchio(robot)
    jm = JointMap(mj, pm)
    q0 = models.reference_configuration(robot, pm)
    d = mujoco.MjData(mj)
    d.qpos[:], d.qvel[:] = jm.pin_to_mj(q0, np.zeros(pm.nv))
    mujoco.mj_forward(mj, d)
    cm = ContactMeasure(mj, robot)
    kp, kd = _gains(jm.joint_names, robot)
    if feedforward:
        tau_ff = _static_feedforward(pm, q0, robot)
    else:
        tau_ff = np.zeros(jm.n_joints)
        legs = np.isin(jm.joint_names, robot.legs)
        kp[legs] *= 3.0
        kd[legs] *= 3.0
    sites = [mj.site(f.sole_frame).id for f in robot.feet]
    sole0 = np.array([d.site_xpos[s].copy() for s in sites])
    base0 = d.qpos[:3].copy()
    rec = {
        "t": [],
        "fz_c": [],
        "fz_ft": [],
        "w_c": [],
        "w_ft": [],
        "zmp_c": [],
        "zmp_ft": [],
        "com": [],
        "others": set(),
        "sole_xy_drift": 0.0,
    }
    for k in range(5000):
        q_j = jm.joint_positions_mj(d.qpos)
        v_j = jm.joint_velocities_mj(d.qvel)
        d.ctrl[:] = jm.tau_to_ctrl(tau_ff + kp * (q0[7:] - q_j) - kd * v_j)
        mujoco.mj_step(mj, d)
        if k % 10 == 9 and k >= 999:  # after 1 s of settling, every 10 ms
            c, f = cm.from_contacts(d), cm.from_ft(d)
            rec["t"].append(d.time)
            rec["fz_c"].append(sum(c[s].force[2] for s in c))
            rec["fz_ft"].append(sum(f[s].force[2] for s in f))
            rec["w_c"].append([c["right"].weight_ratio, c["left"].weight_ratio])
            rec["w_ft"].append([f["right"].weight_ratio, f["left"].weight_ratio])
            rec["zmp_c"].append([c["right"].zmp, c["left"].zmp])
            rec["zmp_ft"].append([f["right"].zmp, f["left"].zmp])
            rec["com"].append(d.subtree_com[0].copy())
            rec["others"] |= set(cm.non_sole_ground_contacts(d))
            drift = np.array([d.site_xpos[s] for s in sites]) - sole0
            rec["sole_xy_drift"] = max(rec["sole_xy_drift"], np.abs(drift[:, :2]).max())
    rec = {k: (np.array(v) if isinstance(v, list) else v) for k, v in rec.items()}
    rec["mass"] = mj.body_subtreemass[0]
    rec["sole"] = sole
    rec["base_drop"] = base0[2] - d.qpos[2]
    rec["soles"] = np.array([d.site_xpos[s] for s in sites])
    return rec


def test_stands_without_falling_or_slipping(standing):
    assert standing["others"] == set()  # nothing but the soles touches the ground
    assert standing["base_drop"] < 0.005
    assert standing["sole_xy_drift"] < 1e-3


def test_standing_total_force_is_weight(standing):
    mg = standing["mass"] * G
    for key in ("fz_c", "fz_ft"):
        assert np.all(np.abs(standing[key] / mg - 1.0) < 0.01), key


def test_standing_weight_ratio_half(standing):
    for key in ("w_c", "w_ft"):
        w = standing[key]
        assert np.all(np.abs(w - 0.5) < 0.05), key
        np.testing.assert_allclose(w.sum(axis=1), 1.0, atol=1e-9)


def test_standing_zmp_inside_feet_and_sources_agree(standing):
    zc, zf = standing["zmp_c"], standing["zmp_ft"]
    np.testing.assert_allclose(zc, zf, atol=5e-4)  # contact forces vs ankle F/T (0.04 mm seen)
    sole = standing["sole"]
    for i in range(2):  # right, left
        rel = zc[:, i, :2] - standing["soles"][i, :2]
        assert np.all(np.abs(rel[:, 0]) < sole.l_toe + 0.01)
        assert np.all(np.abs(rel[:, 1]) < sole.width / 2)
    # the two feet's CoP, weighted, is near the CoM's ground projection (static balance; the
    # PD-held robot sways by about +/-1 mm, which moves the CoP by a few mm)
    # (over the last 2 s: the pure PD hold sways in pitch for a few seconds after release)
    w = standing["w_c"]
    cop = w[:, 0, None] * zc[:, 0, :2] + w[:, 1, None] * zc[:, 1, :2]
    late = standing["t"] >= 3.0
    assert np.abs(cop - standing["com"][:, :2])[late].max() < 4e-3  # 2.5 mm seen


def _held_robot(sole_kind, ankle_pitch, pen=0.002):
    """Talos with its base welded to the world (no free joint), right ankle pitched by
    ``ankle_pitch`` from half_sitting, base raised so the right sole's lowest point is ``pen``
    below the floor, left leg folded (its foot hangs in the air)."""
    sole = ROBOT.default_sole(sole_kind)
    pm = models.build_pinocchio(ROBOT)
    q = models.reference_configuration(ROBOT, pm)
    q[pm.joints[pm.getJointId("leg_right_5_joint")].idx_q] += ankle_pitch
    for name, dq in (
        ("leg_left_3_joint", -0.3),
        ("leg_left_4_joint", 0.6),
        ("leg_left_5_joint", -0.3),
    ):
        q[pm.joints[pm.getJointId(name)].idx_q] += dq  # fold the left leg: its foot stays up
    pd = pm.createData()
    pin.framesForwardKinematics(pm, pd, q)
    T = pd.oMf[pm.getFrameId(ROBOT.foot("right").sole_frame)]
    prof = sole.outline(200)
    pts = (
        np.column_stack([prof[:, 0], np.zeros(len(prof)), prof[:, 1]]) @ T.rotation.T
        + T.translation
    )
    q[2] += -pts[:, 2].min() - pen
    spec = build_spec(ROBOT, sole)
    spec.delete(spec.joint(ROOT_JOINT))
    base = spec.body(ROBOT.base_link)
    base.pos = q[:3]
    base.quat = [q[6], q[3], q[4], q[5]]
    mj = spec.compile()
    d = mujoco.MjData(mj)
    names = models.actuated_joint_names(pm)
    qadr = np.array([mj.jnt_qposadr[mj.joint(n).id] for n in names])
    dadr = np.array([mj.jnt_dofadr[mj.joint(n).id] for n in names])
    act = np.array([mj.actuator(n).id for n in names])
    q_j = q[7:]
    d.qpos[qadr] = q_j
    kp, kd = _gains(names)
    for _ in range(600):
        tau = kp * (q_j - d.qpos[qadr]) - kd * d.qvel[dadr]
        d.ctrl[act] = tau
        mujoco.mj_step(mj, d)
    return sole, mj, d


@pytest.mark.parametrize("kind", ["clothoid", "circular"])
@pytest.mark.parametrize("ankle_pitch_deg", [2.0, 12.0, 35.0, -3.0, -10.0, -25.0])
def test_rolled_foot_zmp_at_profile_contact_point(kind, ankle_pitch_deg):
    sole, mj, d = _held_robot(kind, math.radians(ankle_pitch_deg))
    cm = ContactMeasure(mj, ROBOT)
    c = cm.from_contacts(d)["right"]
    f = cm.from_ft(d)["right"]
    assert c.in_contact and c.force[2] > 50.0
    assert not cm.from_contacts(d)["left"].in_contact
    s = mj.site(ROBOT.foot("right").sole_frame).id
    R = d.site_xmat[s].reshape(3, 3)
    pitch = math.atan2(R[0, 2], R[0, 0])  # R ~ R_y(pitch)
    assert abs(math.degrees(pitch) - ankle_pitch_deg) < 5.0
    assert abs(R[1, 2]) < 0.02  # no roll to speak of
    # the profile's contact point for this pitch, in the world
    dd = float(sole.phi_inv(pitch))
    assert (dd > sole.l_toe) if pitch > 0 else (dd < -sole.l_heel)
    px, pz = sole.contact_point(dd)
    p_world = d.site_xpos[s] + R @ np.array([px, 0.0, pz])
    assert abs(p_world[2]) < 2.5e-3  # it is the point touching the floor
    assert abs(c.zmp[0] - p_world[0]) < 5e-3
    assert abs(c.zmp[1] - d.site_xpos[s][1]) < sole.width / 2
    # the ankle F/T sensor sees the same wrench
    np.testing.assert_allclose(f.force, c.force, rtol=0.01, atol=1.0)
    assert np.linalg.norm(f.zmp[:2] - c.zmp[:2]) < 1e-3


def test_cop_on_plane_matches_moment_balance():
    """A known set of point forces: the CoP formula returns the force-weighted point."""
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(-0.1, 0.1, (5, 2)), np.zeros(5)])
    fz = rng.uniform(10, 100, 5)
    forces = np.column_stack([rng.uniform(-5, 5, (5, 2)), fz])
    ref = np.array([0.3, -0.2, 0.5])
    F = forces.sum(axis=0)
    tau = np.cross(pts - ref, forces).sum(axis=0)
    cop = cop_on_plane(F, tau, ref, 0.0)
    np.testing.assert_allclose(
        cop[:2], (pts[:, :2] * fz[:, None]).sum(axis=0) / fz.sum(), atol=1e-12
    )
    assert cop[2] == 0.0


def test_contact_forces_decoded_like_mj_contact_force():
    """The vectorised decoding of efc_force equals MuJoCo's mj_contactForce, contact by contact,
    also while the feet slide (tangential forces at the friction limit); the cfrc_ext fast path
    gives the same per-foot wrench."""
    sole = ROBOT.default_sole("clothoid")
    mj = build_mujoco_model(ROBOT, sole)
    pm = models.build_pinocchio(ROBOT)
    jm = JointMap(mj, pm)
    q0 = models.reference_configuration(ROBOT, pm)
    d = mujoco.MjData(mj)
    d.qpos[:], d.qvel[:] = jm.pin_to_mj(q0, np.zeros(pm.nv))
    d.qpos[2] -= 3e-4
    d.qvel[0:2] = [0.3, -0.2]  # sliding
    mujoco.mj_forward(mj, d)
    cm = ContactMeasure(mj, ROBOT)
    assert d.ncon >= 8
    local = cm._contact_frame_forces(d, d.contact, d.ncon)
    f6 = np.zeros(6)
    forces = {"right": np.zeros(3), "left": np.zeros(3)}
    torques = {"right": np.zeros(3), "left": np.zeros(3)}
    for i in range(d.ncon):
        mujoco.mj_contactForce(mj, d, i, f6)
        np.testing.assert_allclose(local[i], f6[:3], atol=1e-9)
        c = d.contact[i]
        floor_first = mj.geom(c.geom1).name == "floor"
        sole_geom = c.geom2 if floor_first else c.geom1
        body = mj.body(mj.geom_bodyid[sole_geom]).name
        side = "right" if body == "right_sole_link" else "left"
        # mj_contactForce: force of geom1 on geom2 in the contact frame
        f = (1.0 if floor_first else -1.0) * (c.frame.reshape(3, 3).T @ f6[:3])
        forces[side] += f
        torques[side] += np.cross(c.pos, f)
    assert np.abs(np.concatenate([local[:, 1], local[:, 2]])).max() > 1.0  # friction active
    w = cm.contact_wrenches(d)
    fast = cm.from_body_wrenches(d)  # cfrc_ext of the sole bodies, computed by mj_forward
    for side in ("right", "left"):
        np.testing.assert_allclose(w[side][0], forces[side], atol=1e-9)
        np.testing.assert_allclose(w[side][1], torques[side], atol=1e-9)
        np.testing.assert_allclose(fast[side].force, forces[side], atol=1e-9)
        p = cop_on_plane(forces[side], torques[side], np.zeros(3), 0.0)
        np.testing.assert_allclose(fast[side].zmp, p, atol=1e-12)
    # and after mj_step (contacts, forces and cfrc_ext all from the step's start state)
    for _ in range(3):
        mujoco.mj_step(mj, d)
    a, b = cm.from_contacts(d), cm.from_body_wrenches(d)
    for side in ("right", "left"):
        np.testing.assert_allclose(a[side].force, b[side].force, atol=1e-9)
        np.testing.assert_allclose(a[side].zmp, b[side].zmp, atol=1e-12)


def test_ft_inertia_compensation_while_rolling():
    """Foot rocked on its toe arc at 2 Hz (base held): with the foot's inertial forces
    compensated the F/T estimate equals the contact one; the weight-only estimate does not."""
    sole, mj, d = _held_robot("clothoid", math.radians(20.0))
    names = models.actuated_joint_names(models.build_pinocchio(ROBOT))
    qadr = np.array([mj.jnt_qposadr[mj.joint(n).id] for n in names])
    dadr = np.array([mj.jnt_dofadr[mj.joint(n).id] for n in names])
    act = np.array([mj.actuator(n).id for n in names])
    q_hold = d.qpos[qadr].copy()
    kp, kd = _gains(names)
    ankle = names.index("leg_right_5_joint")
    cm = ContactMeasure(mj, ROBOT)
    err_dyn, err_static, n = 0.0, 0.0, 0
    for k in range(1000):
        q_des = q_hold.copy()
        q_des[ankle] += 0.15 * math.sin(2.0 * math.pi * 2.0 * k * 1e-3)
        d.ctrl[act] = kp * (q_des - d.qpos[qadr]) - kd * d.qvel[dadr]
        mujoco.mj_step(mj, d)
        c = cm.from_contacts(d)["right"]
        f = cm.from_ft(d)["right"]
        f0 = cm.from_ft(d, inertia=False)["right"]
        if c.in_contact and f.force[2] > 50.0:
            n += 1
            err_dyn = max(err_dyn, np.linalg.norm(f.zmp[:2] - c.zmp[:2]))
            err_static = max(err_static, np.linalg.norm(f0.zmp[:2] - c.zmp[:2]))
            np.testing.assert_allclose(f.force, c.force, atol=1e-6)
    assert n > 200
    assert err_dyn < 1e-6
    assert err_static > 1e-3  # the foot's inertia matters at 2 Hz (about 10 mm seen)

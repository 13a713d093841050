"""MuJoCo and Pinocchio models of Talos agree, and the state/torque conversion is right.

Independent checks: kinematics of every body both models have, the mass matrix and gravity
through the kinetic-energy identity M_pin = T^T M_mj T (T maps Pinocchio v to MuJoCo qvel),
site velocities from MuJoCo against frame velocities from Pinocchio, and integration of the
two configuration spaces over a short time.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import models
from sim.convert import JointMap, quat_wxyz_to_matrix
from sim.mjmodel import build_mujoco_model


@pytest.fixture(scope="module", params=["talos", "g1"])
def setup(request):
    robot = models.get_robot(request.param)
    mj = build_mujoco_model(robot, robot.default_sole("clothoid"))
    pm = models.build_pinocchio(robot)
    return robot, mj, pm, JointMap(mj, pm)


def _random_state(pm, rng):
    q = pin.randomConfiguration(pm, -np.ones(pm.nq), np.ones(pm.nq))
    q[:3] = rng.uniform(-1, 1, 3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    v = rng.normal(size=pm.nv)
    return q, v


def _mj_data(mj, jm, q, v):
    d = mujoco.MjData(mj)
    d.qpos[:], d.qvel[:] = jm.pin_to_mj(q, v)
    mujoco.mj_forward(mj, d)
    return d


def test_same_mass_joints_limits(setup):
    robot, mj, pm, jm = setup
    assert mj.nq == pm.nq and mj.nv == pm.nv and mj.nu == len(robot.actuated_joints)
    assert mj.body_subtreemass[0] == pytest.approx(pin.computeTotalMass(pm), abs=1e-9)
    mj_names = {mj.joint(i).name for i in range(1, mj.njnt)}
    assert set(jm.joint_names) == mj_names == set(robot.actuated_joints)
    assert jm.joint_names == models.actuated_joint_names(pm)
    for i, name in enumerate(jm.joint_names):
        jid = pm.getJointId(name)
        iq, iv = pm.joints[jid].idx_q, pm.joints[jid].idx_v
        mid = mj.joint(name).id
        assert mj.jnt_limited[mid]
        assert mj.jnt_range[mid] == pytest.approx(
            [pm.lowerPositionLimit[iq], pm.upperPositionLimit[iq]], abs=1e-9
        )
        a = jm.ctrl_index[i]
        assert mj.actuator(a).name == name
        assert mj.actuator_ctrlrange[a] == pytest.approx(
            [-pm.effortLimit[iv], pm.effortLimit[iv]], abs=1e-9
        )
        assert mj.dof_armature[mj.jnt_dofadr[mid]] == pytest.approx(pm.armature[iv])


def test_frame_poses_and_com_random_configurations(setup):
    robot, mj, pm, jm = setup
    rng = np.random.default_rng(1)
    pd = pm.createData()
    common = [
        f.name
        for f in pm.frames
        if f.type == pin.FrameType.BODY
        and mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, f.name) >= 0
    ]
    assert len(common) >= 30
    sites = [f.sole_frame for f in robot.feet]
    for _ in range(10):
        q, v = _random_state(pm, rng)
        d = _mj_data(mj, jm, q, v)
        pin.framesForwardKinematics(pm, pd, q)
        for name in common:
            oMf = pd.oMf[pm.getFrameId(name)]
            b = mj.body(name).id
            np.testing.assert_allclose(d.xpos[b], oMf.translation, atol=1e-6)
            np.testing.assert_allclose(d.xmat[b].reshape(3, 3), oMf.rotation, atol=1e-6)
        for name in sites:
            oMf = pd.oMf[pm.getFrameId(name)]
            s = mj.site(name).id
            np.testing.assert_allclose(d.site_xpos[s], oMf.translation, atol=1e-6)
            np.testing.assert_allclose(d.site_xmat[s].reshape(3, 3), oMf.rotation, atol=1e-6)
        np.testing.assert_allclose(d.subtree_com[0], pin.centerOfMass(pm, pd, q), atol=1e-6)


def _velocity_map(jm, q):
    """T (nv, nv) with qvel = T v: base linear velocity rotated to the world, joints permuted."""
    R = quat_wxyz_to_matrix(np.array([q[6], q[3], q[4], q[5]]))
    T = np.zeros((jm.nv_mj, jm.nv_pin))
    T[0:3, 0:3] = R
    T[3:6, 3:6] = np.eye(3)
    T[jm.mj_dadr, jm.pin_dadr] = 1.0
    return T


def test_mass_matrix_and_gravity_agree(setup):
    """Kinetic energy v^T M v / 2 and gravity's virtual work are the same in both models."""
    _, mj, pm, jm = setup
    rng = np.random.default_rng(2)
    pd = pm.createData()
    for _ in range(5):
        q, v = _random_state(pm, rng)
        d = _mj_data(mj, jm, q, np.zeros(pm.nv))
        M_mj = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, d, M_mj)
        T = _velocity_map(jm, q)
        M_pin = pin.crba(pm, pd, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(T.T @ M_mj @ T, M_pin, atol=1e-6)
        g_pin = pin.computeGeneralizedGravity(pm, pd, q)
        np.testing.assert_allclose(T.T @ d.qfrc_bias, g_pin, atol=1e-6)  # qvel = 0: gravity only


def test_velocity_convention(setup):
    """Sole-frame velocities: MuJoCo (from qvel) equals Pinocchio (from v)."""
    robot, mj, pm, jm = setup
    rng = np.random.default_rng(3)
    pd = pm.createData()
    vel = np.zeros(6)
    for _ in range(5):
        q, v = _random_state(pm, rng)
        d = _mj_data(mj, jm, q, v)
        pin.forwardKinematics(pm, pd, q, v)
        pin.updateFramePlacements(pm, pd)
        for f in robot.feet:
            mujoco.mj_objectVelocity(
                mj, d, mujoco.mjtObj.mjOBJ_SITE, mj.site(f.sole_frame).id, vel, 0
            )
            nu = pin.getFrameVelocity(pm, pd, pm.getFrameId(f.sole_frame), pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(vel[3:], nu.linear, atol=1e-9)  # MuJoCo: [angular, linear]
            np.testing.assert_allclose(vel[:3], nu.angular, atol=1e-9)


def test_integration_agrees(setup):
    """Integrating qvel in MuJoCo and v in Pinocchio for 10 us reaches the same configuration.

    MuJoCo moves the base along its world velocity, Pinocchio along the SE(3) exponential; they
    differ at second order (|w||v| dt^2 / 2 ~ 5e-11 m), a wrong frame at first order (~1e-5 m).
    """
    _, mj, pm, jm = setup
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, v = _random_state(pm, rng)
        qpos, qvel = jm.pin_to_mj(q, v)
        mujoco.mj_integratePos(mj, qpos, qvel, 1e-5)
        q1 = pin.integrate(pm, q, v * 1e-5)
        q1_from_mj, _ = jm.mj_to_pin(qpos, qvel)
        np.testing.assert_allclose(q1_from_mj, q1, atol=1e-9)


def test_round_trip(setup):
    _, mj, pm, jm = setup
    rng = np.random.default_rng(5)
    q, v = _random_state(pm, rng)
    q2, v2 = jm.mj_to_pin(*jm.pin_to_mj(q, v))
    np.testing.assert_allclose(q2, q, atol=1e-12)
    np.testing.assert_allclose(v2, v, atol=1e-12)
    qpos, qvel = jm.pin_to_mj(q, v)
    assert qpos[3:7] == pytest.approx([q[6], q[3], q[4], q[5]])


def test_tau_to_ctrl_drives_the_named_joint(setup):
    """The torque MuJoCo applies at each joint (qfrc_actuator) is Pinocchio's tau for that name."""
    _, mj, pm, jm = setup
    rng = np.random.default_rng(6)
    tau = rng.uniform(-0.9, 0.9, jm.n_joints)  # inside every effort limit (Talos grippers: 1 N m)
    d = mujoco.MjData(mj)
    d.ctrl[:] = jm.tau_to_ctrl(tau)
    mujoco.mj_forward(mj, d)
    for i, name in enumerate(jm.joint_names):
        assert d.qfrc_actuator[mj.jnt_dofadr[mj.joint(name).id]] == pytest.approx(tau[i])
    np.testing.assert_allclose(jm.ctrl_to_tau(d.ctrl), tau)
    with pytest.raises(Exception, match="shape"):
        jm.tau_to_ctrl(np.zeros(3))


def test_inverse_dynamics_agree(setup):
    """pin.rnea and mj_inverse give the same joint torques for random q, v, a (damping off)."""
    _, mj, pm, jm = setup
    rng = np.random.default_rng(7)
    pd = pm.createData()
    d = mujoco.MjData(mj)
    saved = mj.opt.disableflags
    mj.opt.disableflags |= (
        mujoco.mjtDisableBit.mjDSBL_DAMPER | mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    )
    try:
        for _ in range(3):
            q, v = _random_state(pm, rng)
            v[:6] = 0.0  # base at rest: base accelerations then map like velocities
            a = rng.normal(size=pm.nv)
            d.qpos[:], d.qvel[:] = jm.pin_to_mj(q, v)
            _, d.qacc[:] = jm.pin_to_mj(q, a)
            mujoco.mj_inverse(mj, d)
            tau_pin = pin.rnea(pm, pd, q, v, a)
            T = _velocity_map(jm, q)
            np.testing.assert_allclose(T.T @ d.qfrc_inverse, tau_pin, atol=1e-6)
    finally:
        mj.opt.disableflags = saved

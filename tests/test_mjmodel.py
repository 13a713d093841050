"""The MuJoCo model built with MjSpec: structure, sole geometry in place, and the MJCF export."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import models
from sim.cli import main as cli_main
from sim.mjmodel import (
    CONTYPE_BODY,
    CONTYPE_SOLE,
    SOLE_PARTS,
    build_mujoco_model,
    sole_geom_name,
    sole_part_geom_name,
    sole_thickness,
)
from sim.sole_mesh import make_sole_mesh, make_sole_parts

ROBOT = models.get_robot("talos")


@pytest.fixture(scope="module", params=["talos", "g1"])
def robot_model(request):
    robot = models.get_robot(request.param)
    return robot, build_mujoco_model(robot, robot.default_sole("clothoid"))


def test_structure(robot_model):
    robot, model = robot_model
    assert model.opt.timestep == 1e-3
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert model.body(model.jnt_bodyid[0]).name == robot.base_link
    assert model.nu == len(robot.actuated_joints)
    for a in range(model.nu):
        j = model.actuator_trnid[a, 0]
        assert model.actuator(a).name == model.joint(j).name
        assert model.actuator_gear[a, 0] == 1.0
        assert model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE  # a pure torque motor
        assert model.actuator_ctrllimited[a]
        dof = model.jnt_dofadr[j]
        name = model.joint(j).name
        assert model.dof_damping[dof] == pytest.approx(robot.damping(name))
        assert model.dof_armature[dof] == pytest.approx(robot.armature(name))
    # sensors: ankle F/T (3 + 3 each) and the IMU
    dims = {model.sensor(i).name: model.sensor_dim[i] for i in range(model.nsensor)}
    for f in robot.feet:
        assert dims[f"{f.ft_site}_force"] == 3 and dims[f"{f.ft_site}_torque"] == 3
        site = model.site(f.ft_site)
        assert model.body(site.bodyid[0]).name == f.ankle_link
        assert model.body(model.site(f.sole_frame).bodyid[0]).name == f.sole_link
    for prefix in ("imu", "base_imu"):
        assert dims[f"{prefix}_gyro"] == 3 and dims[f"{prefix}_acc"] == 3
        assert dims[f"{prefix}_quat"] == 4
    assert model.body(model.site("base_imu").bodyid[0]).name == robot.base_link
    assert model.body(model.site("imu").bodyid[0]).name == robot.imu_link
    # visual meshes kept (group 1, no contact)
    vis = [g for g in range(model.ngeom) if model.geom_group[g] == 1]
    assert sum(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH for g in vis) >= 25
    assert all(model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0 for g in vis)


def test_only_soles_collide_with_each_other_never(robot_model):
    """Soles and other links may touch the floor only; no robot geom collides with another."""
    robot, model = robot_model
    floor = model.geom("floor").id
    sole_ids = {
        model.geom(sole_part_geom_name(f.side, p)).id for f in robot.feet for p in SOLE_PARTS
    }
    robot_geoms = [g for g in range(model.ngeom) if g != floor]
    for g in robot_geoms:
        ct, ca = model.geom_contype[g], model.geom_conaffinity[g]
        assert ca == 0  # nothing collides INTO a robot geom: no self-collision
        if g in sole_ids:
            assert ct == CONTYPE_SOLE
        else:
            assert ct in (0, CONTYPE_BODY)
        assert bool(ct & model.geom_conaffinity[floor]) == (ct != 0)
    # the original foot collision meshes are gone: only the sole pieces collide below the ankle
    for f in robot.feet:
        for b in (model.body(f.ankle_link).id, model.body(f.sole_link).id):
            colliding = {
                g
                for g in range(model.ngeom)
                if model.geom_bodyid[g] == b and model.geom_contype[g] != 0
            }
            assert colliding <= sole_ids
    assert len(sole_ids) == 6
    pm = models.build_pinocchio(robot)
    assert abs(model.body_subtreemass[0] - pin.computeTotalMass(pm)) < 1e-9  # soles add no mass


@pytest.mark.parametrize(
    "name, kind", [("talos", "circular"), ("talos", "clothoid"), ("g1", "circular")]
)
def test_sole_geometry_in_the_sole_frame(name, kind):
    """The compiled sole meshes (MuJoCo re-centres them) sit at the sole frame where we put them."""
    robot = models.get_robot(name)
    sole = robot.default_sole(kind)
    m = build_mujoco_model(robot, sole)
    d = mujoco.MjData(m)
    d.qpos[3] = 1.0
    d.qpos[7:] = 0.2
    mujoco.mj_forward(m, d)
    assert sole_thickness(robot, sole) == robot.sole_thickness_m  # defaults fit the robot's
    full = make_sole_mesh(sole, robot.sole_thickness_m)
    parts = make_sole_parts(sole, robot.sole_thickness_m)
    for f in robot.feet:
        s = m.site(f.sole_frame).id
        Rs, ps = d.site_xmat[s].reshape(3, 3), d.site_xpos[s]
        for gname, ref in (
            (sole_geom_name(f.side), full),
            (sole_part_geom_name(f.side, "toe"), parts.toe),
            (sole_part_geom_name(f.side, "heel"), parts.heel),
        ):
            g = m.geom(gname).id
            mid = m.geom_dataid[g]
            v = m.mesh_vert[m.mesh_vertadr[mid] : m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
            world = v @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
            local = (world - ps) @ Rs
            # same point sets (MuJoCo may reorder vertices)
            dist = np.linalg.norm(local[:, None, :] - ref.vertices[None, :, :], axis=2)
            assert dist.min(axis=1).max() < 1e-6 and dist.min(axis=0).max() < 1e-6
        g = m.geom(sole_part_geom_name(f.side, "flat")).id
        assert m.geom_size[g] == pytest.approx(parts.flat_half_size)
        assert (d.geom_xpos[g] - ps) @ Rs == pytest.approx(parts.flat_center, abs=1e-9)


def test_cli_writes_mjcf_that_mujoco_opens(tmp_path, capsys):
    out = tmp_path / "talos.xml"
    assert cli_main(["model", "talos", "--sole", "circular", "--out", str(out)]) == 0
    assert out.is_file() and (tmp_path / "talos_meshes").is_dir()
    assert str(tmp_path) not in out.read_text()  # meshes referenced relative to the file
    loaded = mujoco.MjModel.from_xml_path(str(out))
    ref = build_mujoco_model(ROBOT, ROBOT.default_sole("circular"))
    assert (loaded.nq, loaded.nv, loaded.nu, loaded.nmesh) == (ref.nq, ref.nv, ref.nu, ref.nmesh)
    # MuJoCo's MJCF writer prints 6 significant digits
    np.testing.assert_allclose(loaded.body_mass, ref.body_mass, rtol=1e-5)
    np.testing.assert_allclose(loaded.mesh_vert, ref.mesh_vert, atol=1e-6)
    np.testing.assert_allclose(loaded.actuator_ctrlrange, ref.actuator_ctrlrange)
    assert loaded.nkey == 1 and loaded.key(0).name == "half_sitting"
    # the keyframe stands the robot on its soles
    d = mujoco.MjData(loaded)
    mujoco.mj_resetDataKeyframe(loaded, d, 0)
    mujoco.mj_forward(loaded, d)
    for f in ROBOT.feet:
        assert abs(d.site_xpos[loaded.site(f.sole_frame).id][2]) < 1e-5  # 6-digit MJCF
    assert "wrote" in capsys.readouterr().out


def test_cli_errors(tmp_path, capsys):
    assert cli_main(["model", "atlas", "--out", str(tmp_path / "m.xml")]) == 2
    err = capsys.readouterr().err
    assert "unknown robot 'atlas'" in err and "talos" in err
    assert cli_main(["model", "talos", "--out", str(tmp_path / "nodir" / "m.xml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_tall_sole_gets_a_thicker_mesh():
    """A scenario's sole whose tips rise above the robot's sole thickness still builds."""
    from planner.sole import make_sole

    sole = make_sole("circular", l_heel=0.05, l_toe=0.05, width=0.13, r_heel=0.1, r_toe=0.12)
    tip_z = sole.contact_point(sole.d_max)[1]
    assert tip_z > ROBOT.sole_thickness_m
    assert sole_thickness(ROBOT, sole) == pytest.approx(tip_z + 0.01)
    m = build_mujoco_model(ROBOT, sole)
    g = m.geom(sole_geom_name("right")).id
    mid = m.geom_dataid[g]
    v = m.mesh_vert[m.mesh_vertadr[mid] : m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
    assert np.ptp(v @ np.eye(3), axis=0).max() > 0.2  # the whole sole is there
    assert sole_thickness(ROBOT, ROBOT.default_sole("clothoid")) == ROBOT.sole_thickness_m


def test_imus_read_the_base_and_torso_motion(robot_model):
    """Base IMU: gyro = free-joint angular velocity (base frame), quat = base orientation;
    robot IMU: gyro = its frame's angular velocity from Pinocchio, in the site axes."""
    from sim.convert import JointMap

    robot, model = robot_model
    pm = models.build_pinocchio(robot)
    jm = JointMap(model, pm)
    rng = np.random.default_rng(0)
    q = pin.randomConfiguration(pm, -np.ones(pm.nq), np.ones(pm.nq))
    v = rng.normal(size=pm.nv)
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = jm.pin_to_mj(q, v)
    mujoco.mj_forward(model, d)

    def sensor(name):
        s = model.sensor(name)
        return d.sensordata[s.adr[0] : s.adr[0] + s.dim[0]]

    np.testing.assert_allclose(sensor("base_imu_gyro"), v[3:6], atol=1e-9)
    quat = sensor("base_imu_quat")
    np.testing.assert_allclose(quat * np.sign(quat[0]), d.qpos[3:7] * np.sign(d.qpos[3]), atol=1e-9)
    pd = pm.createData()
    pin.forwardKinematics(pm, pd, q, v)
    pin.updateFramePlacements(pm, pd)
    fid = pm.getFrameId(robot.imu_link)
    w_local = pin.getFrameVelocity(pm, pd, fid, pin.LOCAL).angular
    R_site = d.site_xmat[model.site("imu").id].reshape(3, 3)
    R_frame = pd.oMf[fid].rotation
    np.testing.assert_allclose(sensor("imu_gyro"), R_site.T @ R_frame @ w_local, atol=1e-9)

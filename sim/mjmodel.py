"""The MuJoCo model of a robot, built in code with ``mujoco.MjSpec`` from the robot's URDF.

What :func:`build_spec` does to the URDF (nothing is hand-edited or copied):

- resolves ``package://`` mesh URIs against the robot's package directory and keeps the
  visual meshes (``compiler.discardvisual = false``; visual geoms are group 1, no contact);
- keeps fixed links as bodies (``fusestatic = false``) so sole links and the IMU link exist
  by name, as in Pinocchio;
- adds a free joint ``root_joint`` on the base link (without it the base is welded to the
  world); its qpos is ``[x, y, z, qw, qx, qy, qz]``, its qvel ``[v (WORLD frame), w (BODY)]``;
- joint damping and armature from the description (stated in ``models/<robot>.py``);
- one ``motor`` actuator per actuated joint, named like the joint, gear 1,
  ``ctrlrange = +/-`` the URDF effort limit (:func:`urdf_effort_limits`);
- the foot's own collision geometry (ankle link and sole link) is removed and replaced by the
  sole of :mod:`sim.sole_mesh`: the convex sole mesh ``<side>_sole_geom`` (group 2, rendered,
  no contact) and, for contact, the same solid cut at the ends of the flat section into three
  convex pieces ``<side>_sole_heel`` (mesh), ``<side>_sole_flat`` (box), ``<side>_sole_toe``
  (mesh), group 4, all in the sole link at the sole frame. One convex mesh gives at most a
  few clustered plane contacts and a flat-footed robot rocks on them (measured: contacts
  only at the front of the flat section); the box gives its four corners;
- contacts: the soles (contype 1) collide with the floor only. Every other link keeps its URDF
  collision mesh in group 3 with contype 2 and conaffinity 0: it collides with the floor
  (conaffinity 3) and with nothing else, so a link that hits the ground (a fall) produces
  a real contact that ``sim.contact.ContactMeasure.non_sole_ground_contacts`` reports,
  while the robot never collides with itself (no self-collision model);
- a ground plane ``floor`` at z = 0, 1 ms time step, ``implicitfast`` integrator;
- sites ``<side>_sole_frame`` (the planner's sole frame), ``<side>_ankle_ft`` at each ankle
  joint centre with sensors ``<side>_ankle_ft_force``/``_torque`` (MuJoCo ``force``/``torque``
  sensors: the wrench that the ankle link's parent exerts on the ankle link's subtree, in the
  site frame, torque about the site), site ``imu`` on the robot's IMU link (Talos: on the
  torso) with sensors ``imu_gyro``, ``imu_acc`` (accelerometer) and ``imu_quat`` (framequat,
  w x y z, world), and the same three at the base link's origin, site ``base_imu``:
  ``base_imu_gyro`` (= the free joint's angular velocity, base frame), ``base_imu_acc``,
  ``base_imu_quat`` (= the base orientation).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from models.description import RobotDescription
from planner.errors import HeeltoeError
from planner.sole import SoleProfile
from sim.sole_mesh import DEFAULT_N_PER_ARC, SoleMesh, make_sole_mesh, make_sole_parts

TIMESTEP_S = 1e-3
ROOT_JOINT = "root_joint"
FLOOR = "floor"
BASE_IMU_SITE = "base_imu"
#: Contact bits: soles, other links; the floor accepts both.
CONTYPE_SOLE = 1
CONTYPE_BODY = 2
GROUP_VISUAL = 1
GROUP_SOLE = 2
GROUP_BODY_COLLISION = 3
GROUP_SOLE_COLLISION = 4
#: Contact parameters of the soles and the floor: friction 1 (sliding), torsional and rolling
#: small; contact time constant 5 ms (>= 2 time steps, MuJoCo's stability bound), critically
#: damped; impedance 0.95 -> 0.99 over 1 mm of penetration. Talos standing sinks ~0.1 mm.
FLOOR_FRICTION = (1.0, 0.005, 0.0001)
SOLE_SOLREF = (0.005, 1.0)
SOLE_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


def sole_geom_name(side: str) -> str:
    """Visual (non-colliding) geom of the whole sole mesh."""
    return f"{side}_sole_geom"


#: Pieces of the sole's collision geometry (see :class:`sim.sole_mesh.SoleParts`).
SOLE_PARTS = ("heel", "flat", "toe")


def sole_part_geom_name(side: str, part: str) -> str:
    """Colliding geom of one piece of the sole: ``<side>_sole_<heel|flat|toe>``."""
    return f"{side}_sole_{part}"


def sole_thickness(robot: RobotDescription, sole: SoleProfile) -> float:
    """Height of the sole mesh: the robot's, or 1 cm above the tips if they are higher."""
    tips = sole.contact_point(np.array([sole.d_min, sole.d_max]))[:, 1].max()
    return max(robot.sole_thickness_m, float(tips) + 0.01)


def _add_mesh(spec: mujoco.MjSpec, name: str, mesh: SoleMesh) -> str:
    m = spec.add_mesh(name=name)
    m.uservert = mesh.vertices.ravel().tolist()
    m.userface = mesh.faces.ravel().tolist()
    return name


def urdf_effort_limits(urdf: str | Path) -> dict[str, float]:
    """``<limit effort>`` of every revolute/prismatic/continuous joint of a URDF (N m or N)."""
    root = ET.parse(str(urdf)).getroot()
    out: dict[str, float] = {}
    for j in root.findall("joint"):
        if j.get("type") in ("revolute", "prismatic", "continuous"):
            lim = j.find("limit")
            name, effort = j.get("name"), None if lim is None else lim.get("effort")
            if name is None or effort is None:
                raise HeeltoeError(f"{urdf}: joint {name!r}: no <limit effort>")
            out[name] = float(effort)
    return out


def _urdf_for_mujoco(robot: RobotDescription) -> str:
    """URDF text with package URIs resolved and a ``<mujoco><compiler>`` element added."""
    robot.check_files()
    text = robot.urdf.read_text()
    pkg = str(robot.package_dirs[0]).rstrip("/") + "/"
    text = text.replace(robot.package_prefix, pkg)
    root = ET.fromstring(text)
    mj = ET.Element("mujoco")
    ET.SubElement(mj, "compiler", discardvisual="false", fusestatic="false", strippath="false")
    root.insert(0, mj)
    return ET.tostring(root, encoding="unicode")


def build_spec(
    robot: RobotDescription, sole: SoleProfile, n_per_arc: int = DEFAULT_N_PER_ARC
) -> mujoco.MjSpec:
    """The robot's ``MjSpec`` with the curved soles of ``sole`` (see the module docstring)."""
    spec = mujoco.MjSpec.from_string(_urdf_for_mujoco(robot))
    spec.modelname = robot.name
    spec.option.timestep = TIMESTEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 720

    base = spec.body(robot.base_link)
    if base is None:
        raise HeeltoeError(f"{robot.urdf}: base link {robot.base_link!r} not found")
    base.add_freejoint(name=ROOT_JOINT)

    effort = urdf_effort_limits(robot.urdf)
    for j in list(spec.joints):
        if j.type == mujoco.mjtJoint.mjJNT_FREE:
            continue
        j.damping = np.array([robot.damping(j.name), 0.0, 0.0])  # linear term only
        j.armature = robot.armature(j.name)
        act = spec.add_actuator(name=j.name, target=j.name)
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_motor()
        act.gear[0] = 1.0
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = np.array([-effort[j.name], effort[j.name]])

    foot_bodies = {f.ankle_link for f in robot.feet} | {f.sole_link for f in robot.feet}
    for g in list(spec.geoms):
        if g.contype == 0 and g.conaffinity == 0:
            g.group = GROUP_VISUAL
            continue
        if g.parent.name in foot_bodies:
            spec.delete(g)
            continue
        g.contype = CONTYPE_BODY
        g.conaffinity = 0
        g.group = GROUP_BODY_COLLISION

    _add_floor(spec)
    thickness = sole_thickness(robot, sole)
    parts = make_sole_parts(sole, thickness, n_per_arc)
    full = make_sole_mesh(sole, thickness, n_per_arc)
    offset = robot.sole_offset_array()
    for foot in robot.feet:
        body = spec.body(foot.sole_link)
        if body is None:
            raise HeeltoeError(f"{robot.urdf}: sole link {foot.sole_link!r} not found")
        # the whole sole, for rendering (no contact)
        vis = body.add_geom(
            name=sole_geom_name(foot.side),
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=_add_mesh(spec, f"{foot.side}_sole_mesh", full),
            pos=offset,
        )
        vis.contype = vis.conaffinity = 0
        vis.group = GROUP_SOLE
        vis.density = 0.0
        vis.rgba = np.array([0.9, 0.5, 0.1, 1.0])
        # the same solid in three convex pieces, for contact (see sim.sole_mesh.SoleParts)
        pieces = [
            body.add_geom(
                name=sole_part_geom_name(foot.side, part),
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=_add_mesh(spec, f"{foot.side}_sole_{part}_mesh", getattr(parts, part)),
                pos=offset,
            )
            for part in ("heel", "toe")
        ]
        if parts.flat_center is not None:
            pieces.append(
                body.add_geom(
                    name=sole_part_geom_name(foot.side, "flat"),
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    size=parts.flat_half_size,
                    pos=offset + parts.flat_center,
                )
            )
        for g in pieces:
            g.contype = CONTYPE_SOLE
            g.conaffinity = 0
            g.condim = 3
            g.group = GROUP_SOLE_COLLISION
            g.solref = np.array(SOLE_SOLREF)
            g.solimp = np.array(SOLE_SOLIMP)
            g.density = 0.0
            g.rgba = np.array([0.2, 0.6, 0.9, 0.5])
        body.add_site(name=foot.sole_frame, pos=robot.sole_offset_array(), size=[0.01] * 3)
        ankle = spec.body(foot.ankle_link)
        ankle.add_site(name=foot.ft_site, pos=[0.0, 0.0, 0.0], size=[0.01] * 3)
        for suffix, st in (
            ("force", mujoco.mjtSensor.mjSENS_FORCE),
            ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
        ):
            spec.add_sensor(
                name=f"{foot.ft_site}_{suffix}",
                type=st,
                objtype=mujoco.mjtObj.mjOBJ_SITE,
                objname=foot.ft_site,
            )

    # the robot's IMU where its URDF puts it (Talos: imu_link on the torso), and one at the
    # base link's origin (axes of the base), the base IMU of the issue
    imu_body = spec.body(robot.imu_link) or base
    imu_body.add_site(name="imu", size=[0.01] * 3)
    base.add_site(name=BASE_IMU_SITE, size=[0.01] * 3)
    for site, prefix in (("imu", "imu"), (BASE_IMU_SITE, BASE_IMU_SITE)):
        for suffix, st in (
            ("gyro", mujoco.mjtSensor.mjSENS_GYRO),
            ("acc", mujoco.mjtSensor.mjSENS_ACCELEROMETER),
            ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
        ):
            spec.add_sensor(
                name=f"{prefix}_{suffix}", type=st, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site
            )
    return spec


def _add_floor(spec: mujoco.MjSpec) -> None:
    tex = spec.add_texture(
        name="floor_tex",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.25, 0.3, 0.35],
        rgb2=[0.4, 0.45, 0.5],
        width=256,
        height=256,
    )
    mat = spec.add_material(name="floor_mat", texrepeat=[4, 4], reflectance=0.1)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    floor = spec.worldbody.add_geom(
        name=FLOOR,
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        material=mat.name,
    )
    floor.contype = 0
    floor.conaffinity = CONTYPE_SOLE | CONTYPE_BODY
    floor.condim = 3
    floor.friction = np.array(FLOOR_FRICTION)
    floor.group = 0
    spec.worldbody.add_light(
        name="sun", pos=[0, 0, 3], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    )


def build_mujoco_model(
    robot: RobotDescription, sole: SoleProfile, n_per_arc: int = DEFAULT_N_PER_ARC
) -> mujoco.MjModel:
    """Compiled MuJoCo model (see :func:`build_spec`)."""
    return build_spec(robot, sole, n_per_arc).compile()

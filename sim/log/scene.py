"""The static 3D scene of a run as a ``foxglove.SceneUpdate`` (ground, robot, soles, plan).

Built from the SDK's message types (:mod:`sim.log.foxglove`) and written as protobuf.

Every robot entity is locked to its MuJoCo body's frame (named as in ``/tf``), so Foxglove
moves it with the logged transforms. Visual meshes become their convex hulls (Talos's
visual meshes have ~150 000 triangles, too many for a log); the curved soles are the
exact collision meshes the simulation uses; boxes, cylinders, spheres and capsules become
Foxglove primitives. The plan adds its footprints (sole outline at each footstep) and the
reference CoM and ZMP paths.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import mujoco
import numpy as np

from sim.log import foxglove as fx

if TYPE_CHECKING:
    from foxglove.messages import Color, LinePrimitive, SceneEntity, SceneUpdate

    from planner.footsteps import Footstep
    from planner.plan import Plan

#: MuJoCo geom groups drawn: 1 visual, 2 soles (see sim.mjmodel).
DRAWN_GROUPS = (1, 2)
SOLE_GROUP = 2
#: Sampling period of the plan's reference paths in the scene (s).
PATH_DT_S = 0.01


def _geom_rgba(m: mujoco.MjModel, g: int) -> Color:
    mat = int(m.geom_matid[g])
    rgba = m.mat_rgba[mat] if mat >= 0 else m.geom_rgba[g]
    return fx.color(*rgba)


def mesh_arrays(m: mujoco.MjModel, mesh_id: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of a compiled mesh, in the mesh (geom) frame."""
    va, vn = int(m.mesh_vertadr[mesh_id]), int(m.mesh_vertnum[mesh_id])
    fa, fn = int(m.mesh_faceadr[mesh_id]), int(m.mesh_facenum[mesh_id])
    return np.array(m.mesh_vert[va : va + vn]), np.array(m.mesh_face[fa : fa + fn])


def convex_hull(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of a point set: (vertices (V', 3), faces (F', 3)), faces outward."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(vertices)
    except QhullError:  # flat or degenerate: keep the points as they are (no faces)
        return vertices, np.zeros((0, 3), dtype=np.int64)
    used = np.unique(hull.simplices)
    remap = -np.ones(len(vertices), dtype=np.int64)
    remap[used] = np.arange(len(used))
    faces = remap[hull.simplices]
    # Orient each face outward (Qhull's simplices are unordered).
    pts = vertices[used]
    centre = pts.mean(axis=0)
    a, b, c = pts[faces[:, 0]], pts[faces[:, 1]], pts[faces[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), a - centre) < 0
    faces[flip] = faces[flip][:, ::-1]
    return pts, faces


def _geom_primitives(m: mujoco.MjModel, g: int) -> dict[str, list[fx.Primitive]]:
    """Foxglove primitives of one geom, in its body's frame."""
    pos, quat, size = m.geom_pos[g], m.geom_quat[g], m.geom_size[g]
    rgba = _geom_rgba(m, g)
    t = int(m.geom_type[g])
    G = mujoco.mjtGeom
    if t == G.mjGEOM_MESH:
        verts, faces = mesh_arrays(m, int(m.geom_dataid[g]))
        if int(m.geom_group[g]) != SOLE_GROUP:
            verts, faces = convex_hull(verts)
        if len(faces) == 0:
            return {}
        return {"triangles": [fx.triangle_list(verts, faces, rgba, pos, quat)]}
    if t == G.mjGEOM_BOX:
        return {"cubes": [fx.cube(pos, 2 * size, rgba, quat)]}
    if t == G.mjGEOM_SPHERE:
        return {"spheres": [fx.sphere(pos, 2 * size[0], rgba)]}
    if t in (G.mjGEOM_CYLINDER, G.mjGEOM_CAPSULE):
        r, h = float(size[0]), float(size[1])
        out: dict[str, list[fx.Primitive]] = {"cylinders": [fx.cylinder(pos, quat, r, 2 * h, rgba)]}
        if t == G.mjGEOM_CAPSULE:
            axis = np.zeros(3)
            mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, h]), quat)
            out["spheres"] = [fx.sphere(pos + s * axis, 2 * r, rgba) for s in (-1.0, 1.0)]
        return out
    return {}


def robot_entities(m: mujoco.MjModel, t_ns: int = 0) -> list[SceneEntity]:
    """One entity per body with drawn geoms, locked to the body frame."""
    per_body: dict[int, dict[str, list[fx.Primitive]]] = {}
    for g in range(m.ngeom):
        body = int(m.geom_bodyid[g])
        if body == 0 or int(m.geom_group[g]) not in DRAWN_GROUPS:
            continue
        prims = per_body.setdefault(body, {})
        for kind, items in _geom_primitives(m, g).items():
            prims.setdefault(kind, []).extend(items)
    entities = []
    for body, prims in sorted(per_body.items()):
        name = m.body(body).name
        entities.append(
            fx.scene_entity(f"robot/{name}", t_ns, frame_id=name, frame_locked=True, **prims)
        )
    return entities


def sole_extent(m: mujoco.MjModel, side: str) -> tuple[float, float, float, float] | None:
    """(x_min, x_max, y_min, y_max) of the ``<side>_sole_geom`` mesh in the sole frame."""
    try:
        g = m.geom(f"{side}_sole_geom")
        site = m.site(f"{side}_sole_frame")
    except KeyError:
        return None
    verts, _ = mesh_arrays(m, int(g.dataid[0]))
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, g.quat)
    in_body = verts @ R.reshape(3, 3).T + g.pos
    Rs = np.zeros(9)
    mujoco.mju_quat2Mat(Rs, site.quat)
    in_sole = (in_body - site.pos) @ Rs.reshape(3, 3)
    return (
        float(in_sole[:, 0].min()),
        float(in_sole[:, 0].max()),
        float(in_sole[:, 1].min()),
        float(in_sole[:, 1].max()),
    )


def _plan_footsteps(plan: Plan) -> list[Footstep]:
    steps = getattr(plan, "footsteps", None)
    if steps is None:
        traj = getattr(plan, "com_zmp", None)
        steps = getattr(traj, "footsteps", None)
    return list(steps or [])


def plan_entities(m: mujoco.MjModel, plan: Plan, t_ns: int = 0) -> list[SceneEntity]:
    """Footprints of the plan's footsteps and its reference CoM / ZMP paths (world frame)."""
    lines: list[LinePrimitive] = []
    colors = {"right": fx.color(0.9, 0.2, 0.2), "left": fx.color(0.2, 0.4, 0.9)}
    for step in _plan_footsteps(plan):
        ext = sole_extent(m, step.foot)
        if ext is None:
            continue
        x0, x1, y0, y1 = ext
        corners = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
        c, s = np.cos(step.yaw), np.sin(step.yaw)
        world = corners @ np.array([[c, s], [-s, c]]) + [step.x, step.y]
        pts = np.column_stack([world, np.full(4, 0.001)])
        lines.append(fx.line(pts, colors.get(step.foot, fx.color(1, 1, 1)), 0.004, fx.LINE_LOOP))
    duration = float(getattr(plan, "duration", 0.0))
    if duration > 0 and hasattr(plan, "sample"):
        ts = np.arange(0.0, duration + 0.5 * PATH_DT_S, PATH_DT_S)
        samples = [plan.sample(float(t)) for t in ts]
        com = np.array([s.com for s in samples])
        zmp = np.array([s.zmp for s in samples])
        lines.append(fx.line(com, fx.color(0.2, 0.8, 0.2), 0.004))
        lines.append(
            fx.line(
                np.column_stack([com[:, :2], np.full(len(com), 0.002)]),
                fx.color(0.2, 0.8, 0.2, 0.5),
                0.003,
            )
        )
        zmp[:, 2] = 0.002
        lines.append(fx.line(zmp, fx.color(1.0, 0.8, 0.0), 0.004))
    return [fx.scene_entity("plan", t_ns, lines=lines)] if lines else []


def ground_entity(
    x_range: tuple[float, float], y_range: tuple[float, float], t_ns: int = 0
) -> SceneEntity:
    """A grey ground slab with a 0.5 m grid."""
    (x0, x1), (y0, y1) = x_range, y_range
    slab = fx.cube(
        ((x0 + x1) / 2, (y0 + y1) / 2, -0.005),
        (x1 - x0, y1 - y0, 0.01),
        fx.color(0.5, 0.5, 0.5, 0.6),
    )
    seg = []
    for x in np.arange(np.floor(x0 * 2) / 2, x1 + 1e-9, 0.5):
        seg += [[x, y0, 0.0005], [x, y1, 0.0005]]
    for y in np.arange(np.floor(y0 * 2) / 2, y1 + 1e-9, 0.5):
        seg += [[x0, y, 0.0005], [x1, y, 0.0005]]
    grid = fx.line(np.array(seg), fx.color(0.3, 0.3, 0.3, 0.8), 0.003, fx.LINE_LIST)
    return fx.scene_entity("ground", t_ns, cubes=[slab], lines=[grid])


def static_scene(m: mujoco.MjModel, plan: Plan | None, t_ns: int = 0) -> SceneUpdate:
    """The ``foxglove.SceneUpdate`` written once at the start of a run."""
    xs, ys = [-1.0, 2.0], [-1.0, 1.0]
    for step in _plan_footsteps(plan) if plan is not None else []:
        xs += [step.x - 1.0, step.x + 1.0]
        ys += [step.y - 1.0, step.y + 1.0]
    entities = [ground_entity((min(xs), max(xs)), (min(ys), max(ys)), t_ns)]
    if plan is not None:
        entities += plan_entities(m, plan, t_ns)
    entities += robot_entities(m, t_ns)
    return fx.SceneUpdate(entities=entities)

"""Foxglove messages built with Foxglove's SDK (``foxglove-sdk``): its own message types.

The SDK ships the well-known schemas (``foxglove.FrameTransforms``, ``foxglove.SceneUpdate``,
...) as types that encode to protobuf; :func:`schema` gives the SDK's schema of a type for a
channel that logs the encoded bytes. Conventions of these types: times are
``Timestamp(sec, nsec)``, quaternions ``x y z w`` (the rest of heeltoe uses w x y z), colours
``r g b a`` in [0, 1], lengths in metres.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, TypeAlias

import numpy as np
from foxglove import Schema
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    Duration,
    FrameTransform,
    FrameTransforms,
    LinePrimitive,
    LinePrimitiveLineType,
    ModelPrimitive,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    TriangleListPrimitive,
    Vector3,
)

FRAME_TRANSFORMS = "foxglove.FrameTransforms"
SCENE_UPDATE = "foxglove.SceneUpdate"

#: The fixed frame every pose in the log is given in.
WORLD_FRAME = "world"

LINE_STRIP = LinePrimitiveLineType.LineStrip
LINE_LOOP = LinePrimitiveLineType.LineLoop
LINE_LIST = LinePrimitiveLineType.LineList

#: Message types by schema name (the channels that carry SDK-encoded messages).
TYPES: dict[str, type[FrameTransforms] | type[SceneUpdate]] = {
    FRAME_TRANSFORMS: FrameTransforms,
    SCENE_UPDATE: SceneUpdate,
}

#: A vector given as a sequence of floats or a numpy array.
Vec: TypeAlias = Sequence[float] | np.ndarray
#: A primitive of a ``SceneEntity``.
Primitive: TypeAlias = (
    ArrowPrimitive | CubePrimitive | CylinderPrimitive | LinePrimitive | SpherePrimitive
    | TriangleListPrimitive | TextPrimitive | ModelPrimitive
)  # fmt: skip


def schema(name: str) -> Schema:
    """The SDK's own schema (protobuf FileDescriptorSet) of message type ``name``."""
    return TYPES[name].get_schema()


def timestamp(t_ns: int) -> Timestamp:
    """Foxglove ``Timestamp`` from integer nanoseconds (t >= 0)."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return Timestamp(sec, nsec)


def color(r: float, g: float, b: float, a: float = 1.0) -> Color:
    return Color(r=float(r), g=float(g), b=float(b), a=float(a))


def pose(position: Vec = (0.0, 0.0, 0.0), quat_wxyz: Vec = (1, 0, 0, 0)) -> Pose:
    """Foxglove ``Pose`` from a position (3,) and a quaternion given as w x y z."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    px, py, pz = (float(v) for v in position)
    return Pose(position=Vector3(x=px, y=py, z=pz), orientation=Quaternion(x=x, y=y, z=z, w=w))


def points(pts: np.ndarray) -> list[Point3]:
    """``Point3`` list from an (N, 3) array."""
    return [Point3(x=x, y=y, z=z) for x, y, z in np.asarray(pts, dtype=float).tolist()]


def vector3(v: Vec) -> Vector3:
    x, y, z = (float(c) for c in v)
    return Vector3(x=x, y=y, z=z)


def sphere(position: Vec, diameter: float, rgba: Color) -> SpherePrimitive:
    d = float(diameter)
    return SpherePrimitive(pose=pose(position), size=Vector3(x=d, y=d, z=d), color=rgba)


def cube(
    position: Vec,
    size: Vec,
    rgba: Color,
    quat_wxyz: Vec = (1, 0, 0, 0),
) -> CubePrimitive:
    return CubePrimitive(pose=pose(position, quat_wxyz), size=vector3(size), color=rgba)


def cylinder(
    position: Vec, quat_wxyz: Vec, radius: float, length: float, rgba: Color
) -> CylinderPrimitive:
    """A cylinder along its frame's z axis: ``radius`` and ``length`` (m)."""
    d = 2.0 * float(radius)
    return CylinderPrimitive(
        pose=pose(position, quat_wxyz),
        size=Vector3(x=d, y=d, z=float(length)),
        bottom_scale=1.0,
        top_scale=1.0,
        color=rgba,
    )


def line(
    pts: np.ndarray,
    rgba: Color,
    thickness: float = 0.005,
    kind: LinePrimitiveLineType = LINE_STRIP,
) -> LinePrimitive:
    """``LinePrimitive`` through (N, 3) points, thickness in metres (world scale)."""
    return LinePrimitive(
        type=kind, pose=pose(), thickness=float(thickness), scale_invariant=False,
        points=points(pts), color=rgba,
    )  # fmt: skip


def triangle_list(
    vertices: np.ndarray,
    faces: np.ndarray,
    rgba: Color,
    position: Vec = (0.0, 0.0, 0.0),
    quat_wxyz: Vec = (1, 0, 0, 0),
) -> TriangleListPrimitive:
    """``TriangleListPrimitive`` of a mesh: vertices (V, 3), faces (F, 3) vertex indices."""
    return TriangleListPrimitive(
        pose=pose(position, quat_wxyz),
        points=points(vertices),
        color=rgba,
        indices=np.asarray(faces, dtype=np.int64).reshape(-1).tolist(),
    )


def arrow_to(tip: Vec, vector: Vec, length_m: float, rgba: Color) -> ArrowPrimitive:
    """An ``ArrowPrimitive`` of length ``length_m`` along ``vector`` whose head touches ``tip``.

    Foxglove draws an arrow from its pose's position along the pose's x axis.
    """
    v = np.asarray(vector, dtype=float)
    n = float(np.linalg.norm(v))
    u = v / n
    # shortest rotation taking x = (1, 0, 0) to u: q = (1 + u_x, 0, -u_z, u_y), normalised
    q = np.array([1.0 + u[0], 0.0, -u[2], u[1]])
    if q[0] < 1e-9:  # u = -x: half a turn about z
        q = np.array([0.0, 0.0, 0.0, 1.0])
    q /= np.linalg.norm(q)
    tail = np.asarray(tip, dtype=float) - length_m * u
    head = min(0.3 * length_m, 0.08)
    return ArrowPrimitive(
        pose=pose(tail, q), shaft_length=length_m - head, shaft_diameter=0.02,
        head_length=head, head_diameter=0.05, color=rgba,
    )  # fmt: skip


_KINDS = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")


def scene_entity(
    entity_id: str,
    t_ns: int,
    *,
    frame_id: str = WORLD_FRAME,
    frame_locked: bool = False,
    **primitives: Sequence[Primitive],
) -> SceneEntity:
    """A ``SceneEntity`` with the given primitive lists (arrows=, cubes=, spheres=, lines=, ...);
    its lifetime is zero: it stays until replaced."""
    unknown = set(primitives) - set(_KINDS)
    if unknown:
        raise ValueError(
            f"scene_entity: unknown primitive kinds {sorted(unknown)}; allowed {_KINDS}"
        )
    lists: Mapping[str, Any] = primitives  # each kind's element type: checked by the SDK
    return SceneEntity(
        timestamp=timestamp(t_ns), frame_id=frame_id, id=entity_id, lifetime=Duration(0, 0),
        frame_locked=bool(frame_locked), **lists,
    )  # fmt: skip


def frame_transforms(
    child_frames: Sequence[str],
    t_ns: int,
    xpos: np.ndarray,
    xquat_wxyz: np.ndarray,
    parent: str = WORLD_FRAME,
) -> FrameTransforms:
    """One ``FrameTransform`` per child frame: positions (nb, 3), quaternions (nb, 4) w x y z."""
    stamp = timestamp(t_ns)
    rows = zip(child_frames, np.asarray(xpos).tolist(), np.asarray(xquat_wxyz).tolist(),
               strict=True)  # fmt: skip
    return FrameTransforms(
        transforms=[
            FrameTransform(
                timestamp=stamp,
                parent_frame_id=parent,
                child_frame_id=name,
                translation=Vector3(x=p[0], y=p[1], z=p[2]),
                rotation=Quaternion(x=q[1], y=q[2], z=q[3], w=q[0]),
            )  # fmt: skip
            for name, p, q in rows
        ]
    )


class Markers:
    """``SceneUpdate`` of one entity: spheres at given positions, and an optional arrow.

    ``styles``: (name, rgba, diameter) of each sphere; ``__call__(t_ns, positions, arrow)``
    takes a (len(styles), 3) array, leaves out the spheres whose position is not finite, and
    adds ``arrow`` (an ``ArrowPrimitive`` or None).
    """

    def __init__(self, entity_id: str, styles: Sequence[tuple[str, Color, float]]) -> None:
        self.entity_id = entity_id
        self.styles = list(styles)
        self._sizes = [Vector3(x=d, y=d, z=d) for _name, _rgba, d in styles]
        self._identity = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)

    def __call__(
        self, t_ns: int, positions: np.ndarray, arrow: ArrowPrimitive | None = None
    ) -> SceneUpdate:
        ok = np.all(np.isfinite(positions), axis=1)
        spheres = [
            SpherePrimitive(
                pose=Pose(position=Vector3(x=p[0], y=p[1], z=p[2]), orientation=self._identity),
                size=size,
                color=rgba,
            )  # fmt: skip
            for p, good, size, (_n, rgba, _d) in zip(
                positions.tolist(), ok, self._sizes, self.styles, strict=True
            )
            if good
        ]
        entity = scene_entity(
            self.entity_id, t_ns, spheres=spheres, arrows=[arrow] if arrow is not None else []
        )
        return SceneUpdate(entities=[entity])

"""Foxglove well-known message schemas (JSON-schema encoding) and message builders.

Foxglove recognises a channel by its schema NAME (``foxglove.FrameTransforms``,
``foxglove.SceneUpdate``) and reads JSON messages by field name, so the field layouts here
follow Foxglove's published JSON schemas (foxglove-sdk ``schemas/jsonschema``): times are
``{"sec", "nsec"}``, quaternions ``{"x", "y", "z", "w"}`` (note: x y z w order, while the rest
of heeltoe uses w x y z), colours ``{"r", "g", "b", "a"}`` in [0, 1]. The schemas are written
out here (not copied) from builders of the shared pieces, and cover every field Foxglove
requires. Message builders return plain dicts ready for ``json.dumps``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

FRAME_TRANSFORMS = "foxglove.FrameTransforms"
SCENE_UPDATE = "foxglove.SceneUpdate"

#: The fixed frame every pose in the log is given in.
WORLD_FRAME = "world"

# LinePrimitive.type values (foxglove.LineType).
LINE_STRIP = 0
LINE_LOOP = 1
LINE_LIST = 2


# --------------------------------------------------------------------------- schema pieces
def _obj(title: str | None, props: dict[str, Any], description: str = "") -> dict[str, Any]:
    schema: dict[str, Any] = {"type": "object", "properties": props, "required": list(props)}
    if title:
        schema["title"] = title
    if description:
        schema["description"] = description
    return schema


def _num(description: str = "") -> dict[str, Any]:
    return {"type": "number", "description": description} if description else {"type": "number"}


def _time_schema(description: str) -> dict[str, Any]:
    return {
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
        },
        "description": description,
    }


def _duration_schema(description: str) -> dict[str, Any]:
    return {
        "type": "object",
        "title": "duration",
        "properties": {
            "sec": {"type": "integer"},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
        },
        "description": description,
    }


def _vector3(description: str) -> dict[str, Any]:
    return _obj("foxglove.Vector3", {k: _num() for k in "xyz"}, description)


def _point3() -> dict[str, Any]:
    return _obj("foxglove.Point3", {k: _num() for k in "xyz"}, "A point in 3D space")


def _quaternion(description: str) -> dict[str, Any]:
    return _obj("foxglove.Quaternion", {k: _num() for k in "xyzw"}, description)


def _pose(description: str) -> dict[str, Any]:
    return _obj(
        "foxglove.Pose",
        {"position": _vector3("Position"), "orientation": _quaternion("Orientation")},
        description,
    )


def _color(description: str = "RGBA colour, each in [0, 1]") -> dict[str, Any]:
    return _obj("foxglove.Color", {k: _num() for k in "rgba"}, description)


def _array(items: dict[str, Any], description: str) -> dict[str, Any]:
    return {"type": "array", "items": items, "description": description}


def _enum(title: str, values: Sequence[tuple[str, int]], description: str) -> dict[str, Any]:
    return {
        "title": title,
        "description": description,
        "oneOf": [{"title": name, "const": value} for name, value in values],
    }


def _primitive(title: str, props: dict[str, Any], optional: Sequence[str] = ()) -> dict:
    schema = _obj(title, props)
    schema["required"] = [k for k in props if k not in optional]
    return schema


def _scene_entity_schema() -> dict[str, Any]:
    pose = _pose("Pose of the primitive in the entity's frame")
    indices = _array({"type": "integer", "minimum": 0}, "Indices into points and colors")
    arrow = _primitive(
        "foxglove.ArrowPrimitive",
        {
            "pose": pose,
            "shaft_length": _num(),
            "shaft_diameter": _num(),
            "head_length": _num(),
            "head_diameter": _num(),
            "color": _color(),
        },
    )
    cube = _primitive(
        "foxglove.CubePrimitive", {"pose": pose, "size": _vector3("Size"), "color": _color()}
    )
    sphere = _primitive(
        "foxglove.SpherePrimitive",
        {"pose": pose, "size": _vector3("Diameter along each axis"), "color": _color()},
    )
    cylinder = _primitive(
        "foxglove.CylinderPrimitive",
        {
            "pose": pose,
            "size": _vector3("Size of the bounding box"),
            "bottom_scale": _num(),
            "top_scale": _num(),
            "color": _color(),
        },
    )
    line = _primitive(
        "foxglove.LinePrimitive",
        {
            "type": _enum(
                "foxglove.LineType",
                [("LINE_STRIP", LINE_STRIP), ("LINE_LOOP", LINE_LOOP), ("LINE_LIST", LINE_LIST)],
                "Drawing primitive to use for lines",
            ),
            "pose": pose,
            "thickness": _num(),
            "scale_invariant": {"type": "boolean"},
            "points": _array(_point3(), "Points along the line"),
            "color": _color(),
            "colors": _array(_color(), "Per-point colours (empty: use color)"),
            "indices": indices,
        },
    )
    triangles = _primitive(
        "foxglove.TriangleListPrimitive",
        {
            "pose": pose,
            "points": _array(_point3(), "Vertices, taken three by three"),
            "color": _color(),
            "colors": _array(_color(), "Per-vertex colours (empty: use color)"),
            "indices": indices,
        },
    )
    text = _primitive(
        "foxglove.TextPrimitive",
        {
            "pose": pose,
            "billboard": {"type": "boolean"},
            "font_size": _num(),
            "scale_invariant": {"type": "boolean"},
            "color": _color(),
            "text": {"type": "string"},
        },
    )
    model = _primitive(
        "foxglove.ModelPrimitive",
        {
            "pose": pose,
            "scale": _vector3("Scale factor"),
            "color": _color(),
            "override_color": {"type": "boolean"},
            "url": {"type": "string"},
            "media_type": {"type": "string"},
            "data": {"type": "string", "contentEncoding": "base64"},
        },
    )
    key_value = _obj(
        "foxglove.KeyValuePair", {"key": {"type": "string"}, "value": {"type": "string"}}
    )
    return _obj(
        "foxglove.SceneEntity",
        {
            "timestamp": _time_schema("Timestamp of the entity"),
            "frame_id": {"type": "string"},
            "id": {"type": "string"},
            "lifetime": _duration_schema("Lifetime; zero means until replaced"),
            "frame_locked": {"type": "boolean"},
            "metadata": _array(key_value, "Additional metadata"),
            "arrows": _array(arrow, "Arrow primitives"),
            "cubes": _array(cube, "Cube primitives"),
            "spheres": _array(sphere, "Sphere primitives"),
            "cylinders": _array(cylinder, "Cylinder primitives"),
            "lines": _array(line, "Line primitives"),
            "triangles": _array(triangles, "Triangle list primitives"),
            "texts": _array(text, "Text primitives"),
            "models": _array(model, "Model primitives"),
        },
        "A visual element in a 3D scene",
    )


def frame_transforms_schema() -> dict[str, Any]:
    """JSON schema of ``foxglove.FrameTransforms``."""
    transform = _obj(
        "foxglove.FrameTransform",
        {
            "timestamp": _time_schema("Timestamp of transform"),
            "parent_frame_id": {"type": "string"},
            "child_frame_id": {"type": "string"},
            "translation": _vector3("Position of the child frame's origin in the parent frame"),
            "rotation": _quaternion("Orientation of the child frame in the parent frame"),
        },
        "A transform between two reference frames in 3D space",
    )
    schema = _obj(FRAME_TRANSFORMS, {"transforms": _array(transform, "Array of transforms")})
    schema["description"] = "An array of FrameTransform messages"
    return schema


def scene_update_schema() -> dict[str, Any]:
    """JSON schema of ``foxglove.SceneUpdate``."""
    deletion = _obj(
        "foxglove.SceneEntityDeletion",
        {
            "timestamp": _time_schema("Only matching entities earlier than this are deleted"),
            "type": _enum(
                "foxglove.SceneEntityDeletionType",
                [("MATCHING_ID", 0), ("ALL", 1)],
                "Type of deletion action to perform",
            ),
            "id": {"type": "string"},
        },
    )
    schema = _obj(
        SCENE_UPDATE,
        {
            "deletions": _array(deletion, "Scene entities to delete"),
            "entities": _array(_scene_entity_schema(), "Scene entities to add or replace"),
        },
    )
    schema["description"] = "An update to the entities displayed in a 3D scene"
    return schema


# --------------------------------------------------------------------------- message builders
def time_msg(t_ns: int) -> dict[str, int]:
    """Foxglove ``time`` from integer nanoseconds."""
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def color(r: float, g: float, b: float, a: float = 1.0) -> dict[str, float]:
    return {"r": float(r), "g": float(g), "b": float(b), "a": float(a)}


def pose_msg(
    position: Sequence[float] = (0.0, 0.0, 0.0), quat_wxyz: Sequence[float] = (1, 0, 0, 0)
):
    """Foxglove ``Pose`` from a position (3,) and a quaternion given as w x y z."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    px, py, pz = (float(v) for v in position)
    return {
        "position": {"x": px, "y": py, "z": pz},
        "orientation": {"x": x, "y": y, "z": z, "w": w},
    }


def points_msg(points: np.ndarray) -> list[dict[str, float]]:
    """List of ``Point3`` from an (N, 3) array, rounded to the micrometre (shorter JSON)."""
    pts = np.round(np.asarray(points, dtype=float), 6).tolist()
    return [{"x": x, "y": y, "z": z} for x, y, z in pts]


def sphere(position: Sequence[float], diameter: float, rgba: dict[str, float]) -> dict[str, Any]:
    d = float(diameter)
    return {"pose": pose_msg(position), "size": {"x": d, "y": d, "z": d}, "color": rgba}


def cube(
    position: Sequence[float],
    size: Sequence[float],
    rgba: dict[str, float],
    quat_wxyz: Sequence[float] = (1, 0, 0, 0),
) -> dict[str, Any]:
    sx, sy, sz = (float(v) for v in size)
    return {
        "pose": pose_msg(position, quat_wxyz),
        "size": {"x": sx, "y": sy, "z": sz},
        "color": rgba,
    }


def line(
    points: np.ndarray, rgba: dict[str, float], thickness: float = 0.005, kind: int = LINE_STRIP
) -> dict[str, Any]:
    """``LinePrimitive`` through (N, 3) points, thickness in metres (world scale)."""
    return {
        "type": int(kind),
        "pose": pose_msg(),
        "thickness": float(thickness),
        "scale_invariant": False,
        "points": points_msg(points),
        "color": rgba,
        "colors": [],
        "indices": [],
    }


def triangle_list(
    vertices: np.ndarray,
    faces: np.ndarray,
    rgba: dict[str, float],
    position: Sequence[float] = (0.0, 0.0, 0.0),
    quat_wxyz: Sequence[float] = (1, 0, 0, 0),
) -> dict[str, Any]:
    """``TriangleListPrimitive`` of a mesh: vertices (V, 3), faces (F, 3) vertex indices."""
    return {
        "pose": pose_msg(position, quat_wxyz),
        "points": points_msg(vertices),
        "color": rgba,
        "colors": [],
        "indices": np.asarray(faces, dtype=np.int64).reshape(-1).tolist(),
    }


def scene_entity(
    entity_id: str,
    t_ns: int,
    *,
    frame_id: str = WORLD_FRAME,
    frame_locked: bool = False,
    **primitives: list[dict[str, Any]],
) -> dict[str, Any]:
    """A ``SceneEntity`` with the given primitive lists (arrows=, cubes=, spheres=, lines=, ...)."""
    kinds = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")
    unknown = set(primitives) - set(kinds)
    if unknown:
        raise ValueError(
            f"scene_entity: unknown primitive kinds {sorted(unknown)}; allowed {kinds}"
        )
    entity: dict[str, Any] = {
        "timestamp": time_msg(t_ns),
        "frame_id": frame_id,
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": bool(frame_locked),
        "metadata": [],
    }
    for kind in kinds:
        entity[kind] = list(primitives.get(kind, []))
    return entity


def scene_update(entities: list[dict[str, Any]]) -> dict[str, Any]:
    return {"deletions": [], "entities": entities}


class SphereMarkers:
    """Fast JSON of a SceneUpdate with one entity of spheres at given positions.

    ``styles``: (name, rgba, diameter) of each sphere; ``__call__(t_ns, positions)`` takes a
    (len(styles), 3) array and leaves out the spheres whose position is not finite.
    """

    def __init__(self, entity_id: str, styles: Sequence[tuple[str, dict[str, float], float]]):
        import json

        marker = "@SPHERES@"
        ent = scene_entity(entity_id, 0, spheres=[])
        ent["timestamp"] = {"sec": "@SEC@", "nsec": "@NSEC@"}
        text = json.dumps(scene_update([ent]), separators=(",", ":"))
        text = text.replace('"spheres":[]', '"spheres":[' + marker + "]")
        text = text.replace('"@SEC@"', "%d").replace('"@NSEC@"', "%d")
        self.head, self.tail = text.split(marker)
        self.spheres = []
        for _name, rgba, diameter in styles:
            sph = sphere((0.0, 0.0, 0.0), diameter, rgba)
            sph["pose"]["position"] = {"x": "@N@", "y": "@N@", "z": "@N@"}
            self.spheres.append(json.dumps(sph, separators=(",", ":")).replace('"@N@"', "%de-9"))

    def __call__(self, t_ns: int, positions: np.ndarray) -> str:
        ok = np.all(np.abs(positions) < 1e9, axis=1)  # False for NaN
        nano = np.rint(np.where(ok[:, None], positions, 0.0) * 1e9).astype(np.int64).tolist()
        body = ",".join(
            tmpl % tuple(p) for tmpl, p, k in zip(self.spheres, nano, ok, strict=True) if k
        )
        return self.head % divmod(int(t_ns), 1_000_000_000) + body + self.tail


def frame_transform_template(
    child_frames: Sequence[str], parent: str = WORLD_FRAME, number: str = "%.9g"
) -> str:
    """A ``%``-format template of a FrameTransforms message with one transform per child frame.

    Fill it with, per frame: sec (int), nsec (int), x, y, z, qx, qy, qz, qw, each written with
    the ``number`` conversion (e.g. ``"%.9g"`` for floats, ``"%de-9"`` for integer nano-units).
    """
    n = number
    one = (
        '{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"' + parent + '",'
        f'"child_frame_id":"{{name}}","translation":{{"x":{n},"y":{n},"z":{n}}},'
        f'"rotation":{{"x":{n},"y":{n},"z":{n},"w":{n}}}}}'
    )
    for name in child_frames:
        if '"' in name or "\\" in name or "%" in name:
            raise ValueError(f"frame name {name!r} contains a character not allowed in a frame id")
    parts = [one.replace("{name}", name) for name in child_frames]
    return '{"transforms":[' + ",".join(parts) + "]}"

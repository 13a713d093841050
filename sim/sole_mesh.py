"""Convex meshes of a curved sole, generated from the planner's sole profile.

The profile (the sole curve ``[x, z]`` in the sole frame from heel tip to toe tip: heel arc,
flat section, toe arc, Appendix of the paper; ``sole.contact_point(d)`` at d uniform in arc
length on each arc, like ``sole.outline``) is extruded over the sole's width (y in
``[-width/2, width/2]``) and closed by vertical heel and toe faces up to a flat top at
``z = thickness`` (the ankle side). The result is a convex prism, so MuJoCo's convex hull of
it is the mesh itself and every bottom vertex lies on the profile (:func:`make_sole_mesh`,
rendered). For contact the same solid is cut at the ends of the flat section into a box and
two arc meshes (:func:`make_sole_parts`, why: :class:`SoleParts`).

Vertices and faces are in the SOLE FRAME (origin on the sole at the middle of the flat section,
x forward, z up), the frame of the MuJoCo site ``<side>_sole_frame``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.sole import SoleProfile

#: Points per arc of the sole profile: about 1.5 mm apart on Talos's ~0.07 m arcs.
DEFAULT_N_PER_ARC = 48


@dataclass(frozen=True)
class SoleMesh:
    """A sole mesh.

    Attributes:
        vertices: (V, 3) in the sole frame; the first ``2 * len(profile)`` are the bottom
            curve at y = -width/2 then y = +width/2, the last 4 the top corners.
        faces: (F, 3) vertex indices, counter-clockwise seen from outside.
        profile: (M, 2) the bottom curve ``[x, z]`` (heel tip to toe tip) that was extruded.
        profile_d: (M,) contact coordinate d of each profile point (``sole.contact_point(d)``).
    """

    vertices: np.ndarray
    faces: np.ndarray
    profile: np.ndarray
    profile_d: np.ndarray

    def write_obj(self, path: str | Path) -> Path:
        """Write the mesh as a Wavefront OBJ file (MuJoCo reads it) and return the path."""
        path = Path(path)
        lines = [f"# heeltoe sole mesh: {len(self.vertices)} vertices, {len(self.faces)} faces"]
        lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in self.vertices]
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in self.faces]
        path.write_text("\n".join(lines) + "\n")
        return path


def profile_points(
    sole: SoleProfile, n_per_arc: int = DEFAULT_N_PER_ARC
) -> tuple[np.ndarray, np.ndarray]:
    """The sole curve sampled for the mesh, without repeated points.

    Returns:
        ``(d (M,), points (M, 2))``: the contact coordinates (heel tip ... toe tip, uniform in
        arc length on each arc) and ``sole.contact_point(d)``.
    """
    if n_per_arc < 2:
        raise ValueError(f"n_per_arc must be >= 2, got {n_per_arc}")
    heel = np.linspace(sole.d_min, -sole.l_heel, n_per_arc)
    toe = np.linspace(sole.l_toe, sole.d_max, n_per_arc)
    d = np.concatenate([heel, toe])
    d = d[np.concatenate([[True], np.diff(d) > 1e-12])]  # l_heel = l_toe = 0 repeats 0
    return d, sole.contact_point(d)


def extrude_profile(
    profile: np.ndarray, width: float, thickness: float
) -> tuple[np.ndarray, np.ndarray]:
    """Extrude a convex x-z curve over ``width`` and close it with a flat top.

    Args:
        profile: (M, 2) bottom curve ``[x, z]``, x increasing, convex (curving up).
        width: extent along y, centred on y = 0 (m).
        thickness: height of the flat top (m), above every profile point.

    Returns:
        ``(vertices (2M + 4, 3), faces (F, 3))``: the bottom curve at y = -width/2, then at
        y = +width/2, then the top corners (heel -y, toe -y, toe +y, heel +y); faces
        counter-clockwise seen from outside. The two ends are vertical faces.
    """
    m = len(profile)
    hw = 0.5 * width
    x, z = profile[:, 0], profile[:, 1]
    x0, x1 = float(x[0]), float(x[-1])
    verts = np.vstack(
        [
            np.column_stack([x, np.full(m, -hw), z]),
            np.column_stack([x, np.full(m, hw), z]),
            [[x0, -hw, thickness], [x1, -hw, thickness], [x1, hw, thickness], [x0, hw, thickness]],
        ]
    )
    t_rh, t_rt, t_lt, t_lh = 2 * m, 2 * m + 1, 2 * m + 2, 2 * m + 3
    ring_r = list(range(m)) + [t_rt, t_rh]  # the y = -w/2 polygon, bottom heel->toe then top
    ring_l = list(range(m, 2 * m)) + [t_lt, t_lh]
    faces: list[tuple[int, int, int]] = []
    for a, b in zip(ring_r[1:-1], ring_r[2:], strict=True):  # fans over the two end polygons
        faces.append((ring_r[0], a, b))
    for a, b in zip(ring_l[1:-1], ring_l[2:], strict=True):
        faces.append((ring_l[0], b, a))
    n_ring = len(ring_r)
    for i in range(n_ring):  # quads joining the two polygons all the way round
        a, b = ring_r[i], ring_r[(i + 1) % n_ring]
        c, e = ring_l[(i + 1) % n_ring], ring_l[i]
        faces += [(a, e, c), (a, c, b)]
    return verts, _orient_outwards(verts, np.array(faces, dtype=np.int64))


def _check_thickness(prof: np.ndarray, thickness: float) -> None:
    top_needed = float(prof[:, 1].max())
    if not thickness > top_needed:
        raise ValueError(
            f"sole mesh thickness {thickness} m must exceed the tip height {top_needed:.4f} m"
        )


def make_sole_mesh(
    sole: SoleProfile, thickness: float, n_per_arc: int = DEFAULT_N_PER_ARC
) -> SoleMesh:
    """Extrude ``sole``'s whole profile over its width into a convex mesh of height ``thickness``.

    Args:
        sole: the planner's sole profile (the same object the planner uses).
        thickness: height of the flat top above the sole surface (m); must exceed the tips'
            height so the heel and toe faces point outwards.
        n_per_arc: profile points per arc.
    """
    d, prof = profile_points(sole, n_per_arc)
    _check_thickness(prof, thickness)
    verts, faces = extrude_profile(prof, sole.width, thickness)
    return SoleMesh(vertices=verts, faces=faces, profile=prof, profile_d=d)


@dataclass(frozen=True)
class SoleParts:
    """The sole split at the ends of its flat section into three convex collision pieces.

    MuJoCo's plane-mesh collision returns at most a few contacts, around the deepest vertex
    and its mesh neighbours; on a flat-footed stance with one convex mesh they cluster at one
    end of the flat section (nearly coplanar clothoid vertices make it worse) and the foot
    rocks. So the collision geometry is the same solid cut by the planes x = -l_heel and
    x = l_toe: the flat section as a box (plane-box gives all four corners) and each arc as a
    convex mesh. Their union is the solid of :func:`make_sole_mesh`.

    Attributes:
        heel, toe: the arc pieces (profile points of that arc, flat-section end included).
        flat_center: (3,) box centre in the sole frame; None when the flat section is empty.
        flat_half_size: (3,) box half sizes.
    """

    heel: SoleMesh
    toe: SoleMesh
    flat_center: np.ndarray | None
    flat_half_size: np.ndarray | None


def make_sole_parts(
    sole: SoleProfile, thickness: float, n_per_arc: int = DEFAULT_N_PER_ARC
) -> SoleParts:
    """The three convex collision pieces of ``sole`` (see :class:`SoleParts`)."""
    d, prof = profile_points(sole, n_per_arc)
    _check_thickness(prof, thickness)
    heel_sel = d <= -sole.l_heel
    toe_sel = d >= sole.l_toe
    parts = []
    for sel in (heel_sel, toe_sel):
        v, f = extrude_profile(prof[sel], sole.width, thickness)
        parts.append(SoleMesh(vertices=v, faces=f, profile=prof[sel], profile_d=d[sel]))
    flat_len = sole.l_heel + sole.l_toe
    centre: np.ndarray | None = None
    half: np.ndarray | None = None
    if flat_len > 1e-9:
        centre = np.array([0.5 * (sole.l_toe - sole.l_heel), 0.0, 0.5 * thickness])
        half = np.array([0.5 * flat_len, 0.5 * sole.width, 0.5 * thickness])
    return SoleParts(heel=parts[0], toe=parts[1], flat_center=centre, flat_half_size=half)


def _orient_outwards(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Flip faces whose normal points towards the centroid (the mesh is convex)."""
    centre = verts.mean(axis=0)
    p0, p1, p2 = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    n = np.cross(p1 - p0, p2 - p0)
    inward = np.einsum("ij,ij->i", n, (p0 + p1 + p2) / 3.0 - centre) < 0.0
    out = faces.copy()
    out[inward] = out[inward][:, [0, 2, 1]]
    return out

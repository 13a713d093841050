"""Sole meshes from the planner's profile: vertices on the curve, convex, and rolling on them
reproduces the planner's phi(d) (geometry of the vertices, and MuJoCo's contacts)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial import ConvexHull

import models
from planner.sole import make_sole
from sim.sole_mesh import make_sole_mesh, make_sole_parts

ROBOT = models.get_robot("talos")
KINDS = ("circular", "clothoid")


def _sole(kind):
    return ROBOT.default_sole(kind)


def _independent_arc(sole, side, s):
    """Arc points [dx, z] from the flat end at arc length s, by integrating the curvature.

    The curve leaves the flat section horizontally; its tangent angle grows as
    int kappa ds (kappa = 1/r, or kappa' s for the clothoid).
    """
    if sole.kind == "circular":
        k = (lambda u: 1.0 / sole.r_toe) if side == "toe" else (lambda u: 1.0 / sole.r_heel)
    else:
        kk = sole.kappa_toe if side == "toe" else sole.kappa_heel
        k = lambda u: kk * u  # noqa: E731

    def rhs(u, y):
        return [np.cos(y[2]), np.sin(y[2]), k(u)]

    order = np.argsort(s)
    sol = solve_ivp(
        rhs, (0.0, float(s.max())), [0.0, 0.0, 0.0], t_eval=s[order], rtol=1e-11, atol=1e-13
    )
    out = np.empty((3, len(s)))
    out[:, order] = sol.y
    return out[0], out[1], out[2]


@pytest.mark.parametrize("kind", KINDS)
def test_vertices_lie_on_the_profile(kind):
    sole = _sole(kind)
    mesh = make_sole_mesh(sole, ROBOT.sole_thickness_m)
    m = len(mesh.profile)
    bottom = mesh.vertices[: 2 * m]
    np.testing.assert_allclose(bottom[:m, 1], -sole.width / 2)
    np.testing.assert_allclose(bottom[m:, 1], sole.width / 2)
    np.testing.assert_allclose(bottom[:m, [0, 2]], bottom[m:, [0, 2]])
    x, z = bottom[:m, 0], bottom[:m, 2]
    d = mesh.profile_d
    flat = (d >= -sole.l_heel) & (d <= sole.l_toe)
    np.testing.assert_allclose(z[flat], 0.0, atol=1e-15)
    np.testing.assert_allclose(x[flat], d[flat], atol=1e-15)
    toe = d > sole.l_toe
    dx, zz, _ = _independent_arc(sole, "toe", d[toe] - sole.l_toe)
    np.testing.assert_allclose(x[toe], sole.l_toe + dx, atol=1e-9)
    np.testing.assert_allclose(z[toe], zz, atol=1e-9)
    heel = d < -sole.l_heel
    dx, zz, _ = _independent_arc(sole, "heel", -sole.l_heel - d[heel])
    np.testing.assert_allclose(x[heel], -sole.l_heel - dx, atol=1e-9)
    np.testing.assert_allclose(z[heel], zz, atol=1e-9)
    # tips at the profile's extent, flat top at the stated thickness
    assert x[0] == pytest.approx(sole.contact_point(sole.d_min)[0])
    assert x[-1] == pytest.approx(sole.contact_point(sole.d_max)[0])
    np.testing.assert_allclose(mesh.vertices[2 * m :, 2], ROBOT.sole_thickness_m)


@pytest.mark.parametrize("kind", KINDS)
def test_mesh_is_convex_closed_and_outward(kind):
    sole = _sole(kind)
    mesh = make_sole_mesh(sole, ROBOT.sole_thickness_m)
    hull = ConvexHull(mesh.vertices)
    # every vertex is a hull vertex (nothing inside, nothing concave)
    assert len(hull.vertices) == len(mesh.vertices)
    # volume by the divergence theorem over our faces = hull volume = section area x width
    v = mesh.vertices
    p0, p1, p2 = v[mesh.faces[:, 0]], v[mesh.faces[:, 1]], v[mesh.faces[:, 2]]
    vol = np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum() / 6.0
    poly = np.vstack(
        [
            mesh.profile,
            [[mesh.profile[-1, 0], ROBOT.sole_thickness_m]],
            [[mesh.profile[0, 0], ROBOT.sole_thickness_m]],
        ]
    )
    area = 0.5 * abs(
        np.dot(poly[:, 0], np.roll(poly[:, 1], -1)) - np.dot(poly[:, 1], np.roll(poly[:, 0], -1))
    )
    assert vol == pytest.approx(hull.volume, rel=1e-9)
    assert vol == pytest.approx(area * sole.width, rel=1e-9)
    # every edge is shared by exactly two faces (closed surface)
    edges = np.sort(
        np.vstack([mesh.faces[:, [0, 1]], mesh.faces[:, [1, 2]], mesh.faces[:, [2, 0]]]), axis=1
    )
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)


def _ry(phi):
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


@pytest.mark.parametrize("kind", KINDS)
def test_rolling_on_the_mesh_reproduces_phi(kind):
    """Pitch the mesh by phi(d): its lowest point is the vertex at d; placed by p''(d) it sits at
    x = d on the ground."""
    sole = _sole(kind)
    mesh = make_sole_mesh(sole, ROBOT.sole_thickness_m)
    m = len(mesh.profile)
    bottom = mesh.vertices[:m]
    curved = (mesh.profile_d < -sole.l_heel) | (mesh.profile_d > sole.l_toe)
    for i in np.flatnonzero(curved):
        d = mesh.profile_d[i]
        R = _ry(sole.phi(d))
        off = sole.foot_offset(d)
        world = mesh.vertices @ R.T + np.array([off[0], 0.0, off[1]])
        zmin = world[:, 2].min()
        assert zmin == pytest.approx(0.0, abs=1e-12)
        low = np.flatnonzero(world[:m, 2] < zmin + 1e-12)
        assert i in low
        assert world[i, 0] == pytest.approx(d, abs=1e-12)
        # and the rotation is the tangent: neighbours are higher
        for j in (i - 1, i + 1):
            if 0 <= j < m:
                assert world[j, 2] >= -1e-12
    # between vertices: the lowest point is within one vertex spacing of d
    spacing = np.max(
        np.linalg.norm(np.diff(bottom[:, [0, 2]], axis=0), axis=1)[np.diff(mesh.profile_d) < 0.02]
    )
    for d in np.linspace(sole.d_min, sole.d_max, 101):
        R = _ry(sole.phi(d))
        off = sole.foot_offset(d)
        world = mesh.vertices @ R.T + np.array([off[0], 0.0, off[1]])
        if sole.l_toe >= d >= -sole.l_heel:
            continue
        k = np.argmin(world[:m, 2])
        assert abs(world[k, 0] - d) <= spacing
        assert abs(world[k, 2]) < 1e-4


def _rolling_model(sole):
    spec = mujoco.MjSpec()
    spec.option.timestep = 1e-3
    floor = spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1])
    floor.name = "floor"
    body = spec.worldbody.add_body(name="foot")
    body.add_freejoint()
    parts = make_sole_parts(sole, ROBOT.sole_thickness_m)
    for name, mesh in (("heel", parts.heel), ("toe", parts.toe)):
        me = spec.add_mesh(name=name)
        me.uservert = mesh.vertices.ravel().tolist()
        me.userface = mesh.faces.ravel().tolist()
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name)
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=parts.flat_half_size, pos=parts.flat_center)
    return spec.compile()


@pytest.mark.parametrize("kind", KINDS)
def test_mujoco_contacts_follow_phi(kind):
    """MuJoCo's contacts with the sole pieces, foot posed at (p''(d), phi(d)) and pressed 0.1 mm
    into the floor, lie at x = d."""
    sole = _sole(kind)
    model = _rolling_model(sole)
    data = mujoco.MjData(model)
    mesh = make_sole_mesh(sole, ROBOT.sole_thickness_m)
    spacing = np.max(
        np.linalg.norm(np.diff(mesh.profile, axis=0), axis=1)[np.diff(mesh.profile_d) < 0.02]
    )
    ds = np.concatenate(
        [
            np.linspace(sole.d_min + 0.002, -sole.l_heel - 0.02, 5),
            np.linspace(sole.l_toe + 0.02, sole.d_max - 0.002, 5),
        ]
    )
    for d in ds:
        phi = float(sole.phi(d))
        off = sole.foot_offset(d)
        data.qpos[:3] = [off[0], 0.0, off[1] - 1e-4]
        data.qpos[3:7] = [np.cos(phi / 2), 0.0, np.sin(phi / 2), 0.0]  # R_y(phi)
        mujoco.mj_forward(model, data)
        assert data.ncon >= 2
        xs = np.array([data.contact[i].pos[0] for i in range(data.ncon)])
        ys = np.array([data.contact[i].pos[1] for i in range(data.ncon)])
        assert np.all(np.abs(xs - d) <= 1.5 * spacing), (d, xs)  # measured: <= 1.9 mm
        assert ys.min() < -0.9 * sole.width / 2 and ys.max() > 0.9 * sole.width / 2  # line contact


@pytest.mark.parametrize("kind", KINDS)
def test_parts_union_is_the_sole(kind):
    sole = _sole(kind)
    full = make_sole_mesh(sole, ROBOT.sole_thickness_m)
    parts = make_sole_parts(sole, ROBOT.sole_thickness_m)
    vol = ConvexHull(parts.heel.vertices).volume + ConvexHull(parts.toe.vertices).volume
    vol += np.prod(2 * parts.flat_half_size)
    assert vol == pytest.approx(ConvexHull(full.vertices).volume, rel=1e-9)
    assert parts.heel.vertices[:, 0].max() == pytest.approx(-sole.l_heel)
    assert parts.toe.vertices[:, 0].min() == pytest.approx(sole.l_toe)
    assert parts.flat_center[0] - parts.flat_half_size[0] == pytest.approx(-sole.l_heel)


def test_thickness_must_cover_the_tips():
    sole = make_sole("circular", l_heel=0.05, l_toe=0.05, width=0.1, r_heel=0.1, r_toe=0.1)
    with pytest.raises(ValueError, match="thickness"):
        make_sole_mesh(sole, 0.01)

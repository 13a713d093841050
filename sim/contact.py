"""Measured per-foot contact quantities, as a real robot would compute them.

For each foot: the ground reaction force (3,) in the world frame, the ZMP (centre of pressure
on the ground plane z = ``ground_z``) (3,) in the world, the weight ratio (this foot's vertical
force over both feet's) and whether the foot is in contact (vertical force above
``min_force_n``). Two independent sources:

- :meth:`ContactMeasure.from_contacts`: MuJoCo's contact forces between the floor and each
  sole geom (``efc_force`` decoded for all contacts at once, as ``mj_contactForce`` does);
  the wrench of all contact points is reduced to a centre of pressure on the ground plane.
  :meth:`ContactMeasure.from_body_wrenches` gives the same from the sole bodies' ``cfrc_ext``
  (the sum of those contact forces, computed by MuJoCo), for the 1 kHz loop.
- :meth:`ContactMeasure.from_ft`: the 6-axis force/torque sensor at each ankle (MuJoCo
  ``force``/``torque`` sensors at site ``<side>_ankle_ft``). The reading is the wrench that the
  ankle link's parent exerts on the ankle link's subtree, in the site frame, torque about the
  site (``f_parent_on_foot = R_site f_s``; the sign is checked in ``tests/test_contact.py``
  against the contact forces). The ground wrench follows from the Newton-Euler equations of
  the rigid foot below the sensor (ankle link and welded children: 1.60 kg on Talos, 0.61 kg
  on G1; mass, CoM and inertia from the model): ``f_ground = m a_c - m g - f_parent`` and
  ``tau_ground(c) = I_c alpha + w x I_c w - tau_parent(c)``, the foot's acceleration and
  velocity from MuJoCo (what the robot's kinematics would give). ``inertia=False`` keeps
  only the weight (static compensation); at a 2 Hz foot rocking that is off by ~10 mm in ZMP,
  the full compensation agrees with the contact forces to 1e-13 m.

When a foot carries less than ``min_force_n`` its ZMP is NaN and ``in_contact`` is False.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

from models.description import RobotDescription
from planner.errors import HeeltoeError
from sim.mjmodel import FLOOR, SOLE_PARTS, sole_part_geom_name

#: Vertical force below which a foot counts as not in contact (N).
MIN_CONTACT_FORCE_N = 5.0


@dataclass(frozen=True)
class FootContact:
    """Measured contact of one foot.

    Attributes:
        force: (3,) ground reaction force on the foot, world frame (N).
        zmp: (3,) centre of pressure on the ground plane, world frame (NaN if no contact).
        weight_ratio: this foot's vertical force over both feet's (0..1; 0 when neither
            foot is loaded).
        in_contact: vertical force above the threshold.
    """

    force: np.ndarray
    zmp: np.ndarray
    weight_ratio: float
    in_contact: bool


@njit(cache=True)
def cop_on_plane(
    force: np.ndarray, torque: np.ndarray, point: np.ndarray, ground_z: float
) -> np.ndarray:
    """Centre of pressure on the plane z = ``ground_z`` of a wrench.

    Args:
        force: (3,) force, world.
        torque: (3,) torque about ``point``, world.
        point: (3,) the reference point of ``torque``.

    Returns:
        (3,) the point p on the plane where the torque has no x, y components:
        ``tau_p = tau + (point - p) x f`` with ``tau_p[0] = tau_p[1] = 0``.
    """
    fx, fy, fz = force[0], force[1], force[2]
    rz = point[2] - ground_z
    rx = (torque[1] + rz * fx) / fz
    ry = (rz * fy - torque[0]) / fz
    return np.array((point[0] - rx, point[1] - ry, ground_z))


@njit(cache=True)
def body_wrench_contacts(
    cfrc_ext: np.ndarray,
    subtree_com: np.ndarray,
    bodies: np.ndarray,
    roots: np.ndarray,
    ground_z: float,
    min_force: float,
    out: np.ndarray,
) -> None:
    """Per-foot contact from MuJoCo's external body wrenches (``cfrc_ext`` (nbody, 6):
    [torque about ``subtree_com`` of the body's root; force], world) of the sole bodies
    ``bodies`` (n,) with root bodies ``roots`` (n,).

    ``out`` (n, 8), a row per foot: force (3), ZMP on the ground plane (3; NaN when not
    loaded), weight ratio, loaded (1.0 when the vertical force exceeds ``min_force``)."""
    n = bodies.shape[0]
    fz_total = 0.0
    for i in range(n):
        fz_total += max(cfrc_ext[bodies[i], 5], 0.0)
    for i in range(n):
        b, r = bodies[i], roots[i]
        f = cfrc_ext[b, 3:6]
        px, py, pz = subtree_com[r, 0], subtree_com[r, 1], subtree_com[r, 2]
        fx, fy, fz = f[0], f[1], f[2]
        # torque about the world origin: tau + p x f
        t = np.empty(3)
        t[0] = cfrc_ext[b, 0] + (py * fz - pz * fy)
        t[1] = cfrc_ext[b, 1] + (pz * fx - px * fz)
        t[2] = cfrc_ext[b, 2] + (px * fy - py * fx)
        out[i, 0], out[i, 1], out[i, 2] = fx, fy, fz
        loaded = fz > min_force
        for k in range(3):
            out[i, 3 + k] = np.nan
        if loaded:
            z = cop_on_plane(f, t, np.zeros(3), ground_z)
            out[i, 3], out[i, 4], out[i, 5] = z[0], z[1], z[2]
        out[i, 6] = max(fz, 0.0) / fz_total if fz_total > min_force else 0.0
        out[i, 7] = 1.0 if loaded else 0.0


def _cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two (3,) vectors."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross costs ~30 us of overhead)."""
    out = np.empty_like(b)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _is_descendant(model: mujoco.MjModel, b: int, ancestor: int) -> bool:
    while b > 0:
        if b == ancestor:
            return True
        b = int(model.body_parentid[b])
    return ancestor == 0


class ContactMeasure:
    """Per-foot measured contact for one model (ids looked up once; cheap per tick)."""

    def __init__(
        self,
        model: mujoco.MjModel,
        robot: RobotDescription,
        ground_z: float = 0.0,
        min_force_n: float = MIN_CONTACT_FORCE_N,
    ) -> None:
        self.model = model
        self.sides = tuple(f.side for f in robot.feet)
        self.ground_z = float(ground_z)
        self.min_force_n = float(min_force_n)
        name2id = mujoco.mj_name2id
        self.floor_id = name2id(model, mujoco.mjtObj.mjOBJ_GEOM, FLOOR)
        self._geom_side = {}
        #: (ngeom,) index in ``sides`` of the foot a geom belongs to, -1 if not a sole piece
        self._side_of_geom = np.full(model.ngeom, -1, dtype=np.int64)
        self._foot_index = np.arange(len(robot.feet))
        for j, f in enumerate(robot.feet):
            for part in SOLE_PARTS:
                g = name2id(model, mujoco.mjtObj.mjOBJ_GEOM, sole_part_geom_name(f.side, part))
                if g >= 0:
                    self._geom_side[g] = f.side
                    self._side_of_geom[g] = j
        self.ft_site = {
            f.side: name2id(model, mujoco.mjtObj.mjOBJ_SITE, f.ft_site) for f in robot.feet
        }
        self.ankle_body = {
            f.side: name2id(model, mujoco.mjtObj.mjOBJ_BODY, f.ankle_link) for f in robot.feet
        }
        self.sole_body = {
            f.side: name2id(model, mujoco.mjtObj.mjOBJ_BODY, f.sole_link) for f in robot.feet
        }
        if min(self.sole_body.values()) < 0:
            raise HeeltoeError(f"robot {robot.name}: sole links are not MuJoCo bodies")
        self._root = {s: int(model.body_rootid[b]) for s, b in self.sole_body.items()}
        # body_contacts: the sole and root bodies in the order of sides, its output rows
        self._body_ids = np.array([self.sole_body[s] for s in self.sides], dtype=np.int64)
        self._root_ids = np.array([self._root[s] for s in self.sides], dtype=np.int64)
        self._body_out = np.empty((len(self.sides), 8))
        self._body_data: mujoco.MjData | None = None
        self.mass_below_ft = {
            s: float(model.body_subtreemass[b]) for s, b in self.ankle_body.items()
        }
        # bodies of each foot below its sensor; they must be welded together (rigid foot)
        self._foot_bodies = {}
        for s, b0 in self.ankle_body.items():
            bodies = [b for b in range(model.nbody) if _is_descendant(model, b, b0)]
            if any(model.body_jntnum[b] > 0 for b in bodies if b != b0):
                raise HeeltoeError(f"{robot.name}: the {s} foot below its F/T sensor has joints")
            self._foot_bodies[s] = tuple(bodies)
        self._foot_inertia_local = self._rigid_foot_inertias(model)
        self._acc6 = np.zeros(6)
        self._vel6 = np.zeros(6)
        self._ft_adr = {}
        for f in robot.feet:
            fid = name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{f.ft_site}_force")
            tid = name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"{f.ft_site}_torque")
            self._ft_adr[f.side] = (int(model.sensor_adr[fid]), int(model.sensor_adr[tid]))
        self.gravity = np.array(model.opt.gravity)
        self._elliptic = model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
        self._f6 = np.zeros(6)

    # -- shared ------------------------------------------------------------------------
    def _finish(
        self, wrenches: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
    ) -> dict[str, FootContact]:
        """wrenches: side -> (force, torque about point, point) -> FootContact per side."""
        fz = {s: float(w[0][2]) for s, w in wrenches.items()}
        total = sum(max(v, 0.0) for v in fz.values())
        out = {}
        for s, (f, tau, p) in wrenches.items():
            loaded = fz[s] > self.min_force_n
            zmp = cop_on_plane(f, tau, p, self.ground_z) if loaded else np.full(3, np.nan)
            ratio = max(fz[s], 0.0) / total if total > self.min_force_n else 0.0
            out[s] = FootContact(force=f, zmp=zmp, weight_ratio=ratio, in_contact=loaded)
        return out

    # -- from MuJoCo contacts ----------------------------------------------------------
    def contact_wrenches(self, data: mujoco.MjData) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """side -> (force (3,), torque about the world origin (3,)) of the floor on that sole."""
        n = data.ncon
        if n == 0:
            return {s: (np.zeros(3), np.zeros(3)) for s in self.sides}
        con = data.contact
        g = con.geom  # (n, 2)
        side = self._side_of_geom[g]  # (n, 2): foot index of each geom, -1 if not a sole
        is_floor = g == self.floor_id
        # floor-sole pairs; mj_contactForce gives the force of geom1 on geom2 in the contact
        # frame (normal first), so the force on the sole is + that when the floor is geom1
        sign = np.where(is_floor[:, 0] & (side[:, 1] >= 0), 1.0, 0.0) - np.where(
            is_floor[:, 1] & (side[:, 0] >= 0), 1.0, 0.0
        )
        foot = np.maximum(side[:, 0], side[:, 1])
        local = self._contact_frame_forces(data, con, n) * sign[:, None]
        frames = con.frame.reshape(n, 3, 3)  # rows: normal, tangent 1, tangent 2
        w = np.empty((n, 6))
        w[:, :3] = np.einsum("kji,kj->ki", frames, local)
        w[:, 3:] = _cross(con.pos, w[:, :3])
        onehot = (foot[:, None] == self._foot_index[None, :]) & (sign[:, None] != 0.0)
        sums = onehot.T.astype(float) @ w  # (2, 6)
        return {s: (sums[j, :3], sums[j, 3:]) for j, s in enumerate(self.sides)}

    def _contact_frame_forces(self, data: mujoco.MjData, con, n: int) -> np.ndarray:
        """(n, 3) normal and two tangential forces of each contact, in its contact frame.

        What ``mj_contactForce`` returns (its first three components), decoded from
        ``efc_force`` for all contacts at once: with pyramidal cones (MuJoCo's default) a
        condim-3 contact has 4 pyramid-edge rows e0..e3 and f_n = sum(e), f_t1 = mu1 (e0 - e1),
        f_t2 = mu2 (e2 - e3); with elliptic cones the rows are the forces. Only condim 3 is
        decoded here (the soles' and floor's); tests compare with ``mj_contactForce``.
        """
        out = np.zeros((n, 3))
        adr = con.efc_address
        act = np.flatnonzero(adr >= 0)
        if act.size == 0:
            return out
        if np.any(con.dim[act] != 3):
            for i in act:  # general case: let MuJoCo decode
                mujoco.mj_contactForce(self.model, data, int(i), self._f6)
                out[i] = self._f6[:3]
            return out
        a = adr[act]
        f = data.efc_force
        if self._elliptic:
            out[act] = np.column_stack([f[a], f[a + 1], f[a + 2]])
        else:
            e0, e1, e2, e3 = f[a], f[a + 1], f[a + 2], f[a + 3]
            mu = con.friction[act]
            out[act, 0] = e0 + e1 + e2 + e3
            out[act, 1] = mu[:, 0] * (e0 - e1)
            out[act, 2] = mu[:, 1] * (e2 - e3)
        return out

    def from_contacts(self, data: mujoco.MjData) -> dict[str, FootContact]:
        """Per-foot contact from MuJoCo's contact forces (call after mj_step/mj_forward)."""
        w = self.contact_wrenches(data)
        return self._finish({s: (f, t, np.zeros(3)) for s, (f, t) in w.items()})

    # -- from MuJoCo's per-body external forces -------------------------------------------
    def from_body_wrenches(self, data: mujoco.MjData) -> dict[str, FootContact]:
        """side -> :meth:`body_contacts` (the fast path)."""
        return dict(zip(self.sides, self.body_contacts(data), strict=True))

    def body_contacts(self, data: mujoco.MjData) -> tuple[FootContact, ...]:
        """Per-foot contact (in the order of ``sides``) from ``cfrc_ext`` of the sole bodies,
        one compiled call (:func:`body_wrench_contacts`; the 1 kHz loop's measurement).

        ``cfrc_ext[b]`` is the total external wrench on body b, ``[torque about
        subtree_com[root]; force]``; only the floor touches the sole bodies, so it is the sum
        of their contact forces. MuJoCo computes it (``mj_rnePostConstraint``) in every
        ``mj_forward``/``mj_step`` of this model because of the ankle force sensors and sets
        ``flg_rnepost``; without the flag it is computed here (the same numbers). Like the
        contacts it belongs to the state at the start of the last step.
        """
        if not data.flg_rnepost:
            mujoco.mj_rnePostConstraint(self.model, data)
        if data is not self._body_data:  # the arrays of this MjData (views, taken once)
            self._body_data, self._body_arrays = data, (data.cfrc_ext, data.subtree_com)
        cfrc, scom = self._body_arrays
        out = self._body_out
        body_wrench_contacts(
            cfrc, scom, self._body_ids, self._root_ids, self.ground_z, self.min_force_n, out
        )
        return tuple(
            FootContact(np.array(r[0:3]), np.array(r[3:6]), r[6], r[7] > 0.0) for r in out.tolist()
        )

    # -- from the ankle force/torque sensors --------------------------------------------
    def ft_wrenches(
        self, data: mujoco.MjData, inertia: bool = True
    ) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """side -> (ground force (3,), its torque about the sensor (3,), sensor position (3,)).

        The foot below the sensor (a rigid subtree of mass m, CoM c) obeys
        ``f_ground + f_parent + m g = m a_c`` and, about c,
        ``tau_ground(c) + tau_parent(c) = I_c alpha + w x I_c w``. With ``inertia=False``
        the right-hand sides are dropped (static compensation: the foot's weight only).
        """
        out = {}
        for s in self.sides:
            fa, ta = self._ft_adr[s]
            R = data.site_xmat[self.ft_site[s]].reshape(3, 3)
            p = data.site_xpos[self.ft_site[s]]
            f_parent = R @ data.sensordata[fa : fa + 3]
            t_parent = R @ data.sensordata[ta : ta + 3]
            m = self.mass_below_ft[s]
            c = data.subtree_com[self.ankle_body[s]]
            if inertia:
                ma, dl = self._foot_momentum_rates(data, s, c)
            else:
                ma, dl = np.zeros(3), np.zeros(3)
            f_ground = ma - m * self.gravity - f_parent
            # torques about c, then moved to p: tau(p) = tau(c) + (c - p) x f
            t_parent_c = t_parent + _cross3(p - c, f_parent)
            t_ground = dl - t_parent_c + _cross3(c - p, f_ground)
            out[s] = (f_ground, t_ground, p.copy())
        return out

    def _rigid_foot_inertias(self, model: mujoco.MjModel) -> dict[str, np.ndarray]:
        """Inertia (3, 3) of each rigid foot about its CoM, in the ankle body's inertial frame
        (constant: computed once from the model at qpos0)."""
        data = mujoco.MjData(model)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        out = {}
        for s, b0 in self.ankle_body.items():
            c = data.subtree_com[b0]
            Ic = np.zeros((3, 3))
            for b in self._foot_bodies[s]:
                Rb = data.ximat[b].reshape(3, 3)
                rb = data.xipos[b] - c
                Ic += (Rb * model.body_inertia[b]) @ Rb.T
                Ic += model.body_mass[b] * ((rb @ rb) * np.eye(3) - np.outer(rb, rb))
            R0 = data.ximat[b0].reshape(3, 3)
            out[s] = R0.T @ Ic @ R0
        return out

    def _foot_momentum_rates(
        self, data: mujoco.MjData, side: str, c: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(m a_c, I_c alpha + w x I_c w) of the rigid foot below the sensor, world frame.

        From the ankle body's acceleration at its CoM (``mj_objectAcceleration``, classical,
        computed with the sensors) and velocity; the foot's kinematics, as a robot would get
        them from its joint encoders and IMU.
        """
        b0 = self.ankle_body[side]
        acc, vel = self._acc6, self._vel6
        mujoco.mj_objectAcceleration(self.model, data, mujoco.mjtObj.mjOBJ_BODY, b0, acc, 0)
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_BODY, b0, vel, 0)
        # MuJoCo's accelerations carry the -g of its recursion (a body at rest reads +g)
        alpha, a0, w = acc[:3], acc[3:] + self.gravity, vel[:3]
        R0 = data.ximat[b0].reshape(3, 3)
        r = c - data.xipos[b0]
        a_c = a0 + _cross3(alpha, r) + _cross3(w, _cross3(w, r))
        Ic = R0 @ self._foot_inertia_local[side] @ R0.T
        return self.mass_below_ft[side] * a_c, Ic @ alpha + _cross3(w, Ic @ w)

    def from_ft(self, data: mujoco.MjData, inertia: bool = True) -> dict[str, FootContact]:
        """Per-foot contact from the ankle F/T sensors (call after mj_step/mj_forward).

        ``inertia``: compensate the foot's inertial forces too (see :meth:`ft_wrenches`).
        """
        return self._finish(self.ft_wrenches(data, inertia))

    # -- falls ---------------------------------------------------------------------------
    def non_sole_ground_contacts(self, data: mujoco.MjData) -> list[str]:
        """Names of the bodies other than the soles that touch the floor."""
        names = []
        for i in range(data.ncon):
            c = data.contact[i]
            if self.floor_id not in (c.geom1, c.geom2):
                continue
            other = c.geom2 if c.geom1 == self.floor_id else c.geom1
            if other in self._geom_side:
                continue
            names.append(self.model.body(self.model.geom_bodyid[other]).name)
        return sorted(set(names))

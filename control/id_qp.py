"""Inverse dynamics as a QP (Section 4, Fig. 6 of the paper).

Variables x = [qdd (nv,); w_r (6,); w_l (6,)]: generalized accelerations and the contact
wrenches of both feet (world axes, moment about each measured sole-frame origin, see
:mod:`control.wrench`); the problem that lets the contacts give way (below) adds the slacks
s_r, s_l (6,) of the feet's contact accelerations. The number of variables is fixed so that
back ends with a fixed sparsity pattern (native OSQP) can be updated in place; the wrench of
a foot out of contact is bounded to zero.

    min  |W_q (qdd - qdd_des)|^2 + sum_i |W_f (w_i - w_i,des)|^2 + w_s sum_i |s_i|^2
    s.t. M_b qdd + h_b = sum_i J_i,b^T w_i                (6 floating-base rows)
         J_i qdd + Jd_i v = a_i,des (+ s_i)                 (loaded feet: contact)
         per loaded foot, in its contact frame (origin on the ground contact, yaw axes):
         F_z >= f_min, |F_x|, |F_y| <= mu F_z               (unilateral, friction pyramid)
         x_min F_z <= -N_y <= x_max F_z                     (CoP x in the contact region)
         y_min F_z <=  N_x <= y_max F_z                     (CoP y)
         |N_z| <= mu_z F_z                                  (yaw moment)
         tau_lo <= M_j qdd + h_j - sum_i J_i,j^T w_i <= tau_hi   (with torque bounds)

A flat foot's contact region is the rectangle of the sole's flat section; a foot rolling on
its heel or toe touches the ground along a LINE (the contact line of the curved sole at
x = d): its region is x_min = x_max = 0 about that line, within a small tolerance (or, blended, a
band that shrinks from the rectangle to the line as the foot starts to roll).
Output: tau = (M qdd + h - sum_i J_i^T w_i) on the actuated rows.

Priorities with torque bounds: the floating-base rows, the cones and the torque bounds are
hard; the contact accelerations are hard too unless no torque within the bounds meets them:
then the tick is solved again with the slacks, weighted w_s (large), a problem feasible on
every tick (any tau within the bounds and any wrench in the cones, with
qdd from the equations of motion, satisfies the hard rows); then the balance wrenches and the
accelerations, by their weights. The bounds are never dropped. They keep room for the PD
feedback that the drive adds on top: per joint [max(-L, -L - p), min(L, L - p)], L the bound
and p the PD torque (clipped to a share of the limit by the caller), so that tau + p stays
within L too.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from numba import njit

from control.qp import QpBackend, QpProblem, QpSolution


@dataclass(frozen=True)
class IdQpParams:
    """Weights of the ID QP (squared weights of the residuals) and contact model."""

    w_qdd: float = 1.0  # (rad/s^2)^-2 on joint accelerations
    w_qdd_base: float = 1.0e-3  # on base linear accelerations
    #: on base angular accelerations (orientation tracking); 100 holds the trunk against the
    #: fast swing legs (at 1 the base pitched back up to 10 deg at 4.8 km/h and the swing feet
    #: landed up to 0.1 m long; 10 and 30 walked 7 of 9 variants of that walk, 100 walks 8)
    w_qdd_base_ang: float = 100.0
    w_force: float = 1.0e-3  # N^-2
    w_moment: float = 1.0e-1  # (N m)^-2
    mu: float = 0.6  # friction pyramid coefficient (inner pyramid of the true cone)
    mu_z: float = 0.02  # m, yaw moment bound |N_z| <= mu_z F_z
    f_min: float = 0.0  # N, unilateral bound
    cop_margin: float = 0.95  # fraction of the contact region the CoP may use
    line_tolerance_m: float = 0.003  # half-width of the CoP band on a rolling foot's line
    #: weight of the contact-acceleration slacks with torque bounds ((m/s^2)^-2, (rad/s^2)^-2),
    #: in the ticks whose bounds leave no torque that meets the contacts exactly
    w_contact_slack: float = 1.0e5
    #: share of each motor limit the PD feedback may take from the QP's torque bounds (its
    #: torque is clipped to this for the bounds; the drive's clip handles the rest)
    pd_share: float = 0.3


@dataclass(frozen=True)
class ContactGeometry:
    """Contact region of one loaded foot.

    Attributes:
        rot: (3, 3) contact-frame axes in world: the foot's yaw frame (z up).
        offset: (3,) contact-frame origin minus the measured sole-frame origin, world (m).
        x_min, x_max, y_min, y_max: CoP bounds in the contact frame (m).
    """

    rot: np.ndarray
    offset: np.ndarray
    x_min: float
    x_max: float
    y_min: float
    y_max: float


N_CONE_ROWS = 11


def _cone_template(params: IdQpParams) -> np.ndarray:
    """(11, 6) S of ``cone_rows`` without the CoP bounds (columns F, N)."""
    mu, muz = params.mu, params.mu_z
    S = np.zeros((N_CONE_ROWS, 6))
    S[0, 2] = -1.0  # -Fz <= -f_min
    S[1, [0, 2]] = (1.0, -mu)
    S[2, [0, 2]] = (-1.0, -mu)
    S[3, [1, 2]] = (1.0, -mu)
    S[4, [1, 2]] = (-1.0, -mu)
    S[5, 4] = -1.0  # -Ny <= x_max Fz
    S[6, 4] = 1.0  # x_min Fz <= -Ny
    S[7, 3] = 1.0  # Nx <= y_max Fz
    S[8, 3] = -1.0  # y_min Fz <= Nx
    S[9, [5, 2]] = (1.0, -muz)
    S[10, [5, 2]] = (-1.0, -muz)
    return S


def cone_rows(
    geom: ContactGeometry, params: IdQpParams, template: np.ndarray | None = None
) -> np.ndarray:
    """(11, 6) rows S T with S [F; N] <= 0 (row 0: -F_z <= -f_min) on a (6,) wrench.

    T maps the wrench (world, about the sole origin) to [F; N] in the contact frame about its
    origin: F = R^T f, N = R^T (n - r x f), r = offset.
    """
    S = _cone_template(params) if template is None else template
    out = np.empty((N_CONE_ROWS, 6))
    g = geom
    write_cone_rows(out, S, g.rot, g.offset, g.x_min, g.x_max, g.y_min, g.y_max)
    return out


@njit(cache=True)
def write_cone_rows(out, S, rot, offset, x_min, x_max, y_min, y_max) -> None:
    """:func:`cone_rows` of a :class:`ContactGeometry` (its fields) written into ``out``
    (11, 6) (a view of the QP's constraint matrix): out = S' T, with S' the template ``S``
    (11, 6) whose CoP entries (column F_z, rows 5-8) are the bounds.

    T = [[R^T, 0], [-R^T [r]x, R^T]]: both 3-column blocks of S' times R^T, plus
    S'_N (-R^T [r]x) in the force columns when the contact origin is offset (r != 0);
    row k of -R^T [r]x is r x u_k, u_k the k-th column of R."""
    r0, r1, r2 = offset[0], offset[1], offset[2]
    shifted = r0 != 0.0 or r1 != 0.0 or r2 != 0.0
    for r in range(N_CONE_ROWS):
        s_fz = S[r, 2]
        if r == 5:
            s_fz = -x_max
        elif r == 6:
            s_fz = x_min
        elif r == 7:
            s_fz = -y_max
        elif r == 8:
            s_fz = y_min
        sf0, sf1 = S[r, 0], S[r, 1]
        sn0, sn1, sn2 = S[r, 3], S[r, 4], S[r, 5]
        for c in range(3):
            out[r, c] = sf0 * rot[c, 0] + sf1 * rot[c, 1] + s_fz * rot[c, 2]
            out[r, 3 + c] = sn0 * rot[c, 0] + sn1 * rot[c, 1] + sn2 * rot[c, 2]
        if shifted:
            for c in range(3):
                acc = 0.0
                for k in range(3):
                    u0, u1, u2 = rot[0, k], rot[1, k], rot[2, k]
                    if c == 0:
                        b = r1 * u2 - r2 * u1
                    elif c == 1:
                        b = r2 * u0 - r0 * u2
                    else:
                        b = r0 * u1 - r1 * u0
                    acc += S[r, 3 + k] * b
                out[r, c] += acc


@njit(cache=True)
def write_base_rows(C, lo, hi, q, M, h, neg_wq, qdd_des) -> None:
    """The floating-base rows M_b qdd - sum_i J_i,b^T w_i = -h_b (their qdd columns) and the
    acceleration task -W_q qdd_des of the QP arrays."""
    nv = qdd_des.shape[0]
    for c in range(nv):
        q[c] = neg_wq[c] * qdd_des[c]
    for r in range(6):
        for c in range(nv):
            C[r, c] = M[r, c]
        lo[r] = hi[r] = -h[r]


@njit(cache=True)
def write_foot_rows(C, lo, hi, q, J, Jdv, a_des, w_des, neg_wf, nv, i) -> None:
    """The rows and columns of loaded foot ``i`` (0 right, 1 left) in the QP arrays (the
    cone rows apart): -J_b^T in the floating-base rows (its wrench columns), the contact
    acceleration J qdd = a_des - J' v (equality rows 6 + 6 i), the wrench task -W_f w_des."""
    c0 = nv + 6 * i
    a0 = 6 + 6 * i
    for r in range(6):
        for k in range(6):
            C[r, c0 + k] = -J[k, r]
        for c in range(nv):
            C[a0 + r, c] = J[r, c]
        lo[a0 + r] = hi[a0 + r] = a_des[r] - Jdv[r]
        q[c0 + r] = neg_wf[r] * w_des[r]


@njit(cache=True)
def generalized_forces(M, h, x, J_r, J_l, loaded_r, loaded_l, out) -> None:
    """out (nv,) = M qdd + h - sum_i J_i^T w_i over the loaded feet, x = [qdd; w_r; w_l]."""
    nv = out.shape[0]
    for r in range(nv):
        s = h[r]
        for c in range(nv):
            s += M[r, c] * x[c]
        if loaded_r:
            for k in range(6):
                s -= J_r[k, r] * x[nv + k]
        if loaded_l:
            for k in range(6):
                s -= J_l[k, r] * x[nv + 6 + k]
        out[r] = s


@dataclass
class IdQpInput:
    """Everything one ID QP needs (all arrays are views/copies owned by the caller)."""

    M: np.ndarray  # (nv, nv) joint-space inertia
    h: np.ndarray  # (nv,) nonlinear effects (Coriolis, gravity)
    qdd_des: np.ndarray  # (nv,)
    J: tuple[np.ndarray, np.ndarray]  # (6, nv) sole-frame Jacobians (LOCAL_WORLD_ALIGNED)
    Jdv: tuple[np.ndarray, np.ndarray]  # (6,) drift accelerations J' v (classical)
    a_des: tuple[np.ndarray, np.ndarray]  # (6,) desired sole accelerations of loaded feet
    w_des: tuple[np.ndarray, np.ndarray]  # (6,) desired wrenches
    loaded: tuple[bool, bool]
    geom: tuple[ContactGeometry | None, ContactGeometry | None]
    #: (nv - 6,) the PD torque the drive adds to the QP's (N m): the torque bounds keep room
    #: for it (None: zero)
    tau_offset: np.ndarray | None = None


class IdQp:
    """Builds and solves the ID QP with a given back end; keeps the last feasible solution.

    Constraint rows: 0:6 floating base, 6:12 and 12:18 the loaded feet's contact
    accelerations (equalities; free rows when the foot is not loaded), then 11 cone rows per
    foot, then (with torque bounds) one row per joint. The Hessian is diagonal (tracking of
    qdd_des and of the desired wrenches, the slacks), so the problem is well conditioned for
    every back end.
    """

    def __init__(
        self,
        nv: int,
        backend: QpBackend,
        params: IdQpParams | None = None,
        leg_dofs: tuple[np.ndarray, np.ndarray] | None = None,
        tau_limit: np.ndarray | None = None,
    ) -> None:
        """``leg_dofs``: the v indices that each foot's Jacobian depends on besides the base
        (structural sparsity for back ends with a fixed pattern; None: dense).
        ``tau_limit`` (nv - 6,): joint torque bounds |tau| <= tau_limit as QP rows, one per
        joint with a finite bound, with contact accelerations that give way when the bounds
        leave no other choice (None: no torque rows; the PD output is clipped anyway)."""
        self.nv = nv
        #: (k,) the bounded joints (indices into the actuated joints) and their bounds
        self.tau_joints = np.zeros(0, dtype=np.int64)
        self.tau_limit: np.ndarray | None = None
        if tau_limit is not None:
            lim = np.asarray(tau_limit, float)
            self.tau_joints = np.flatnonzero(np.isfinite(lim))
            self.tau_limit = lim[self.tau_joints]
        self.n_tau = self.tau_joints.size
        self.leg_dofs = leg_dofs
        #: the contact slacks of the problem solved when the torque bounds leave no choice
        self.n_slack = 12 if self.n_tau else 0
        self.n = nv + 12
        self.backend = backend
        self._params = params or IdQpParams()
        p = self._params
        d = np.full(nv, p.w_qdd)
        d[:3] = p.w_qdd_base
        d[3:6] = p.w_qdd_base_ang
        self._wq = d
        self._wf = np.array([p.w_force] * 3 + [p.w_moment] * 3)
        self.m = 18 + 2 * N_CONE_ROWS + self.n_tau
        self._cone_S = _cone_template(p)
        self.last_x: np.ndarray | None = None
        self.failures = 0
        #: ticks whose contact accelerations gave way to the torque bounds (solved again with
        #: the slacks free)
        self.contact_relaxed = 0
        #: the contact slacks (12,) of the last tick solved with them (m/s^2, rad/s^2)
        self.last_slack = np.zeros(self.n_slack)
        self.last_result: QpSolution | None = None
        pattern = self._structure_pattern()
        backend.set_pattern(np.eye(self.n, dtype=bool), pattern)
        self._soft_backend: QpBackend | None = None
        if self.n_slack:
            # the same back end, for the larger problem (its own solver state and pattern)
            self._soft_backend = copy.copy(backend)
            self._soft_backend._reset()
            soft = np.zeros((self.m, self.n + self.n_slack), bool)
            soft[:, : self.n] = pattern
            soft[6:18, self.n :] = np.eye(12, dtype=bool)
            self._soft_backend.set_pattern(np.eye(self.n + self.n_slack, dtype=bool), soft)

    @property
    def params(self) -> IdQpParams:
        return self._params

    @params.setter
    def params(self, value: IdQpParams) -> None:
        """New parameters (the cone template follows; the weights are those of __init__)."""
        self._params = value
        self._cone_S = _cone_template(value)

    def _structure_pattern(self) -> np.ndarray:
        """(m, n) bool structural nonzeros of C for any state (both feet loaded)."""
        nv, n = self.nv, self.n
        mask = np.zeros((self.m, n), bool)
        mask[:6, :nv] = True
        mask[:6, nv : nv + 12] = True
        for i in range(2):
            cols = slice(nv + 6 * i, nv + 6 * i + 6)
            mask[6 + 6 * i : 12 + 6 * i, :nv] = True if self.leg_dofs is None else False
            if self.leg_dofs is not None:
                mask[6 + 6 * i : 12 + 6 * i, :6] = True
                mask[6 + 6 * i : 12 + 6 * i, self.leg_dofs[i]] = True
            mask[18 + N_CONE_ROWS * i : 18 + N_CONE_ROWS * (i + 1), cols] = True
        mask[18 + 2 * N_CONE_ROWS :, :] = True  # torque rows (dense)
        return mask

    def _alloc(self) -> None:
        """Preallocated QP arrays that :meth:`build` fills in place (constant parts set)."""
        nv, n, m = self.nv, self.n, self.m
        self._P = np.zeros((n, n))
        self._Pd = self._P.reshape(-1)[:: n + 1]  # view on the diagonal
        self._Pd[:nv] = self._wq
        self._neg_wq = -self._wq
        self._neg_wf = -self._wf
        self._q = np.zeros(n)
        self._C = np.zeros((m, n))
        # bounds stacked as [lb; lo] and [ub; hi] (the layout daqp takes), used through views
        self._lower = np.full(n + m, -np.inf)
        self._upper = np.full(n + m, np.inf)
        self._lb, self._lo = self._lower[:n], self._lower[n:]
        self._ub, self._hi = self._upper[:n], self._upper[n:]
        if self.n_slack:
            # the problem with the contact slacks: [x; s], rows J_i qdd - s_i = a_des - J' v
            k = self.n_slack
            self._P_soft = np.zeros((n + k, n + k))
            self._P_soft[range(n, n + k), range(n, n + k)] = self.params.w_contact_slack
            self._q_soft = np.zeros(n + k)
            self._C_soft = np.zeros((m, n + k))
            self._C_soft[6:18, n:] = -np.eye(k)
            self._lower_soft = np.full(n + k + m, -np.inf)
            self._upper_soft = np.full(n + k + m, np.inf)
            self._soft = QpProblem(
                self._P_soft, self._q_soft, self._C_soft, self._lower_soft, self._upper_soft
            )
        self._loaded_prev: list[bool | None] = [None, None]
        self._problem = QpProblem(self._P, self._q, self._C, self._lower, self._upper)

    def build(self, inp: IdQpInput):
        """(P, q, C, lo, hi, lb, ub) of the QP for ``inp``.

        The arrays are buffers of this object, overwritten by the next call."""
        nv, p = self.nv, self.params
        if not hasattr(self, "_P"):
            self._alloc()
        P, Pd, q, C = self._P, self._Pd, self._q, self._C
        lo, hi, lb, ub = self._lo, self._hi, self._lb, self._ub
        write_base_rows(C, lo, hi, q, inp.M, inp.h, self._neg_wq, inp.qdd_des)
        n_cone0 = 18
        tau_rows = 18 + 2 * N_CONE_ROWS
        for i in range(2):
            c0 = nv + 6 * i
            a0 = 6 + 6 * i
            r0 = n_cone0 + N_CONE_ROWS * i
            if not inp.loaded[i]:
                if self._loaded_prev[i] is not False:
                    Pd[c0 : c0 + 6] = 1.0
                    q[c0 : c0 + 6] = 0.0
                    lb[c0 : c0 + 6] = 0.0
                    ub[c0 : c0 + 6] = 0.0
                    C[:6, c0 : c0 + 6] = 0.0
                    C[a0 : a0 + 6, :nv] = 0.0
                    lo[a0 : a0 + 6] = -np.inf
                    hi[a0 : a0 + 6] = np.inf
                    C[r0 : r0 + N_CONE_ROWS, c0 : c0 + 6] = 0.0
                    hi[r0 : r0 + N_CONE_ROWS] = np.inf
                    if self.n_tau:
                        C[tau_rows:, c0 : c0 + 6] = 0.0
                    self._loaded_prev[i] = False
                else:
                    q[c0 : c0 + 6] = 0.0  # the wrench task
                continue
            if self._loaded_prev[i] is not True:
                lb[c0 : c0 + 6] = -np.inf
                ub[c0 : c0 + 6] = np.inf
                Pd[c0 : c0 + 6] = self._wf
                hi[r0 : r0 + N_CONE_ROWS] = 0.0
                self._loaded_prev[i] = True
            write_foot_rows(
                C, lo, hi, q, inp.J[i], inp.Jdv[i], inp.a_des[i], inp.w_des[i], self._neg_wf, nv, i
            )
            g = inp.geom[i]
            assert g is not None, "a loaded foot needs its contact geometry"
            cone = C[r0 : r0 + N_CONE_ROWS, c0 : c0 + 6]
            write_cone_rows(cone, self._cone_S, g.rot, g.offset, g.x_min, g.x_max, g.y_min, g.y_max)
            hi[r0] = -p.f_min
        if self.n_tau:
            # joint torques M_j qdd + h_j - sum_i J_i,j^T w_i within the bounds
            write_torque_rows(
                C[tau_rows:], lo[tau_rows:], hi[tau_rows:], self.tau_joints, self.tau_limit,
                inp.M, inp.h, inp.J[0], inp.J[1], inp.loaded[0], inp.loaded[1], inp.tau_offset,
            )  # fmt: skip
        return P, q, C, lo, hi, lb, ub

    def solve(self, inp: IdQpInput) -> tuple[np.ndarray, QpSolution]:
        """Solve; returns (x (n,), result). On failure x is the last feasible solution.

        With torque bounds the problem is feasible on every tick (module docstring); the
        ticks whose contact accelerations gave way are counted in ``contact_relaxed``."""
        self.build(inp)
        res = self.backend.solve(self._problem)
        if res.status != "solved" and self._soft_backend is not None:
            soft = self._solve_soft()
            if soft.status == "solved" and soft.x is not None:
                self.contact_relaxed += 1
                self.last_slack = soft.x[self.n :].copy()
                res = QpSolution(soft.x[: self.n].copy(), "solved", soft.solve_time_s)
        self.last_result = res
        if res.status == "solved" and res.x is not None:
            self.last_x = res.x
            return res.x, res
        self.failures += 1
        if self.last_x is None:
            # nothing feasible yet: hold the desired accelerations and wrenches
            x = np.zeros(self.n)
            x[: self.nv] = inp.qdd_des
            for i in range(2):
                if inp.loaded[i]:
                    x[self.nv + 6 * i : self.nv + 6 * i + 6] = inp.w_des[i]
            return x, res
        return self.last_x, res

    def _solve_soft(self) -> QpSolution:
        """The built problem with the contact slacks (:meth:`_alloc`), solved by the soft
        back end."""
        n, k = self.n, self.n_slack
        self._P_soft[:n, :n] = self._P
        self._q_soft[:n] = self._q
        self._C_soft[:, :n] = self._C
        self._lower_soft[:n] = self._lb
        self._upper_soft[:n] = self._ub
        self._lower_soft[n + k :] = self._lo
        self._upper_soft[n + k :] = self._hi
        assert self._soft_backend is not None
        return self._soft_backend.solve(self._soft)

    def torques(self, inp: IdQpInput, x: np.ndarray) -> np.ndarray:
        """(nv,) generalized forces M qdd + h - sum_i J_i^T w_i (rows 6: are the joints)."""
        J_r, J_l = inp.J
        tau = np.empty(self.nv)
        generalized_forces(inp.M, inp.h, x, J_r, J_l, inp.loaded[0], inp.loaded[1], tau)
        return tau


@njit(cache=True)
def write_torque_rows(C, lo, hi, joints, limit, M, h, J_r, J_l, loaded_r, loaded_l, offset):
    """The torque rows (k, n) of the bounded ``joints`` (k,) (actuated-joint indices) and
    their bounds: row r is M_j qdd - sum_i J_i,j^T w_i for j = 6 + joints[r] (the wrench
    columns of an unloaded foot are left as they are: zero), within
    [max(-L, -L - p), min(L, L - p)] - h_j (L = ``limit[r]``, p = ``offset[joints[r]]``,
    offset None: 0)."""
    nv = M.shape[0]
    for r in range(joints.shape[0]):
        j = 6 + joints[r]
        for c in range(nv):
            C[r, c] = M[j, c]
        if loaded_r:
            for k in range(6):
                C[r, nv + k] = -J_r[k, j]
        if loaded_l:
            for k in range(6):
                C[r, nv + 6 + k] = -J_l[k, j]
        L = limit[r]
        p = 0.0 if offset is None else offset[joints[r]]
        lo[r] = -L - min(p, 0.0) - h[j]
        hi[r] = L - max(p, 0.0) - h[j]

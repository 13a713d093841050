"""The inverse-dynamics QP on the real Talos model: physics checked independently.

- floating-base equations: Pinocchio's RNEA on the QP's accelerations minus J^T w of the QP's
  wrenches has zero base rows, and its joint rows are the QP's torques;
- contact: the loaded soles' classical accelerations (Pinocchio forward kinematics with the
  QP's qdd) equal the requested ones;
- cone: each wrench's centre of pressure (``sim.contact.cop_on_plane``, another module's code)
  lies in the sole's region (rectangle, or the contact line of a rolling foot), friction and
  unilateral bounds hold;
- back ends agree; an infeasible QP is reported and the last feasible solution kept.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import models
from control.id_qp import ContactGeometry, IdQp, IdQpInput, IdQpParams
from control.kernels import rotation_yaw, yaw_rotation
from control.qp import QpBackendError, QpProblem, make_backend
from control.qp.daqp import DaqpBackend
from sim.contact import cop_on_plane

X_MIN, X_MAX, HALF_W = -0.04, 0.04, 0.065


@pytest.fixture(scope="module")
def talos():
    robot = models.get_robot("talos")
    model = models.build_pinocchio(robot)
    q0 = models.reference_configuration(robot, model)
    feet = tuple(model.getFrameId(f.sole_frame) for f in robot.feet)
    legs = []
    for fid in feet:
        joint = model.frames[fid].parentJoint
        legs.append(np.array([model.joints[j].idx_v for j in model.supports[joint] if j > 1]))
    return model, q0, feet, tuple(legs)


def make_input(model, q0, feet, *, rolling_right=False, seed=0, params=None):
    """A perturbed double-support state and desired quantities (cone-violating CoP left)."""
    rng = np.random.default_rng(seed)
    data = model.createData()
    q = q0.copy()
    q[7:] += 0.02 * rng.standard_normal(model.nv - 6)
    v = 0.1 * rng.standard_normal(model.nv)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data)
    pin.updateFramePlacements(model, data)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    h = pin.nonLinearEffects(model, data, q, v)
    mg = pin.computeTotalMass(model) * 9.81
    Js, Jdv, a_des, w_des, geoms = [], [], [], [], []
    for i, fid in enumerate(feet):
        Js.append(pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED).copy())
        Jdv.append(
            pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED).vector
        )
        a_des.append(0.05 * rng.standard_normal(6))
        R = data.oMf[fid].rotation
        w = np.zeros(6)
        w[:3] = (0.1 * mg, 0.02 * mg, 0.5 * mg)  # friction-violating and CoP outside
        w[3:] = np.cross(R @ np.array([0.08 if i == 0 else -0.02, 0.01, 0.0]), w[:3])
        w_des.append(w)
        rot = yaw_rotation(rotation_yaw(R))
        if rolling_right and i == 0:
            r_c = np.array([0.07, 0.0, 0.012])  # a toe contact point in the sole frame
            geoms.append(ContactGeometry(rot, R @ r_c, -0.003, 0.003, -HALF_W, HALF_W))
        else:
            geoms.append(ContactGeometry(rot, np.zeros(3), X_MIN, X_MAX, -HALF_W, HALF_W))
    qdd_des = rng.standard_normal(model.nv)
    inp = IdQpInput(
        M, h, qdd_des, tuple(Js), tuple(Jdv), tuple(a_des), tuple(w_des), (True, True), tuple(geoms)
    )
    return q, v, data, inp


def sole_accelerations(model, q, v, qdd, feet):
    """Each sole's classical acceleration (6,) (world-aligned) under ``qdd``, by Pinocchio's
    forward kinematics."""
    d2 = model.createData()
    pin.forwardKinematics(model, d2, q, v, qdd)
    pin.updateFramePlacements(model, d2)
    return [
        pin.getFrameClassicalAcceleration(model, d2, fid, pin.LOCAL_WORLD_ALIGNED).vector
        for fid in feet
    ]


def check_solution(
    model, q, v, data, inp, x, params: IdQpParams, feet, tol=1e-6, contact=True
):  # fmt: skip
    """``tol``: constraint tolerance (m, N); first-order back ends (OSQP, eps 1e-5) get more.
    ``contact``: check the soles' accelerations too (False: they may have given way)."""
    nv = model.nv
    qdd = x[:nv]
    wr = (x[nv : nv + 6], x[nv + 6 : nv + 12])
    # floating-base equations, independently with RNEA
    tau = pin.rnea(model, model.createData(), q, v, qdd).copy()
    for i in range(2):
        tau -= inp.J[i].T @ wr[i]
    scale = np.abs(inp.h[:6]).max()
    assert np.abs(tau[:6]).max() < 1e-5 * scale
    # contact accelerations
    if contact:
        for i, acc in enumerate(sole_accelerations(model, q, v, qdd, feet)):
            np.testing.assert_allclose(acc, inp.a_des[i], atol=1e-5)
    # cone of each foot, about its contact point, in its yaw frame
    for i, fid in enumerate(feet):
        g = inp.geom[i]
        p_sole = data.oMf[fid].translation
        c = p_sole + g.offset
        f, n = wr[i][:3], wr[i][3:]
        F = g.rot.T @ f
        assert F[2] >= params.f_min - tol * F[2] - tol
        assert abs(F[0]) <= params.mu * F[2] + tol * F[2]
        assert abs(F[1]) <= params.mu * F[2] + tol * F[2]
        cop = cop_on_plane(f, n, p_sole, c[2])  # on the plane through the contact point
        cop_local = g.rot.T @ (cop - c)
        assert g.x_min - tol <= cop_local[0] <= g.x_max + tol
        assert g.y_min - tol <= cop_local[1] <= g.y_max + tol
        n_c = n + np.cross(p_sole - c, f)
        assert abs((g.rot.T @ n_c)[2]) <= params.mu_z * F[2] + tol * F[2]
    return tau


@pytest.mark.parametrize("backend", ["daqp", "osqp", "qpsolvers:proxqp"])
@pytest.mark.parametrize("rolling", [False, True])
def test_qp_satisfies_dynamics_and_cones(talos, backend, rolling):
    model, q0, feet, legs = talos
    params = IdQpParams()
    qp = IdQp(model.nv, make_backend(backend), params, legs)
    q, v, data, inp = make_input(model, q0, feet, rolling_right=rolling)
    x, res = qp.solve(inp)
    assert res.status == "solved", res.message
    tol = 3e-5 if backend == "osqp" else 1e-6
    tau = check_solution(model, q, v, data, inp, x, params, feet, tol)
    np.testing.assert_allclose(qp.torques(inp, x)[6:], tau[6:], atol=1e-6 * np.abs(tau).max())
    # the desired wrench violated the cone: the solution must differ from it
    assert np.abs(x[model.nv : model.nv + 3] - inp.w_des[0][:3]).max() > 1.0


def test_backends_agree(talos):
    model, q0, feet, legs = talos
    sols = {}
    for name in ("daqp", "osqp", "qpsolvers:daqp", "qpsolvers:proxqp"):
        qp = IdQp(model.nv, make_backend(name), IdQpParams(), legs)
        _, _, _, inp = make_input(model, q0, feet, seed=3)
        x, res = qp.solve(inp)
        assert res.status == "solved", (name, res.message)
        sols[name] = x
    ref = sols["daqp"]
    weight = pin.computeTotalMass(model) * 9.81
    for name, x in sols.items():
        np.testing.assert_allclose(x[: model.nv], ref[: model.nv], atol=2e-3, err_msg=name)
        # wrenches within 1e-4 of the robot's weight (OSQP's eps 1e-5 is relative)
        np.testing.assert_allclose(x[model.nv :], ref[model.nv :], atol=1e-4 * weight, err_msg=name)


@pytest.mark.parametrize("rolling", [False, True])
def test_daqp_equality_reduction_settings_agree(talos, rolling):
    """DaqpBackend's default (DAQP's equality reduction off) solves the ID QP to the same
    solution as DAQP's automatic and forced reduction, one and two feet loaded."""
    model, q0, feet, legs = talos
    for loaded in ((True, True), (True, False)):
        sols = []
        for eq_reduction in (-1, 0, 1):
            qp = IdQp(model.nv, DaqpBackend(eq_reduction=eq_reduction), IdQpParams(), legs)
            _, _, _, inp = make_input(model, q0, feet, seed=5, rolling_right=rolling)
            if not loaded[1]:
                inp.loaded = loaded
                inp.geom = (inp.geom[0], None)
            x, res = qp.solve(inp)
            assert res.status == "solved", (eq_reduction, res.message)
            sols.append(x)
        scale = np.abs(sols[1]).max()
        np.testing.assert_allclose(sols[0], sols[1], rtol=0.0, atol=1e-9 * scale)
        np.testing.assert_allclose(sols[0], sols[2], rtol=0.0, atol=1e-9 * scale)


def test_unloaded_foot_has_zero_wrench(talos):
    model, q0, feet, legs = talos
    qp = IdQp(model.nv, make_backend("daqp"), IdQpParams(), legs)
    q, v, data, inp = make_input(model, q0, feet)
    inp.loaded = (True, False)
    inp.geom = (inp.geom[0], None)
    x, res = qp.solve(inp)
    assert res.status == "solved"
    assert np.all(x[model.nv + 6 :] == 0.0)
    tau = (
        pin.rnea(model, model.createData(), q, v, x[: model.nv])
        - inp.J[0].T @ x[model.nv : model.nv + 6]
    )
    assert np.abs(tau[:6]).max() < 1e-5 * np.abs(inp.h[:6]).max()


@pytest.mark.parametrize("backend", ["daqp", "osqp", "qpsolvers:proxqp"])
def test_infeasible_qp_is_reported_and_last_solution_kept(talos, backend):
    model, q0, feet, legs = talos
    qp = IdQp(model.nv, make_backend(backend), IdQpParams(f_min=10.0), legs)
    q, v, data, inp = make_input(model, q0, feet)
    x_ok, res = qp.solve(inp)
    assert res.status == "solved"
    # empty CoP region with a positive minimum normal force: no wrench satisfies the cone
    rot = inp.geom[0].rot
    inp.geom = (ContactGeometry(rot, np.zeros(3), 0.05, -0.05, -HALF_W, HALF_W), inp.geom[1])
    x_bad, res = qp.solve(inp)
    assert res.status in ("infeasible", "error")
    assert qp.failures == 1
    np.testing.assert_array_equal(x_bad, x_ok)


def test_backend_errors():
    with pytest.raises(QpBackendError, match="allowed"):
        make_backend("nope")
    with pytest.raises(QpBackendError, match="not available"):
        make_backend("qpsolvers:nope")
    # a malformed problem (C has 5 columns for 3 variables) is a status, not an exception
    for name in ("daqp", "osqp", "qpsolvers:proxqp"):
        b = make_backend(name)
        ones = np.ones(3)
        bad = QpProblem.from_parts(
            np.eye(3), 0 * ones, np.ones((2, 5)), np.zeros(2), np.ones(2), -ones, ones
        )
        res = b.solve(bad)
        assert res.status == "error" and res.x is None and "shapes" in res.message, name


def test_a_raising_solver_is_an_error_solution():
    """Whatever a back end's solver raises comes back as an "error" solution naming the back
    end and the exception (the loop counts it as a failed tick instead of crashing)."""
    from control.qp import QpBackend, QpSolution

    class Broken(QpBackend):
        name = "broken"

        def _solve(self, problem: QpProblem) -> QpSolution:
            raise ArithmeticError("pivot 0")

    ones, one = np.ones(2), np.ones(1)
    res = Broken().solve(
        QpProblem.from_parts(np.eye(2), ones, np.ones((1, 2)), -one, one, -ones, ones)
    )
    assert res.status == "error" and res.x is None
    assert res.message == "broken: ArithmeticError: pivot 0"


@pytest.mark.parametrize("backend", ["daqp", "osqp"])
def test_torque_bounds_hold_where_the_unbounded_qp_exceeds_them(talos, backend):
    """A tick whose unbounded solution needs more than the limits (limits set to 60 % of its
    largest joint torques): with the torque rows every joint torque is within its limit,
    and the floating-base equations (RNEA), the contact accelerations and the cones still
    hold."""
    model, q0, feet, legs = talos
    params = IdQpParams()
    q, v, data, inp = make_input(model, q0, feet, seed=7)
    free = IdQp(model.nv, make_backend(backend), params, legs)
    x0, res = free.solve(inp)
    assert res.status == "solved"
    tau0 = free.torques(inp, x0)[6:]
    limit = np.maximum(0.6 * np.abs(tau0), 1.0)
    assert np.sum(np.abs(tau0) > limit) >= 3  # several joints need more than their limit
    qp = IdQp(model.nv, make_backend(backend), params, legs, limit)
    x, res = qp.solve(inp)
    assert res.status == "solved" and qp.contact_relaxed == 0
    tol = 3e-5 if backend == "osqp" else 1e-6
    tau = check_solution(model, q, v, data, inp, x, params, feet, tol)[6:]
    # OSQP's eps 1e-5 is relative to the rows' scale (M qdd, J^T w: hundreds of N m)
    tol_tau = 5e-4 if backend == "osqp" else 1e-6
    assert np.all(np.abs(tau) <= limit + tol_tau * np.abs(tau0).max())
    np.testing.assert_allclose(qp.torques(inp, x)[6:], tau, atol=1e-6 * np.abs(tau).max())


def test_torque_bounds_keep_room_for_the_feedback(talos):
    """With the PD torque p the drive adds (``IdQpInput.tau_offset``), the QP's torques are
    within [max(-L, -L - p), min(L, L - p)]: both tau and tau + p within the limit L, on a
    tick whose unbounded torques exceed L; dynamics, contact and cones hold (RNEA)."""
    model, q0, feet, legs = talos
    params = IdQpParams()
    q, v, data, inp = make_input(model, q0, feet, seed=7)
    free = IdQp(model.nv, make_backend("daqp"), params, legs)
    tau0 = free.torques(inp, free.solve(inp)[0])[6:]
    limit = np.maximum(0.8 * np.abs(tau0), 2.0)
    rng = np.random.default_rng(1)
    offset = 0.3 * limit * rng.uniform(-1.0, 1.0, limit.size)
    inp.tau_offset = offset
    qp = IdQp(model.nv, make_backend("daqp"), params, legs, limit)
    x, res = qp.solve(inp)
    assert res.status == "solved" and qp.contact_relaxed == 0
    tau = check_solution(model, q, v, data, inp, x, params, feet)[6:]
    eps = 1e-6 * np.abs(tau0).max()
    assert np.all(np.abs(tau) <= limit + eps)
    assert np.all(np.abs(tau + offset) <= limit + eps)
    # the room is used: some joint ends on the shrunk side of its bound
    assert np.any(np.abs(tau + offset) >= limit - eps)


@pytest.mark.parametrize("backend", ["daqp", "osqp", "qpsolvers:proxqp"])
def test_contact_gives_way_when_no_torque_within_the_bounds_meets_it(talos, backend):
    """Limits no torque can meet together with the contacts (joint torques of 0.05 N m: the
    contact wrenches that give the soles their accelerations leave the friction pyramid of
    mu = 0.01). The torque bounds stay (they are never dropped): the tick is solved again
    with the contact accelerations soft, the floating-base equations (RNEA) and the cones
    hold, every torque is within its bound, the soles' accelerations are off their targets,
    and the tick is counted."""
    model, q0, feet, legs = talos
    q, v, data, inp = make_input(model, q0, feet, seed=7)
    params = IdQpParams(mu=0.01)
    limit = np.full(model.nv - 6, 0.05)
    qp = IdQp(model.nv, make_backend(backend), params, legs, limit)
    x, res = qp.solve(inp)
    assert res.status == "solved" and qp.failures == 0 and qp.contact_relaxed == 1
    # first-order and interior-point back ends: tolerances relative to rows of 100s of N m
    tol = 1e-6 if backend == "daqp" else 3e-5
    tau = check_solution(model, q, v, data, inp, x, params, feet, tol, contact=False)[6:]
    assert np.all(np.abs(tau) <= limit + (1e-6 if backend == "daqp" else 1e-2))
    acc = sole_accelerations(model, q, v, x[: model.nv], feet)
    miss = max(np.abs(acc[i] - inp.a_des[i]).max() for i in range(2))
    assert miss > 1e-3
    # the slacks are the soles' misses (J qdd + J' v - a_des = s)
    s = qp.last_slack
    atol = 1e-6 if backend == "daqp" else 1e-3
    np.testing.assert_allclose(np.concatenate(acc) - np.concatenate(inp.a_des), s, atol=atol)
    # the next tick, whose bounds leave room, is solved with hard contact again
    qp.tau_limit[:] = 1e4
    x, res = qp.solve(inp)
    assert res.status == "solved" and qp.contact_relaxed == 1
    check_solution(model, q, v, data, inp, x, params, feet, tol)

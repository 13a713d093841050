"""Where the IK's arm swing comes from: the arms at their acceleration limit against the legs at
their velocity limits, and the arm accelerations the arm motors can give.

For each scenario the loop's IK replays the loop's (filtered) plan kinematically, as ``heeltoe
torques`` does (:func:`sim.cli.torques.scenario_replay`). From 0.5 s on it counts the ticks in
which some leg joint moves at its velocity limit (``WholeBodyIk.v_max``) and those in which
some arm joint changes its velocity by its acceleration limit (``JointSetup.acc_limit``), and
how many of the latter lie within 20 ms of the former. Per joint of the left arm it prints the
largest acceleration of the replay (10 ms average) beside the acceleration its motor can give
at the reference posture, (effort limit - |gravity torque|) / M_jj (Pinocchio's CRBA). Last,
the share of the ticks in which the replayed motion itself needs more than some arm motor's
limit: the arm rows of M qdd + h (RNEA on the replay's q, v and 10 ms averaged qdd), exact
whatever the contact wrenches, since the feet's Jacobians have no arm columns.

Then the same replay twice more, as the IK makes it and with the arm joints held at their
posture (``[controller.ik] locked_joints``: the robot's and every arm joint): the IK's largest
CoM error against the plan, the base's largest tilt (roll or pitch against upright), and the
whole-body centroidal angular momentum (Pinocchio, about the CoM): its largest size and the
95th percentile of its rate (10 ms average) per axis. What the arms do for the IK: without
them the trunk meets the plan's CoM instead, and turns.

    python -W ignore benchmarks/arm_swing.py [NAME ...]   (default: talos_heeltoe talos_fast_hold)
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import pinocchio as pin
from scipy.ndimage import binary_dilation, uniform_filter1d

import models
import scenarios
from control.dynamics_filter import ReplayResult
from sim.cli.torques import scenario_replay
from sim.torque_stats import at_limit

SKIP_S = 0.5
NEAR_S = 0.02
SMOOTH_S = 0.01


def report(name: str) -> str:
    _sc, robot, sim, res = scenario_replay(str(scenarios.path(name)))
    ik = sim.controller.ik
    pm = sim.pin_model
    names = tuple(pm.names[2:])
    iv = np.array([pm.joints[j].idx_v for j in range(2, pm.njoints)])
    groups = np.array([robot.joint_group(n) for n in names])
    legs, arms = iv[groups == "legs"], iv[groups == "arms"]
    acc = sim.controller.joints.acc_limit  # (n,) in names' order
    k0 = int(round(SKIP_S / sim.dt))
    v = res.v[k0:]
    dv = np.abs(np.diff(res.v, axis=0))[k0 - 1 :]
    leg_at_v = (np.abs(v[:, legs]) >= ik.v_max[legs] - 1e-6).any(axis=1)
    arm_acc = acc[groups == "arms"]
    arm_at_a = (dv[:, arms] >= arm_acc * sim.dt - 1e-6).any(axis=1)
    near = binary_dilation(leg_at_v, iterations=int(round(NEAR_S / sim.dt)))
    lines = [
        f"{name}: {v.shape[0]} ticks from {SKIP_S} s",
        f"  a leg joint at its velocity limit: {100 * leg_at_v.mean():.1f} % of the ticks",
        f"  an arm joint at its acceleration limit: {100 * arm_at_a.mean():.1f} % of the ticks, "
        f"{100 * (arm_at_a & near).sum() / max(arm_at_a.sum(), 1):.0f} % of them within "
        f"{1000 * NEAR_S:.0f} ms of a leg at its velocity limit",
        "  left arm: largest replay acceleration / what its motor gives at the posture (rad/s^2)",
    ]
    data = pm.createData()
    q_ref = models.reference_configuration(robot, pm)
    M = pin.crba(pm, data, q_ref)
    g = pin.computeGeneralizedGravity(pm, data, q_ref)
    qdd = uniform_filter1d(
        np.gradient(res.v, sim.dt, axis=0), int(round(SMOOTH_S / sim.dt)), axis=0
    )
    for j, n in enumerate(names):
        if groups[j] != "arms" or "left" not in n or "gripper" in n:
            continue
        i = iv[j]
        feasible = (pm.effortLimit[i] - abs(g[i])) / M[i, i]
        peak = np.abs(qdd[k0:, i]).max()
        lines.append(
            f"    {n:18s} {peak:6.1f} / {feasible:6.1f}  (limit {pm.effortLimit[i]:5.1f} N m, "
            f"IK limit {acc[j]:.0f})"
        )
    # the arm torques of the replayed motion itself: the arm rows of M qdd + h (RNEA), which
    # the feet's contact wrenches do not enter (their Jacobians have no arm columns)
    rows = zip(res.q[k0:], res.v[k0:], qdd[k0:], strict=True)
    tau = np.array([pin.rnea(pm, data, q, vk, a) for q, vk, a in rows])
    over = at_limit(tau, np.asarray(pm.effortLimit), arms)
    lines.append(
        f"  the replayed motion needs more than an arm motor's limit in {100 * over.mean():.1f} %"
        " of the ticks (RNEA, arm rows)"
    )
    held = (*robot.ik_locked, *(n for n in names if robot.joint_group(n) == "arms"))
    for label, replayed in (
        ("arms free", res),
        ("arms held", held_replay(sim, robot, held)),
    ):
        lines.append(f"  {label}: {momentum_text(pm, sim, replayed, k0)}")
    return "\n".join(lines)


def held_replay(sim, robot, locked: tuple[str, ...]) -> ReplayResult:
    """The replay of ``sim``'s plan by the loop's IK (:func:`control.joints.robot_ik`, the
    controller's parameters) with the joints ``locked`` held at their posture (its
    ``[controller.ik] locked_joints``)."""
    from control.dynamics_filter import replay
    from control.joints import robot_ik

    params = sim.controller.params
    params = replace(params, ik=replace(params.ik, locked_joints=tuple(dict.fromkeys(locked))))
    q_ref = models.reference_configuration(robot, sim.pin_model)
    return replay(robot_ik(sim.pin_model, robot, q_ref, sim.dt, params), sim.plan, sim.dt)


def momentum_text(pm: pin.Model, sim, res: ReplayResult, k0: int) -> str:
    """The IK's largest CoM error, the base's largest tilt and the centroidal angular
    momentum's size and rate of replay ``res`` from tick ``k0`` on."""
    data = pm.createData()
    err = np.abs(sim.plan.evaluate(res.t)["com"] - res.com)[k0:].max(axis=0)
    ang = np.array([pin.computeCentroidalMomentum(pm, data, q, v).angular for q, v in
                    zip(res.q, res.v, strict=True)])  # fmt: skip
    rate = uniform_filter1d(np.gradient(ang, sim.dt, axis=0), int(round(SMOOTH_S / sim.dt)), axis=0)
    # the base's z axis against the vertical: its roll and pitch together
    quat = res.q[k0:, 3:7]  # x, y, z, w (Pinocchio)
    up = 1.0 - 2.0 * (quat[:, 0] ** 2 + quat[:, 1] ** 2)
    tilt = np.degrees(np.arccos(np.clip(up, -1.0, 1.0))).max()
    size = np.abs(ang[k0:]).max(axis=0)
    p95 = np.percentile(np.abs(rate[k0:]), 95, axis=0)
    return (
        f"CoM error up to {1e3 * err.max():.1f} mm, base tilt up to {tilt:.1f} deg, angular "
        f"momentum up to {size[0]:.1f} / {size[1]:.1f} / {size[2]:.1f} N m s (x / y / z), its "
        f"rate {p95[0]:.0f} / {p95[1]:.0f} / {p95[2]:.0f} N m at the 95th percentile"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", default=["talos_heeltoe", "talos_fast_hold"])
    for name in ap.parse_args().names:
        print(report(name))


if __name__ == "__main__":
    main()

"""Cost of one simulation tick with the curved-sole Talos, and of the per-tick conversions.

Run: ``python benchmarks/bench_sim.py [--ticks 3000]``

Talos stands under a PD hold of ``half_sitting`` (both feet flat, about 8-12 sole contacts).
Prints the median and 99th percentile (microseconds) of:

1. ``mj_step`` with the curved soles (three convex pieces per foot, ``sim.mjmodel``), for the
   clothoid and the circular sole;
2. baseline in the same process: ``mj_step`` of the same robot whose soles are a single box
   per foot (plane-box contact only); prints the ratio curved / box;
3. ``JointMap.mj_to_pin`` + ``tau_to_ctrl`` (the state/torque conversion of every tick), and
   ``ContactMeasure.from_contacts`` / ``from_ft`` / ``from_body_wrenches`` (measured ZMP and
   weight ratio).

The machine is shared: run it when the load average is low (``uptime``); it prints the load.
"""

from __future__ import annotations

import argparse
import os
import time

import mujoco
import numpy as np

import models
from sim.contact import ContactMeasure
from sim.convert import JointMap
from sim.mjmodel import SOLE_PARTS, build_spec, sole_part_geom_name


def _stats(samples: list[float]) -> str:
    a = np.array(samples) * 1e6
    return f"median {np.median(a):7.1f} us   p99 {np.percentile(a, 99):7.1f} us"


def _box_sole_model(robot, sole) -> mujoco.MjModel:
    """Same robot, each sole's collision pieces replaced by one box of the sole's extent."""
    spec = build_spec(robot, sole)
    for f in robot.feet:
        for part in SOLE_PARTS:
            spec.delete(spec.geom(sole_part_geom_name(f.side, part)))
        x0, x1 = sole.contact_point(np.array([sole.d_min, sole.d_max]))[:, 0]
        g = spec.body(f.sole_link).add_geom(
            name=sole_part_geom_name(f.side, "flat"),
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[(x1 - x0) / 2, sole.width / 2, robot.sole_thickness_m / 2],
            pos=robot.sole_offset_array() + [(x0 + x1) / 2, 0.0, robot.sole_thickness_m / 2],
        )
        g.contype, g.conaffinity, g.density = 1, 0, 0.0
    return spec.compile()


def _stand(model, robot, pm, ticks: int, measure: bool = False) -> dict[str, list[float]]:
    jm = JointMap(model, pm)
    q0 = models.reference_configuration(robot, pm)
    d = mujoco.MjData(model)
    d.qpos[:], d.qvel[:] = jm.pin_to_mj(q0, np.zeros(pm.nv))
    kp = np.array([1000.0 if n.startswith("leg") else 300.0 for n in jm.joint_names])
    kp[["gripper" in n for n in jm.joint_names]] = 1.0
    kd = kp / 100.0
    cm = ContactMeasure(model, robot)
    out: dict[str, list[float]] = {
        "step": [],
        "convert": [],
        "contacts": [],
        "ft": [],
        "body": [],
        "ncon": [],
    }
    for _ in range(ticks):
        t0 = time.perf_counter()
        q, v = jm.mj_to_pin(d.qpos, d.qvel)
        ctrl = jm.tau_to_ctrl(kp * (q0[7:] - q[7:]) - kd * v[6:])
        t1 = time.perf_counter()
        d.ctrl[:] = ctrl
        mujoco.mj_step(model, d)
        t2 = time.perf_counter()
        out["convert"].append(t1 - t0)
        out["step"].append(t2 - t1)
        out["ncon"].append(d.ncon)
        if measure:
            t3 = time.perf_counter()
            cm.from_contacts(d)
            t4 = time.perf_counter()
            cm.from_ft(d)
            t5 = time.perf_counter()
            cm.from_body_wrenches(d)
            t6 = time.perf_counter()
            out["contacts"].append(t4 - t3)
            out["ft"].append(t5 - t4)
            out["body"].append(t6 - t5)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=3000)
    args = ap.parse_args()
    robot = models.get_robot("talos")
    pm = models.build_pinocchio(robot)
    print(f"Talos standing, {args.ticks} ticks of 1 ms per case; load average {os.getloadavg()}")
    base = _stand(_box_sole_model(robot, robot.default_sole("clothoid")), robot, pm, args.ticks)
    print(
        f"mj_step, box soles (baseline)   {_stats(base['step'])}   "
        f"contacts {np.median(base['ncon']):.0f}"
    )
    for kind in ("clothoid", "circular"):
        model = build_spec(robot, robot.default_sole(kind)).compile()
        r = _stand(model, robot, pm, args.ticks, measure=(kind == "clothoid"))
        ratio = np.median(r["step"]) / np.median(base["step"])
        print(
            f"mj_step, {kind:8s} soles         {_stats(r['step'])}   "
            f"contacts {np.median(r['ncon']):.0f}   ratio to box {ratio:.2f}"
        )
        if kind == "clothoid":
            print(f"mj_to_pin + tau_to_ctrl          {_stats(r['convert'])}")
            print(f"ContactMeasure.from_contacts     {_stats(r['contacts'])}")
            print(f"ContactMeasure.from_ft           {_stats(r['ft'])}")
            print(f"ContactMeasure.from_body_wrenches {_stats(r['body'])}")


if __name__ == "__main__":
    main()

"""Real MuJoCo runs for the logging tests: Talos standing under a PD hold.

No run loop is needed: the robot is put in its reference posture on the ground and held by
joint PD plus gravity compensation; each tick's :class:`TickRecord` is filled from the
simulated state (measured contact from MuJoCo's contact forces via ``sim.contact``), and the
reference is the standing posture itself. The records and the exact states are kept, so a
test can compare what was logged with what was written.
"""

from __future__ import annotations

import math
import types
from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import models
from models.pinocchio_model import build_pinocchio, reference_configuration
from planner.scenario import load_scenario
from sim.contact import ContactMeasure
from sim.convert import JointMap
from sim.log.mcap_log import McapLogger, WriterProcess
from sim.mjmodel import build_mujoco_model
from sim.record import TickRecord

ROOT = Path(__file__).resolve().parent.parent
#: The scenario whose robot and sole the standing runs use (replay rebuilds the model from it).
SCENARIO_PATH = ROOT / "scenarios" / "talos_short.toml"

KP, KD = 3000.0, 30.0


@cache
def talos():
    """(robot, sole, MjModel, pinocchio Model) of the scenario at :data:`SCENARIO_PATH`."""
    sc = load_scenario(SCENARIO_PATH)
    robot = models.get_robot(sc.robot["name"])
    sole = sc.sole
    mj_model = build_mujoco_model(robot, sole)
    pin_model = build_pinocchio(robot)
    return robot, sole, mj_model, pin_model


@dataclass
class StandingRun:
    records: list[TickRecord] = field(default_factory=list)
    #: exact state after each tick's logging call: (time, qpos, qvel, xpos, xquat)
    states: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = field(
        default_factory=list
    )
    joint_names: list[str] = field(default_factory=list)
    mj_model: mujoco.MjModel | None = None


def _sole_pitch(data: mujoco.MjData, site: int) -> float:
    R = data.site_xmat[site].reshape(3, 3)
    return math.atan2(-R[2, 0], R[2, 2])


def _to_foot(p: np.ndarray, origin: np.ndarray, R: np.ndarray) -> np.ndarray:
    return R.T @ (p - origin)


#: A push of the standing robot: (first tick, last tick + 1, force on the base (3,) N, world).
Push = tuple[int, int, tuple[float, float, float]]


def standing_ticks(
    n_ticks: int, push: Push | None = None
) -> Iterator[tuple[TickRecord, mujoco.MjData]]:
    """Simulate ``n_ticks`` ms of standing; yield each tick's record and the live MjData.

    ``push``: a force applied to the base body (MuJoCo ``xfrc_applied`` at its origin) during
    a range of ticks, recorded as the run loop records a push.
    The caller may log the tick before the generator steps MuJoCo (on the next ``next``).
    """
    robot, _sole, m, pm = talos()
    d = mujoco.MjData(m)
    jm = JointMap(m, pm)
    q0 = reference_configuration(robot, pm)
    qpos0, _ = jm.pin_to_mj(q0, np.zeros(pm.nv))
    d.qpos[:] = qpos0
    mujoco.mj_forward(m, d)
    contact = ContactMeasure(m, robot)
    sites = {s: m.site(f"{s}_sole_frame").id for s in ("right", "left")}
    feet0 = {
        s: (d.site_xpos[sites[s]].copy(), d.site_xmat[sites[s]].reshape(3, 3).copy()) for s in sites
    }
    qj0 = jm.joint_positions_mj(qpos0)
    com0 = d.subtree_com[1].copy()
    zero = np.zeros(3)
    # The standing reference: CoM over its start, each foot's ZMP under its ankle, 50/50.
    ref = dict(
        t=0.0, phase="D", com=com0, com_vel=zero, com_acc=zero,
        zmp=np.array([com0[0], com0[1], 0.0]),
        zmp_r=np.array([feet0["right"][0][0], feet0["right"][0][1], 0.0]),
        zmp_l=np.array([feet0["left"][0][0], feet0["left"][0][1], 0.0]),
        w_r=0.5, w_l=0.5,
        foot_r_pos=feet0["right"][0], foot_r_rot=feet0["right"][1], foot_r_vel=zero,
        foot_r_angvel=zero, foot_l_pos=feet0["left"][0], foot_l_rot=feet0["left"][1],
        foot_l_vel=zero, foot_l_angvel=zero, pitch_r=0.0, pitch_l=0.0,
        contact_r=True, contact_l=True,
    )  # fmt: skip
    lo, hi = m.actuator_ctrlrange[jm.ctrl_index, 0], m.actuator_ctrlrange[jm.ctrl_index, 1]
    tau_prev = np.zeros(jm.n_joints)
    for k in range(n_ticks):
        mujoco.mj_forward(m, d)  # kinematics and contacts of the current state
        mujoco.mj_subtreeVel(m, d)
        meas = contact.from_contacts(d)
        q = jm.joint_positions_mj(d.qpos).copy()
        qd = jm.joint_velocities_mj(d.qvel).copy()
        tau_des = d.qfrc_bias[jm.mj_dadr].copy()
        tau = np.clip(tau_des + KP * (qj0 - q) - KD * qd, lo, hi)
        sample = types.SimpleNamespace(**{**ref, "t": float(d.time)})
        force = np.zeros(3)
        if push is not None and push[0] <= k < push[1]:
            force = np.array(push[2], dtype=float)
        d.xfrc_applied[1, :3] = force
        rec = TickRecord(
            t=float(d.time),
            ref=sample,
            zmp_r_meas=meas["right"].zmp,
            zmp_l_meas=meas["left"].zmp,
            zmp_r_meas_foot=_to_foot(meas["right"].zmp, *feet0["right"]),
            zmp_l_meas_foot=_to_foot(meas["left"].zmp, *feet0["left"]),
            zmp_r_ref_foot=_to_foot(sample.zmp_r, *feet0["right"]),
            zmp_l_ref_foot=_to_foot(sample.zmp_l, *feet0["left"]),
            w_r_meas=meas["right"].weight_ratio,
            w_l_meas=meas["left"].weight_ratio,
            contact_r_meas=meas["right"].in_contact,
            contact_l_meas=meas["left"].in_contact,
            com_meas=d.subtree_com[1].copy(),
            com_vel_meas=d.subtree_linvel[1].copy(),
            base_pos=d.qpos[0:3].copy(),
            base_quat=d.qpos[3:7].copy(),
            base_angvel=d.qvel[3:6].copy(),
            pitch_r_meas=_sole_pitch(d, sites["right"]),
            pitch_l_meas=_sole_pitch(d, sites["left"]),
            q=q,
            qd=qd,
            tau_des=tau_des,
            tau_applied=tau_prev.copy(),
            qp_status="solved" if k % 97 else "infeasible",
            qp_solve_time_s=1e-5 * (1 + k % 7),
            push_force=force,
            push_point=d.xpos[1].copy() if force.any() else np.zeros(3),
        )
        yield rec, d
        d.ctrl[:] = jm.tau_to_ctrl(tau_prev)  # applied one tick late, like the run loop
        tau_prev = tau
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    yield None, d  # the final state


def stand(
    path: str | Path,
    n_ticks: int,
    *,
    rate_hz: float = 100.0,
    raise_at: int | None = None,
    exc: BaseException | None = None,
    push: Push | None = None,
    process: WriterProcess | None = None,
    pace: Any = None,
) -> StandingRun:
    """Simulate ``n_ticks`` ms of standing (pushed by ``push``) and log them to ``path``
    (None: only to the live view whose ``process`` and ``pace`` are given).

    ``raise_at``: raise ``exc`` inside the ``with McapLogger`` block at that tick (the
    logger's context manager must then leave a complete file).
    """
    robot, _sole, m, pm = talos()
    out = StandingRun(joint_names=list(JointMap(m, pm).joint_names), mj_model=m)

    def keep(d: mujoco.MjData) -> None:
        out.states.append(
            (float(d.time), d.qpos.copy(), d.qvel.copy(), d.xpos.copy(), d.xquat.copy())
        )

    with McapLogger(
        path,
        mj_model=m,
        scenario_text=SCENARIO_PATH.read_text(),
        scenario_path=str(SCENARIO_PATH),
        plan=None,
        joint_names=out.joint_names,
        rate_hz=rate_hz,
        metadata={"robot": robot.name, "qp_backend": "none"},
        process=process,
        pace=pace,
    ) as log:
        log.add_metadata("controller", {"kp": KP, "kd": KD, "joints": out.joint_names[:2]})
        for k, (rec, d) in enumerate(standing_ticks(n_ticks, push)):
            if raise_at is not None and k == raise_at:
                raise exc if exc is not None else RuntimeError("test: failure in the middle")
            keep(d)
            if rec is None:
                break
            log.tick(rec, d)
            out.records.append(rec)
        log.close({"ended": "completed", "fell": False, "duration_s": float(d.time)})
    return out


def stand_old_format(path: str | Path, n_ticks: int, rate_hz: float = 100.0) -> StandingRun:
    """Simulate ``n_ticks`` ms of standing and log them in the layout written before the SDK.

    That layout, written here with the ``mcap`` library's writer: every channel JSON with a
    JSON schema (only the schema names matter to the readers); ``/tf`` as JSON
    ``foxglove.FrameTransforms``; ``/sim/state`` with its time named ``t``; ``/ts`` without
    the push fields; ``/scene`` a JSON ``foxglove.SceneUpdate`` (the ground only here);
    metadata ``scenario``, ``versions``, ``git``, ``run`` and ``summary``.
    """
    import json

    from mcap.writer import CompressionType, Writer

    from sim.log.mcap_log import ADDED_FIELDS, body_names
    from sim.log.mcap_writer import (
        SCENE_TOPIC,
        STATE_TOPIC,
        TF_TOPIC,
        TS_TOPIC,
        _TopicFormatter,
        record_row,
        ts_fields,
    )

    robot, _sole, m, pm = talos()
    out = StandingRun(joint_names=list(JointMap(m, pm).joint_names), mj_model=m)
    names = body_names(m)
    old_fields = [f for f in ts_fields(len(out.joint_names))[TS_TOPIC] if f.key not in ADDED_FIELDS]
    fmt = _TopicFormatter(old_fields, 0)  # the added fields come last in the row
    kd = mujoco.MjData(m)
    run = {
        "joint_names": out.joint_names,
        "body_names": names,
        "rate_hz": rate_hz,
        "timestep_s": float(m.opt.timestep),
        "nq": m.nq,
        "nv": m.nv,
        "scenario_path": str(SCENARIO_PATH),
        "robot": robot.name,
        "qp_backend": "none",
    }
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        w.start(profile="", library="heeltoe")
        w.add_metadata("scenario", {"path": str(SCENARIO_PATH), "text": SCENARIO_PATH.read_text()})
        w.add_metadata("versions", {"mujoco": mujoco.__version__, "heeltoe": "0.1.0"})
        w.add_metadata("git", {"commit": "unavailable"})
        w.add_metadata("run", {k: json.dumps(v) for k, v in run.items()})

        def channel(topic: str, title: str) -> int:
            schema = json.dumps({"title": title, "type": "object"}).encode()
            return w.register_channel(topic, "json", w.register_schema(title, "jsonschema", schema))

        ts_ch, tf_ch = (
            channel(TS_TOPIC, "heeltoe.TickSample"),
            channel(TF_TOPIC, "foxglove.FrameTransforms"),
        )
        st_ch, sc_ch = (
            channel(STATE_TOPIC, "heeltoe.SimState"),
            channel(SCENE_TOPIC, "foxglove.SceneUpdate"),
        )
        ground = {
            "timestamp": {"sec": 0, "nsec": 0},
            "frame_id": "world",
            "id": "ground",
            "frame_locked": False,
            "cubes": [
                {
                    "pose": {
                        "position": {"x": 0, "y": 0, "z": 0},
                        "orientation": {"x": 0, "y": 0, "z": 0, "w": 1},
                    },
                    "size": {"x": 4, "y": 4, "z": 0.01},
                    "color": {"r": 0.5, "g": 0.5, "b": 0.5, "a": 1},
                }
            ],
        }
        w.add_message(sc_ch, 0, json.dumps({"deletions": [], "entities": [ground]}).encode(), 0)
        last_k = -1
        for rec, d in standing_ticks(n_ticks):
            t_ns = round(float(d.time) * 1e9)
            out.states.append(
                (float(d.time), d.qpos.copy(), d.qvel.copy(), d.xpos.copy(), d.xquat.copy())
            )
            if rec is not None:
                w.add_message(
                    ts_ch, round(rec.t * 1e9), fmt(record_row(rec)).encode(), round(rec.t * 1e9)
                )
                out.records.append(rec)
            k = int(np.floor(float(d.time) * rate_hz + 1e-6))
            if k > last_k or rec is None:
                last_k = k
                kd.qpos[:] = d.qpos
                mujoco.mj_kinematics(m, kd)
                sec, nsec = divmod(t_ns, 1_000_000_000)
                tfs = [
                    {
                        "timestamp": {"sec": sec, "nsec": nsec},
                        "parent_frame_id": "world",
                        "child_frame_id": name,
                        "translation": dict(zip("xyz", p, strict=True)),
                        "rotation": dict(zip("wxyz", q, strict=True)),
                    }
                    for name, p, q in zip(
                        names, kd.xpos[1:].tolist(), kd.xquat[1:].tolist(), strict=True
                    )
                ]
                w.add_message(tf_ch, t_ns, json.dumps({"transforms": tfs}).encode(), t_ns)
                state = {"t": float(d.time), "qpos": d.qpos.tolist(), "qvel": d.qvel.tolist()}
                w.add_message(st_ch, t_ns, json.dumps(state).encode(), t_ns)
        summary = {
            "ended": "completed",
            "fell": False,
            "duration_s": float(d.time),
            "log_ticks": len(out.records),
        }
        w.add_metadata("summary", {k: json.dumps(v) for k, v in summary.items()})
        w.finish()
    return out


@cache
def walk_log() -> tuple[Path, dict]:
    """``heeltoe run scenarios/talos_short.toml --log``, once per test session: (log, summary)."""
    import atexit
    import shutil
    import tempfile

    from sim.run import run_scenario

    tmp = Path(tempfile.mkdtemp(prefix="heeltoe-walk-log-"))
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    path = tmp / "walk.mcap"
    summary = run_scenario(str(SCENARIO_PATH), log=str(path), progress=False)
    return path, summary


# --------------------------------------------------------------------------- schema check
_JSON_TYPES = {
    "object": dict,
    "array": list,
    "string": str,
    "boolean": bool,
    "null": type(None),
}


def _is_type(value, name: str) -> bool:
    if name == "integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if name == "number":
        return isinstance(value, int | float) and not isinstance(value, bool)
    return isinstance(value, _JSON_TYPES[name])


def schema_errors(doc, schema: dict, where: str = "$") -> list[str]:
    """Errors of ``doc`` against the JSON-schema subset our schemas use (type, properties,
    required, additionalProperties false, items, minItems/maxItems, enum, const, oneOf,
    minimum/maximum, and ``"nullable": true`` admitting null). Cross-checked against the
    ``jsonschema`` package where installed."""
    errs: list[str] = []
    if doc is None and schema.get("nullable") is True:  # our marker: null = not measured
        return []
    if "type" in schema:
        types_ = schema["type"] if isinstance(schema["type"], list) else [schema["type"]]
        if not any(_is_type(doc, t) for t in types_):
            return [f"{where}: {type(doc).__name__} is not {schema['type']}"]
    if "const" in schema and doc != schema["const"]:
        errs.append(f"{where}: {doc!r} != const {schema['const']!r}")
    if "enum" in schema and doc not in schema["enum"]:
        errs.append(f"{where}: {doc!r} not in {schema['enum']}")
    if "oneOf" in schema:
        n_ok = sum(not schema_errors(doc, s, where) for s in schema["oneOf"])
        if n_ok != 1:
            errs.append(f"{where}: matches {n_ok} of oneOf")
    if isinstance(doc, int | float) and not isinstance(doc, bool):
        if "minimum" in schema and doc < schema["minimum"]:
            errs.append(f"{where}: {doc} < minimum {schema['minimum']}")
        if "maximum" in schema and doc > schema["maximum"]:
            errs.append(f"{where}: {doc} > maximum {schema['maximum']}")
    if isinstance(doc, dict):
        props = schema.get("properties", {})
        errs += [f"{where}: missing {k!r}" for k in schema.get("required", []) if k not in doc]
        if schema.get("additionalProperties") is False:
            errs += [f"{where}: unexpected {k!r}" for k in doc if k not in props]
        for k, v in doc.items():
            if k in props:
                errs += schema_errors(v, props[k], f"{where}.{k}")
    if isinstance(doc, list):
        if "minItems" in schema and len(doc) < schema["minItems"]:
            errs.append(f"{where}: {len(doc)} items < {schema['minItems']}")
        if "maxItems" in schema and len(doc) > schema["maxItems"]:
            errs.append(f"{where}: {len(doc)} items > {schema['maxItems']}")
        if "items" in schema:
            for i, v in enumerate(doc):
                errs += schema_errors(v, schema["items"], f"{where}[{i}]")
    return errs


_FOXGLOVE_TYPES = ("boolean", "string", "number", "integer", "object", "array")


def foxglove_schema_errors(schema: dict, where: str = "$") -> list[str]:
    """What Foxglove's JSON-schema parser (which turns a channel's schema into datatypes)
    refuses: an object whose every property has ONE type name among boolean, string (no
    contentEncoding but base64), number, integer, object, array, or a oneOf of numeric
    consts; arrays of those but not of arrays; the root an object. Written from reading
    foxglove/studio's packages/mcap-support/src/parseJsonSchema.ts."""
    if schema.get("type") != "object":
        return [f"{where}: expected type object, got {schema.get('type')!r}"]
    errs = []
    for name, prop in schema.get("properties", {}).items():
        at = f"{where}.{name}"
        if isinstance(prop.get("oneOf"), list):
            if not all(isinstance(alt.get("const"), int | float) for alt in prop["oneOf"]):
                errs.append(f"{at}: oneOf alternatives must be numeric consts")
            continue
        kind = prop.get("type")
        if kind not in _FOXGLOVE_TYPES:
            errs.append(f"{at}: unsupported type {kind!r}")
        elif kind == "string" and prop.get("contentEncoding") not in (None, "base64"):
            errs.append(f"{at}: unsupported contentEncoding")
        elif kind == "object":
            errs += foxglove_schema_errors(prop, at)
        elif kind == "array":
            item = prop.get("items", {})
            ikind = item.get("type")
            if ikind == "object":
                errs += foxglove_schema_errors(item, at + "[]")
            elif ikind not in ("boolean", "string", "number", "integer"):
                errs.append(f"{at}[]: unsupported array item type {ikind!r}")
            elif ikind == "string" and "contentEncoding" in item:
                errs.append(f"{at}[]: contentEncoding on array items")
    return errs

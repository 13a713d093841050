"""The log layout and the writer process (``python -m sim.log.mcap_writer``).

:mod:`sim.log.mcap_log` holds the logger the run loop uses and the readers; this module holds
what the writer child needs (topics, fields, message formatting, the wire protocol and the
writer itself), and imports neither MuJoCo nor the planner, so the child starts fast.
Frames from the logger: a header ``(kind, payload bytes, log time ns)`` then the payload.

The child publishes every message through Foxglove's SDK: to an MCAP file (the SDK's writer)
and/or to the SDK's WebSocket server (the live view, ``--live-port``), the same channels on
both. ``/tf``, ``/scene`` and ``/scene/markers`` are the SDK's own message types (protobuf);
``/ts`` and ``/sim/state`` are JSON with a JSON schema on SDK channels.
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import struct
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import IO, TYPE_CHECKING, Any

import numpy as np
from foxglove.websocket import ServerListener

from sim.log import foxglove as fx
from sim.record import QP_STATUSES, TickRecord

if TYPE_CHECKING:
    from foxglove import Channel, Context, MCAPWriter, Schema
    from foxglove.messages import ArrowPrimitive
    from foxglove.websocket import ChannelView, Client, WebSocketServer

TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
#: The moving markers have their own topic: after a seek Foxglove shows only the LAST message
#: of each topic, so the static scene must be the only message on ``/scene``.
MARKERS_TOPIC = "/scene/markers"
STATE_TOPIC = "/sim/state"
#: The 1 kHz time series: one message per tick with every field (one message per tick, not
#: one per group, because the mcap writer costs ~40 us per message here).
TS_TOPIC = "/ts"

PHASES = ("D", "R", "L")
#: How a run ended (summary ``ended``); "aborted": the logger's owner died without closing it.
ENDINGS = ("completed", "fell", "error", "interrupted", "aborted")


# --------------------------------------------------------------------------- row layout
@dataclass(frozen=True)
class Field:
    """One field of a time-series message: ``size`` 1 is a scalar, otherwise an array.

    ``kind``: ``"f"`` float, ``"b"`` bool (JSON true/false), ``"e"`` one of ``choices``;
    ``exact``: a float written with its shortest round-trip repr instead of to 1e-9 (for
    values that thresholds are applied to, such as the reference weight).
    """

    key: str
    size: int = 1
    kind: str = "f"
    choices: tuple[str, ...] = ()
    unit: str = ""
    exact: bool = False


def _contact_fields() -> list[Field]:
    v3 = [
        ("zmp_ref", "reference total ZMP, world (m)"),
        ("zmp_r_ref", "reference right-foot ZMP, world (m)"),
        ("zmp_l_ref", "reference left-foot ZMP, world (m)"),
        ("zmp_r_meas", "measured right-foot ZMP, world (m)"),
        ("zmp_l_meas", "measured left-foot ZMP, world (m)"),
        ("zmp_r_ref_foot", "reference right ZMP in the reference right sole frame (m)"),
        ("zmp_l_ref_foot", "reference left ZMP in the reference left sole frame (m)"),
        ("zmp_r_meas_foot", "measured right ZMP in the measured right sole frame (m)"),
        ("zmp_l_meas_foot", "measured left ZMP in the measured left sole frame (m)"),
    ]
    out = [Field("t", unit="s"), Field("phase", kind="e", choices=PHASES)]
    out += [Field(k, 3, unit=u) for k, u in v3]
    out += [Field(k, unit="1", exact=True) for k in ("w_r_ref", "w_l_ref", "w_r_meas", "w_l_meas")]
    out += [
        Field(k, kind="b")
        for k in ("contact_r_ref", "contact_l_ref", "contact_r_meas", "contact_l_meas")
    ]
    out += [
        Field(k, unit="rad") for k in ("pitch_r_ref", "pitch_l_ref", "pitch_r_meas", "pitch_l_meas")
    ]
    return out


def _body_fields() -> list[Field]:
    return [
        Field("com_ref", 3, unit="m"),
        Field("com_vel_ref", 3, unit="m/s"),
        Field("com_meas", 3, unit="m"),
        Field("com_vel_meas", 3, unit="m/s"),
        Field("base_pos", 3, unit="m"),
        Field("base_quat", 4, unit="w x y z"),
        Field("base_angvel", 3, unit="rad/s, base body frame"),
        Field("foot_r_pos_ref", 3, unit="m"),
        Field("foot_l_pos_ref", 3, unit="m"),
    ]


def _added_fields() -> list[Field]:
    """The fields added after the first logs (``sim.log.mcap_log.ADDED_FIELDS``): last in
    the row."""
    return [
        Field("push_force", 3, unit="N, world frame; zeros when no push acts"),
        Field("push_point", 3, unit="m, world frame: the pushed body's origin"),
        Field("ik_bounded", kind="b"),
    ]


def _joint_fields(n_joints: int) -> list[Field]:
    return [
        Field("q", n_joints, unit="rad"),
        Field("qd", n_joints, unit="rad/s"),
        Field("tau_des", n_joints, unit="N m"),
        Field("tau_applied", n_joints, unit="N m"),
        Field("qp_status", kind="e", choices=QP_STATUSES),
        Field("qp_solve_time_s", unit="s"),
    ]


def ts_fields(n_joints: int) -> dict[str, list[Field]]:
    """The time-series topics and their fields, in row order."""
    return {
        TS_TOPIC: _contact_fields() + _body_fields() + _joint_fields(n_joints) + _added_fields()
    }


TS_SCHEMA_NAMES = {TS_TOPIC: "heeltoe.TickSample"}

_PHASE_CODE = {p: float(i) for i, p in enumerate(PHASES)}
_QP_CODE = {s: float(i) for i, s in enumerate(QP_STATUSES)}


def record_row(rec: TickRecord) -> np.ndarray:
    """Flatten a tick record into the float64 row of :func:`ts_fields` (all topics in order)."""
    r = rec.ref
    return np.concatenate(
        (
            (rec.t, _PHASE_CODE[r.phase]),
            r.zmp,
            r.zmp_r,
            r.zmp_l,
            rec.zmp_r_meas,
            rec.zmp_l_meas,
            rec.zmp_r_ref_foot,
            rec.zmp_l_ref_foot,
            rec.zmp_r_meas_foot,
            rec.zmp_l_meas_foot,
            (
                r.w_r,
                r.w_l,
                rec.w_r_meas,
                rec.w_l_meas,
                r.contact_r,
                r.contact_l,
                rec.contact_r_meas,
                rec.contact_l_meas,
                r.pitch_r,
                r.pitch_l,
                rec.pitch_r_meas,
                rec.pitch_l_meas,
            ),
            r.com,
            r.com_vel,
            rec.com_meas,
            rec.com_vel_meas,
            rec.base_pos,
            rec.base_quat,
            rec.base_angvel,
            r.foot_r_pos,
            r.foot_l_pos,
            rec.q,
            rec.qd,
            rec.tau_des,
            rec.tau_applied,
            (_QP_CODE[rec.qp_status], rec.qp_solve_time_s),
            rec.push_force,
            rec.push_point,
            (rec.ik_bounded,),
        ),
        dtype=np.float64,
    )


def ts_message_schema(topic: str, fields: Sequence[Field]) -> dict[str, Any]:
    """JSON schema of a time-series message.

    Numbers are ``"type": "number"`` with ``"nullable": true`` (null = not measured, e.g. the
    ZMP of an unloaded foot), not ``"type": ["number", "null"]``: Foxglove's JSON-schema
    parser accepts one type name per field and refuses the channel otherwise.
    """
    props: dict[str, Any] = {}
    for f in fields:
        if f.kind == "b":
            item: dict[str, Any] = {"type": "boolean"}
        elif f.kind == "e":
            item = {"type": "string", "enum": list(f.choices)}
        else:
            item = {"type": "number", "nullable": True}
        if f.size > 1:
            item = {"type": "array", "items": item, "minItems": f.size, "maxItems": f.size}
        if f.unit:
            item["description"] = f.unit
        props[f.key] = item
    return {
        "title": TS_SCHEMA_NAMES[topic],
        "type": "object",
        "properties": props,
        "required": [f.key for f in fields],
        "additionalProperties": False,
    }


#: ``/sim/state``; logs written before the SDK-based writer name the time ``t``.
SIM_STATE_SCHEMA = {
    "title": "heeltoe.SimState",
    "description": "Exact MuJoCo state: time (s), qpos (nq,), qvel (nv,)",
    "type": "object",
    "properties": {
        "time": {"type": "number"},
        "qpos": {"type": "array", "items": {"type": "number"}},
        "qvel": {"type": "array", "items": {"type": "number"}},
    },
    "required": ["time", "qpos", "qvel"],
    "additionalProperties": False,
}


#: Rows whose values are all below this magnitude are written as integer nano-units.
_FIXED_LIMIT = 1e9


class _TopicFormatter:
    """Formats one topic's slice of a row into compact JSON with ``%`` templates.

    Floats are written as integers of 1e-9 of their unit with an exponent (``-3163900e-9``,
    a valid JSON number): formatting integers costs half as much as formatting floats in
    CPython. A row holding a NaN/inf or a magnitude >= 1e9 is written with 9 significant
    digits instead, non-finite values as ``null``.
    """

    def __init__(self, fields: Sequence[Field], offset: int) -> None:
        fixed: list[str] = []
        floating: list[str] = []
        self.bools: list[int] = []
        self.enums: list[tuple[int, tuple[str, ...]]] = []
        self.exact: list[int] = []
        i = 0
        for f in fields:
            if f.kind == "b":
                self.bools.append(i)
                specs = ("%s", "%s")
            elif f.exact:
                if f.size != 1:
                    raise ValueError(f"field {f.key}: exact fields must be scalars")
                self.exact.append(i)
                specs = ("%s", "%s")
            elif f.kind == "e":
                self.enums.append((i, f.choices))
                specs = ('"%s"', '"%s"')
            else:
                specs = ("%de-9", "%.12g" if f.key == "t" else "%.9g")
            for parts, spec in zip((fixed, floating), specs, strict=True):
                if f.size == 1:
                    parts.append(f'"{f.key}":{spec}')
                else:
                    parts.append(f'"{f.key}":[' + ",".join([spec] * f.size) + "]")
            i += f.size
        self.fixed = "{" + ",".join(fixed) + "}"
        self.floating = "{" + ",".join(floating) + "}"
        self.start = offset
        self.stop = offset + i

    def __call__(self, row: np.ndarray) -> str:
        seg = row[self.start : self.stop]
        small = np.abs(seg) < _FIXED_LIMIT  # False for NaN
        if small.all():
            vals = np.rint(seg * 1e9).astype(np.int64).tolist()
            return self._fill(self.fixed, vals, 1_000_000_000, seg)
        if not np.isfinite(seg[~small]).any():  # only NaN/inf: null for them, fixed for the rest
            nano = np.rint(np.where(small, seg, 0.0) * 1e9).astype(np.int64)
            nano[~small] = _NULL_SENTINEL
            text = self._fill(self.fixed, nano.tolist(), 1_000_000_000, seg)
            return text.replace(_NULL_TEXT, "null")
        text = self._fill(self.floating, seg.tolist(), 1, seg)
        return _NONFINITE.sub("null", text)

    def _fill(self, template: str, vals: list[Any], scale: int, seg: np.ndarray) -> str:
        for i in self.exact:
            x = float(seg[i])
            vals[i] = repr(x) if math.isfinite(x) else "null"
        for i in self.bools:
            vals[i] = "true" if vals[i] else "false"
        for i, choices in self.enums:
            vals[i] = choices[round(vals[i] / scale)]
        return template % tuple(vals)


#: Stand-in integer for NaN in the fixed format, replaced by ``null`` in the text.
_NULL_SENTINEL = -(2**63) + 7
_NULL_TEXT = f"{_NULL_SENTINEL}e-9"
#: Non-finite numbers as ``%`` formatting (nan, inf) and json.dumps (NaN, Infinity) write them.
_NONFINITE = re.compile(r"(?<=[:\[,])(-?inf|nan|NaN|-?Infinity)")


# --------------------------------------------------------------------------- wire protocol
# Frames from the logger to the writer child: header (kind, payload bytes, log time ns).
_HEADER = struct.Struct("<BIq")
_SETUP, _ROW, _STATE, _RAW, _META, _FINISH = range(6)
#: The child's first line on its stdout: ``ready [PORT]``, or ``error MESSAGE`` (then it exits).
READY, FAILED = "ready", "error"
#: Exit code of a child that could not start its live server.
EXIT_NO_SERVER = 4
#: Scheduling niceness of the writer child: it must not preempt the control loop.
WRITER_NICENESS = 10


# --------------------------------------------------------------------------- the writer child
#: ``/scene`` markers: time-series key, colour, diameter (m); plus the CoM's ground projection.
MARKER_STYLES = (
    ("zmp_ref", fx.color(1.0, 1.0, 0.0), 0.03),
    ("zmp_r_ref", fx.color(1.0, 0.3, 0.3, 0.8), 0.02),
    ("zmp_l_ref", fx.color(0.3, 0.5, 1.0, 0.8), 0.02),
    ("zmp_r_meas", fx.color(0.8, 0.0, 0.0), 0.025),
    ("zmp_l_meas", fx.color(0.0, 0.1, 0.8), 0.025),
    ("com_ref", fx.color(0.2, 0.9, 0.2, 0.6), 0.05),
    ("com_meas", fx.color(0.0, 0.6, 0.0), 0.05),
)
COM_GROUND_STYLE = ("com_ground", fx.color(0.0, 0.6, 0.0, 0.5), 0.03)
#: The push arrow in ``/scene/markers``: its head at the pushed body's origin, along the force,
#: ``PUSH_M_PER_N`` metres per newton, clipped to ``PUSH_LENGTH_M``.
PUSH_COLOR = fx.color(1.0, 0.45, 0.0)
PUSH_M_PER_N = 0.004
PUSH_LENGTH_M = (0.1, 1.0)
#: The live server listens on the loopback interface only.
LIVE_HOST = "127.0.0.1"
#: How long the live server stays up after the last message, to send what it queued (s).
LIVE_LINGER_S = 0.3
#: zstd level of the file's chunks: level 1 is ~1.5x faster than the default (3) on these logs
#: for ~2 % more bytes (benchmarks/bench_log.py).
ZSTD_LEVEL = 1


def push_arrow(force: np.ndarray, point: np.ndarray) -> ArrowPrimitive | None:
    """The ``ArrowPrimitive`` of a push (None when the force is zero or not finite)."""
    n = float(np.linalg.norm(force))
    if not n > 0.0 or not math.isfinite(n) or not np.all(np.isfinite(point)):
        return None
    length = min(max(n * PUSH_M_PER_N, PUSH_LENGTH_M[0]), PUSH_LENGTH_M[1])
    return fx.arrow_to(point, force, length, PUSH_COLOR)


class _Topic:
    """One topic published on every sink: the MCAP file's context and the live server's."""

    def __init__(self, topic: str, sinks: _Sinks, schema: Schema, encoding: str) -> None:
        from foxglove import Channel

        def make(ctx: Context) -> Channel:
            return Channel(topic, schema=schema, message_encoding=encoding, context=ctx)

        self.file = make(sinks.file_ctx) if sinks.file_ctx is not None else None
        self.live = make(sinks.live_ctx) if sinks.live_ctx is not None else None

    def log(self, data: bytes, t_ns: int) -> None:
        if self.file is not None:
            self.file.log(data, log_time=t_ns)
        if self.live is not None:
            self.live.log(data, log_time=t_ns)


def _json_topic(topic: str, sinks: _Sinks, schema: dict[str, Any]) -> _Topic:
    from foxglove import Schema

    data = json.dumps(schema).encode()
    return _Topic(topic, sinks, Schema(name=schema["title"], encoding="jsonschema", data=data),
                  "json")  # fmt: skip


def _sdk_topic(topic: str, sinks: _Sinks, name: str) -> _Topic:
    return _Topic(topic, sinks, fx.schema(name), "protobuf")


class _Sinks(ServerListener):
    """Where the child publishes: an MCAP file (opened at set-up) and/or the live server.

    The server is also the listener of its own events: a client that subscribes to ``/scene``
    after the static scene was published gets it again (:attr:`scene_wanted`).
    """

    def __init__(self, live_port: int | None) -> None:
        import threading

        self.file_ctx: Context | None = None
        self.writer: MCAPWriter | None = None
        self.live_ctx: Context | None = None
        self.server: WebSocketServer | None = None
        self.scene_wanted = threading.Event()
        self.subscriptions = 0
        if live_port is not None:
            import foxglove
            from foxglove.websocket import Capability

            self.live_ctx = foxglove.Context()
            self.server = foxglove.start_server(
                name="heeltoe", host=LIVE_HOST, port=live_port, context=self.live_ctx,
                capabilities=[Capability.Time], server_listener=self,
            )  # fmt: skip

    # ServerListener protocol (foxglove.websocket.ServerListener)
    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.subscriptions += 1
        if channel.topic == SCENE_TOPIC:
            self.scene_wanted.set()

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        self.subscriptions -= 1

    def open_file(self, path: str, compression: str, metadata: dict[str, dict[str, str]]) -> None:
        import foxglove
        from foxglove.mcap import MCAPCompression, MCAPWriteOptions

        comp = {"zstd": MCAPCompression.Zstd, "lz4": MCAPCompression.Lz4, "none": None}
        options = MCAPWriteOptions(
            compression=comp[compression], compression_level=ZSTD_LEVEL if compression == "zstd"
            else 0, compression_threads=0, chunk_size=1 << 20, profile="",
        )  # fmt: skip
        self.file_ctx = foxglove.Context()
        self.writer = foxglove.open_mcap(
            path, allow_overwrite=True, context=self.file_ctx, writer_options=options
        )
        for name, data in metadata.items():
            self.writer.write_metadata(name, data)

    def time(self, t_ns: int) -> None:
        if self.server is not None:
            self.server.broadcast_time(t_ns)

    def close(self, summary: dict[str, str] | None) -> None:
        """Finish the file with the run summary (a record even if the run never started)."""
        if self.writer is not None:
            if summary is None:
                note = "the run loop stopped without closing the log"
                summary = {"ended": json.dumps("aborted"), "note": json.dumps(note)}
            self.writer.write_metadata("summary", summary)
            self.writer.close()
            self.writer = None
        if self.server is not None:
            if self.subscriptions > 0:
                time.sleep(LIVE_LINGER_S)  # the server sends what it queued, then stops
            self.server.stop()
            self.server = None


def _writer_main(sinks: _Sinks, inp: IO[bytes] | None = None) -> int:
    """Read frames from ``inp`` (stdin) and publish them to ``sinks`` (the child process)."""
    inp = sys.stdin.buffer if inp is None else inp

    def read_frame() -> tuple[int, int, bytes] | None:
        head = inp.read(_HEADER.size)
        if len(head) < _HEADER.size:
            return None
        kind, n, t_ns = _HEADER.unpack(head)
        payload = inp.read(n)
        if len(payload) < n:
            return None
        return kind, t_ns, payload

    frame = read_frame()
    if frame is None:  # the parent closed before the set-up (e.g. planning failed)
        sinks.close(None)
        return 0
    if frame[0] != _SETUP:
        sinks.close(None)
        return 3
    setup = json.loads(frame[2])
    if setup.get("log_path"):
        sinks.open_file(setup["log_path"], setup["compression"], setup["metadata"])

    fields = ts_fields(setup["n_joints"])
    formatters = []
    offset = 0
    for topic, fs in fields.items():
        fmt = _TopicFormatter(fs, offset)
        formatters.append((_json_topic(topic, sinks, ts_message_schema(topic, fs)), fmt))
        offset = fmt.stop
    index: dict[str, int] = {}
    offset = 0
    for fs in fields.values():
        for f in fs:
            index.setdefault(f.key, offset)
            offset += f.size
    scene = _sdk_topic(SCENE_TOPIC, sinks, fx.SCENE_UPDATE)
    markers_topic = _sdk_topic(MARKERS_TOPIC, sinks, fx.SCENE_UPDATE)
    tf = _sdk_topic(TF_TOPIC, sinks, fx.FRAME_TRANSFORMS)
    state = _json_topic(STATE_TOPIC, sinks, SIM_STATE_SCHEMA)
    names = setup["body_names"]
    nb, nq = len(names), setup["nq"]
    nv = setup["nv"]
    # %.17g round-trips every double exactly (and is faster than repr here)
    state_template = (
        '{"time":%.17g,"qpos":[' + ",".join(["%.17g"] * nq) + '],"qvel":['
        + ",".join(["%.17g"] * nv) + "]}"
    )  # fmt: skip
    raw_topics = [scene]
    scene_msg: tuple[bytes, int] | None = None
    last_row: np.ndarray | None = None

    marker_keys = [k for k, _rgba, _d in MARKER_STYLES]
    marker_idx = np.array([np.arange(index[k], index[k] + 3) for k in marker_keys])
    com_idx = np.arange(index["com_meas"], index["com_meas"] + 3)
    force_idx = np.arange(index["push_force"], index["push_force"] + 3)
    point_idx = np.arange(index["push_point"], index["push_point"] + 3)
    marker_msg = fx.Markers("markers", [*MARKER_STYLES, COM_GROUND_STYLE])

    def markers(row: np.ndarray, t_ns: int) -> bytes:
        com_ground = row[com_idx] * (1.0, 1.0, 0.0)
        arrow = push_arrow(row[force_idx], row[point_idx])
        return marker_msg(t_ns, np.vstack((row[marker_idx], com_ground)), arrow).encode()

    summary: dict[str, str] | None = None
    while True:
        frame = read_frame()
        if frame is None:
            break
        kind, t_ns, payload = frame
        if kind == _ROW:
            row = np.frombuffer(payload, dtype=np.float64)
            for ts_topic, fmt in formatters:
                ts_topic.log(fmt(row).encode(), t_ns)
            last_row = row
        elif kind == _STATE:
            v = np.frombuffer(payload, dtype=np.float64)
            xpos = v[1 : 1 + 3 * nb].reshape(nb, 3)
            xquat = v[1 + 3 * nb : 1 + 7 * nb].reshape(nb, 4)
            tf.log(fx.frame_transforms(names, t_ns, xpos, xquat).encode(), t_ns)
            text = state_template % (v[0], *v[1 + 7 * nb :].tolist())
            if not np.isfinite(v).all():
                text = _NONFINITE.sub("null", text)
            state.log(text.encode(), t_ns)
            if last_row is not None:
                markers_topic.log(markers(last_row, t_ns), t_ns)
            sinks.time(t_ns)
        elif kind == _RAW:
            raw_topics[payload[0]].log(payload[1:], t_ns)
            if raw_topics[payload[0]] is scene:
                scene_msg = (payload[1:], t_ns)
        elif kind == _META:
            meta = json.loads(payload)
            if sinks.writer is not None:
                sinks.writer.write_metadata(meta["name"], meta["data"])
        elif kind == _FINISH:
            summary = json.loads(payload)
            break
        if scene_msg is not None and scene.live is not None and sinks.scene_wanted.is_set():
            sinks.scene_wanted.clear()  # a client subscribed to /scene: send it the scene again
            scene.live.log(scene_msg[0], log_time=scene_msg[1])
    sinks.close(summary)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(
        prog="python -m sim.log.mcap_writer",
        description="internal: the log writer and live server of heeltoe run",
    )
    ap.add_argument("--live-port", type=int, help="serve the live view on 127.0.0.1:PORT")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.nice(WRITER_NICENESS)
    t0 = time.perf_counter()
    try:
        sinks = _Sinks(args.live_port)
    except RuntimeError as exc:  # the SDK's FoxgloveError, e.g. the port is in use
        print(f"{FAILED} {exc}".replace("\n", " "), flush=True)
        return EXIT_NO_SERVER
    port = sinks.server.port if sinks.server is not None else ""
    print(f"{READY} {port}".strip(), flush=True)
    profile = os.environ.get("HEELTOE_LOG_PROFILE")  # file for cProfile stats of the writer
    if profile:
        import cProfile

        prof = cProfile.Profile()
        code = prof.runcall(_writer_main, sinks)
        prof.dump_stats(profile)
    else:
        code = _writer_main(sinks)
    if os.environ.get("HEELTOE_LOG_DEBUG"):
        cpu = time.process_time()
        print(
            f"log writer: {time.perf_counter() - t0:.2f} s wall, {cpu:.2f} s CPU", file=sys.stderr
        )
    return code


if __name__ == "__main__":
    sys.exit(main())

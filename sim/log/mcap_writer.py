"""The MCAP log layout and the writer process (``python -m sim.log.mcap_writer``).

:mod:`sim.log.mcap_log` holds the logger the run loop uses and the readers; this module holds
what the writer child needs (topics, fields, message formatting, the wire protocol and the
writer itself), and imports neither MuJoCo nor the planner, so the child starts fast.
Frames from the logger: a header ``(kind, payload bytes, log time ns)`` then the payload.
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
from typing import Any

import numpy as np

from sim.log import foxglove as fx
from sim.record import QP_STATUSES, TickRecord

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
    return {TS_TOPIC: _contact_fields() + _body_fields() + _joint_fields(n_joints)}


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


SIM_STATE_SCHEMA = {
    "title": "heeltoe.SimState",
    "description": "Exact MuJoCo state: time (s), qpos (nq,), qvel (nv,)",
    "type": "object",
    "properties": {
        "t": {"type": "number"},
        "qpos": {"type": "array", "items": {"type": "number"}},
        "qvel": {"type": "array", "items": {"type": "number"}},
    },
    "required": ["t", "qpos", "qvel"],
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
        fixed, floating = [], []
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


class _Zstd1:
    """``zstandard`` as mcap's writer sees it, with ``compress`` at level 1.

    The writer compresses each chunk with ``zstandard.compress`` (level 3); on these logs
    level 1 is ~1.6x faster and compresses as well (measured: 9.4 vs 5.9 ms per MiB chunk,
    331 vs 319 KiB). Other attributes pass through to the real module.
    """

    def __init__(self, zstandard: Any) -> None:
        self._z = zstandard
        self.compress = zstandard.ZstdCompressor(level=1).compress

    def __getattr__(self, name: str) -> Any:
        return getattr(self._z, name)


def _writer_main(fd: int) -> int:
    """Read frames from stdin and write the MCAP file on ``fd`` (the child process)."""
    import mcap.writer
    from mcap.writer import CompressionType, Writer

    if getattr(mcap.writer, "zstandard", None) is not None:
        mcap.writer.zstandard = _Zstd1(mcap.writer.zstandard)

    inp = sys.stdin.buffer
    out = os.fdopen(fd, "wb", buffering=1 << 20)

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
    if frame is None or frame[0] != _SETUP:
        out.close()
        return 3
    setup = json.loads(frame[2])
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
    writer = Writer(out, compression=comp[setup["compression"]], chunk_size=1 << 20)
    writer.start(profile="", library="heeltoe")
    for name, data in setup["metadata"].items():
        writer.add_metadata(name, data)

    def channel(topic: str, schema: dict[str, Any]) -> int:
        sid = writer.register_schema(schema["title"], "jsonschema", json.dumps(schema).encode())
        return writer.register_channel(topic, "json", sid)

    fields = ts_fields(setup["n_joints"])
    formatters = []
    offset = 0
    for topic, fs in fields.items():
        fmt = _TopicFormatter(fs, offset)
        formatters.append((channel(topic, ts_message_schema(topic, fs)), fmt))
        offset = fmt.stop
    index = {}
    offset = 0
    for fs in fields.values():
        for f in fs:
            index.setdefault(f.key, offset)
            offset += f.size
    scene_ch = channel(SCENE_TOPIC, fx.scene_update_schema())
    markers_ch = channel(MARKERS_TOPIC, fx.scene_update_schema())
    tf_ch = channel(TF_TOPIC, fx.frame_transforms_schema())
    state_ch = channel(STATE_TOPIC, SIM_STATE_SCHEMA)
    names = setup["body_names"]
    nb, nq = len(names), setup["nq"]
    nv = setup["nv"]
    # %.17g round-trips every double exactly (and is faster than repr here)
    state_template = (
        '{"t":%.17g,"qpos":[' + ",".join(["%.17g"] * nq) + '],"qvel":['
        + ",".join(["%.17g"] * nv) + "]}"
    )  # fmt: skip
    tf_fixed = fx.frame_transform_template(names, number="%de-9")
    tf_float = fx.frame_transform_template(names)
    raw_channels = [scene_ch]
    seq = {"n": 0}
    last_row: np.ndarray | None = None

    def add(ch: int, t_ns: int, data: bytes) -> None:
        seq["n"] += 1
        writer.add_message(ch, t_ns, data, t_ns, seq["n"])

    marker_keys = [k for k, _rgba, _d in MARKER_STYLES]
    marker_idx = np.array([np.arange(index[k], index[k] + 3) for k in marker_keys])
    com_idx = np.arange(index["com_meas"], index["com_meas"] + 3)
    marker_json = fx.SphereMarkers("markers", [*MARKER_STYLES, COM_GROUND_STYLE])

    def markers(row: np.ndarray, t_ns: int) -> bytes:
        com_ground = row[com_idx] * (1.0, 1.0, 0.0)
        return marker_json(t_ns, np.vstack((row[marker_idx], com_ground))).encode()

    summary: dict[str, str] | None = None
    while True:
        frame = read_frame()
        if frame is None:
            break
        kind, t_ns, payload = frame
        if kind == _ROW:
            row = np.frombuffer(payload, dtype=np.float64)
            for ch, fmt in formatters:
                add(ch, t_ns, fmt(row).encode())
            last_row = row
        elif kind == _STATE:
            v = np.frombuffer(payload, dtype=np.float64)
            t_sim = v[0]
            xpos = v[1 : 1 + 3 * nb].reshape(nb, 3)
            xquat = v[1 + 3 * nb : 1 + 7 * nb].reshape(nb, 4)
            sec, nsec = divmod(t_ns, 1_000_000_000)
            poses = np.hstack((xpos, xquat[:, 1:], xquat[:, :1]))
            stamp = np.tile([sec, nsec], (nb, 1))
            if np.all(np.abs(poses) < _FIXED_LIMIT):
                vals = np.hstack((stamp, np.rint(poses * 1e9).astype(np.int64))).ravel().tolist()
                add(tf_ch, t_ns, (tf_fixed % tuple(vals)).encode())
            else:
                rows = zip(stamp.tolist(), poses.tolist(), strict=True)
                vals = [x for st, pose in rows for x in (*st, *pose)]
                add(tf_ch, t_ns, _NONFINITE.sub("null", tf_float % tuple(vals)).encode())
            text = state_template % (t_sim, *v[1 + 7 * nb :].tolist())
            if not np.isfinite(v).all():
                text = _NONFINITE.sub("null", text)
            add(state_ch, t_ns, text.encode())
            if last_row is not None:
                add(markers_ch, t_ns, markers(last_row, t_ns))
        elif kind == _RAW:
            add(raw_channels[payload[0]], t_ns, payload[1:])
        elif kind == _META:
            meta = json.loads(payload)
            writer.add_metadata(meta["name"], meta["data"])
        elif kind == _FINISH:
            summary = json.loads(payload)
            break
    if summary is None:
        note = "the run loop stopped without closing the log"
        summary = {"ended": json.dumps("aborted"), "note": json.dumps(note)}
    writer.add_metadata("summary", summary)
    writer.finish()
    out.close()
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 2 or args[0] != "--writer-fd":
        print(
            "usage: python -m sim.log.mcap_writer --writer-fd FD (internal: the log writer)",
            file=sys.stderr,
        )
        return 2
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.nice(WRITER_NICENESS)
    t0 = time.perf_counter()
    profile = os.environ.get("HEELTOE_LOG_PROFILE")  # file for cProfile stats of the writer
    if profile:
        import cProfile

        prof = cProfile.Profile()
        code = prof.runcall(_writer_main, int(args[1]))
        prof.dump_stats(profile)
    else:
        code = _writer_main(int(args[1]))
    if os.environ.get("HEELTOE_LOG_DEBUG"):
        cpu = time.process_time()
        print(
            f"log writer: {time.perf_counter() - t0:.2f} s wall, {cpu:.2f} s CPU", file=sys.stderr
        )
    return code


if __name__ == "__main__":
    sys.exit(main())

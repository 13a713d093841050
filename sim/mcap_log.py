"""MCAP run logs: the writer used by the run loop, and the readers used by replay/plot/info.

Layout of a log (JSON messages with JSON-schema schemas; log time = SIMULATED time, ns):

- ``/tf`` (``foxglove.FrameTransforms``): world pose of every MuJoCo body (the robot's links,
  named as in the URDF), at ``rate_hz`` (default 100 Hz).
- ``/scene`` (``foxglove.SceneUpdate``): one message at t = 0 with the static entities
  (ground, the plan's footprints and reference CoM/ZMP paths, the robot's links as convex
  hulls and the curved soles as exact meshes, each locked to its body frame).
- ``/scene/markers`` (``foxglove.SceneUpdate``) at ``rate_hz``: the ``markers`` entity,
  reference and measured ZMP of each foot, total reference ZMP, reference and measured CoM
  and the CoM's ground projection.
- ``/ts`` (``heeltoe.TickSample``): one message per control tick (1 kHz) with the fields of
  :func:`ts_fields` (reference and measured ZMP, weights, contacts, pitch, CoM, base, joints,
  QP); numbers have a resolution of 1e-9 of their unit (see :class:`_TopicFormatter`), NaN
  is written as ``null``.
- ``/sim/state`` (``heeltoe.SimState``): ``t``, ``qpos``, ``qvel`` exactly (shortest repr) at
  ``rate_hz``, for replay without re-simulating.
- metadata records ``scenario`` (path, text), ``versions``, ``git``, ``run`` (robot, joint
  and body names, rates, what the run loop passed) and, at close, ``summary`` (the run
  summary; ``ended`` says how the run ended). ``run`` and ``summary`` values are JSON text.

Cost: serialising ~200 floats to JSON takes ~50-100 us in CPython, a third of a control tick,
so the run loop's process only packs each tick into one float64 row (~10 us) and writes it to
a pipe; a child process (``python -m sim.mcap_log``) formats the JSON and writes the chunked,
zstd-compressed MCAP file with summary and index. The child finishes the file when the
parent closes the logger, and also when the parent dies without closing it (end of input:
``ended = "aborted"``), so a run that raises, falls or is interrupted leaves a readable file.
The child runs in its own session, so Ctrl-C on the terminal reaches only the run loop.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import platform
import re
import signal
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.errors import HeeltoeError
from sim import foxglove as fx
from sim.record import QP_STATUSES, TickRecord

if TYPE_CHECKING:
    import mujoco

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


class LogError(HeeltoeError):
    """A log file cannot be written or read."""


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
        ("zmp_r_meas_foot", "measured right ZMP in the reference right sole frame (m)"),
        ("zmp_l_meas_foot", "measured left ZMP in the reference left sole frame (m)"),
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
    props: dict[str, Any] = {}
    for f in fields:
        if f.kind == "b":
            item: dict[str, Any] = {"type": "boolean"}
        elif f.kind == "e":
            item = {"type": "string", "enum": list(f.choices)}
        else:
            item = {"type": ["number", "null"]}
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
#: Queued tick rows are written once they reach this size (~20 ticks), or with any other frame.
_FLUSH_BYTES = 32 * 1024
#: Scheduling niceness of the writer child: it must not preempt the control loop.
WRITER_NICENESS = 10


@contextlib.contextmanager
def deferred_sigint() -> Iterator[None]:
    """Hold Ctrl-C (SIGINT) back for the duration of the block, then deliver it.

    Masking the signal is not enough in a threaded process (numpy's BLAS threads): the
    kernel hands SIGINT to another thread and Python still raises KeyboardInterrupt in the
    main thread. So the Python-level handler is swapped for one that only records the
    signal; on exit the previous handler is restored and the signal re-raised. Outside the
    main thread (where handlers cannot be set) the block runs unprotected.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, _frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught:
            signal.raise_signal(signal.SIGINT)


def _versions(extra: dict[str, str]) -> dict[str, str]:
    out = {"python": platform.python_version()}
    for mod in ("mujoco", "pinocchio", "qpsolvers", "numpy", "mcap"):
        try:
            module = __import__(mod)
            out[mod if mod != "pinocchio" else "pin"] = str(getattr(module, "__version__", "?"))
        except Exception as exc:  # a missing package is recorded, not fatal
            out[mod] = f"unavailable ({type(exc).__name__})"
    try:
        from importlib.metadata import version

        out["heeltoe"] = version("heeltoe")
    except Exception:
        out["heeltoe"] = "?"
    out.update({k: str(v) for k, v in extra.items()})
    return out


def _git_info() -> dict[str, str]:
    repo = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=5
        )
        if commit.returncode != 0:
            return {"commit": "unavailable"}
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=5,
        )
        return {"commit": commit.stdout.strip(), "dirty": str(bool(dirty.stdout.strip())).lower()}
    except (OSError, subprocess.SubprocessError):
        return {"commit": "unavailable"}


def _json_values(d: dict[str, Any]) -> dict[str, str]:
    """MCAP metadata values must be strings: JSON-encode each value."""
    return {str(k): json.dumps(v, default=_json_default) for k, v in d.items()}


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def body_names(mj_model: mujoco.MjModel) -> list[str]:
    """Names of the MuJoCo bodies 1..nbody-1 (the ``/tf`` child frames)."""
    return [mj_model.body(i).name or f"body{i}" for i in range(1, mj_model.nbody)]


def tau_limits(mj_model: mujoco.MjModel, joint_names: Sequence[str]) -> list[float | None]:
    """Motor torque limit of each joint: the ``ctrlrange`` bound of the actuator named like
    the joint (None when there is none or it is unlimited)."""
    import mujoco

    out: list[float | None] = []
    for name in joint_names:
        a = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
        if a < 0 or not mj_model.actuator_ctrllimited[a]:
            out.append(None)
        else:
            out.append(float(np.max(np.abs(mj_model.actuator_ctrlrange[a]))))
    return out


# --------------------------------------------------------------------------- the logger
class McapLogger:
    """Writes a run to an MCAP file (see the module docstring for the layout).

    Args:
        path: output ``.mcap`` file (its directory must exist).
        mj_model: the simulated ``mujoco.MjModel`` (bodies for ``/tf``, geoms for ``/scene``).
        scenario_text, scenario_path: the scenario file's text and path.
        plan: the :class:`planner.plan.Plan` (footprints and reference paths), or None.
        joint_names: actuated joint names in the order of ``TickRecord.q``.
        rate_hz: rate of ``/tf``, ``/sim/state`` and the ``/scene`` markers (>= 1; the
            time series are written every tick).
        metadata: extra run facts (robot, sole, qp_backend, ...) stored in the ``run`` record.

    Use as a context manager, or call :meth:`close` with the run summary (in a ``finally``).
    Leaving the ``with`` block on an exception without a prior ``close`` writes a summary
    with ``ended = "interrupted"`` (KeyboardInterrupt) or ``"error"``.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        mj_model: mujoco.MjModel,
        scenario_text: str,
        scenario_path: str | Path,
        plan: Any,
        joint_names: Sequence[str],
        rate_hz: float = 100.0,
        metadata: dict[str, Any] | None = None,
        compression: str = "zstd",
    ) -> None:
        if not rate_hz >= 1.0:
            raise LogError(f"McapLogger: rate_hz: {rate_hz} not allowed; allowed: >= 1 Hz")
        if compression not in ("zstd", "lz4", "none"):
            raise LogError(f"McapLogger: compression: {compression!r}; allowed zstd, lz4, none")
        self.path = Path(path)
        self.rate_hz = float(rate_hz)
        self.joint_names = list(joint_names)
        self._last_state_k = -1
        self._last_state_ns = -1
        self._last_data: Any = None
        self._last_t = -math.inf
        self._closed = False
        self.n_ticks = 0
        self._buf = bytearray()
        n_joints = len(self.joint_names)
        self._row_len = sum(f.size for fs in ts_fields(n_joints).values() for f in fs)
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        except OSError as exc:
            raise LogError(f"{self.path}: cannot open the log for writing: {exc.strerror}") from exc
        try:
            self._proc = subprocess.Popen(
                [sys.executable, "-m", "sim.mcap_log", "--writer-fd", str(fd)],
                stdin=subprocess.PIPE,
                bufsize=0,  # unbuffered: a frame is in the pipe once tick() returns
                pass_fds=(fd,),
                start_new_session=True,
                cwd=str(Path(__file__).resolve().parent.parent),
            )
        finally:
            os.close(fd)
        self._pipe = self._proc.stdin
        try:  # a 1 MiB pipe buffers ~0.6 s of ticks if the writer falls behind
            import fcntl

            fcntl.fcntl(self._pipe.fileno(), 1031, 1 << 20)  # F_SETPIPE_SZ
        except (ImportError, OSError):
            pass
        import mujoco

        self._mj_model = mj_model
        self._kin_data = mujoco.MjData(mj_model)
        names = body_names(mj_model)
        run = {
            "joint_names": self.joint_names,
            "body_names": names,
            "rate_hz": self.rate_hz,
            "timestep_s": float(mj_model.opt.timestep),
            "nq": int(mj_model.nq),
            "nv": int(mj_model.nv),
            "scenario_path": str(scenario_path),
            "tau_limit_nm": tau_limits(mj_model, self.joint_names),
        }
        run.update(metadata or {})
        setup = {
            "compression": compression,
            "n_joints": n_joints,
            "body_names": names,
            "nq": int(mj_model.nq),
            "nv": int(mj_model.nv),
            "metadata": {
                "scenario": {"path": str(scenario_path), "text": str(scenario_text)},
                "versions": _versions({}),
                "git": _git_info(),
                "run": _json_values(run),
            },
        }
        self._send(_SETUP, 0, json.dumps(setup).encode())
        from sim.scene import static_scene

        scene = static_scene(mj_model, plan, t_ns=0)
        self._send(_RAW, 0, b"\x00" + json.dumps(scene, separators=(",", ":")).encode())

    # -- writing ------------------------------------------------------------------------
    def _send(self, kind: int, t_ns: int, payload: bytes) -> None:
        """Queue one frame; tick rows are written in batches (see :meth:`_flush`)."""
        if self._closed:
            raise LogError(f"{self.path}: the logger is closed")
        self._buf += _HEADER.pack(kind, len(payload), t_ns)
        self._buf += payload
        if kind != _ROW or len(self._buf) >= _FLUSH_BYTES:
            self._flush()

    def _flush(self) -> None:
        """Write the queued frames to the pipe.

        Batching (one write per ~10 ticks instead of per tick) matters on a busy machine:
        each write wakes the writer child, which would otherwise preempt the loop every tick.
        Ctrl-C is deferred while writing (:func:`deferred_sigint`), so that it cannot leave
        half a frame in the pipe when a write blocks; it is raised right after.
        """
        if not self._buf:
            return
        data = memoryview(bytes(self._buf))
        self._buf.clear()
        fd = self._pipe.fileno()
        with deferred_sigint():
            try:
                while data:
                    data = data[os.write(fd, data) :]
            except OSError as exc:
                self._closed = True
                code = self._proc.wait()
                raise LogError(f"{self.path}: the log writer stopped (exit code {code})") from exc

    def tick(self, record: TickRecord, mj_data: Any) -> None:
        """Log one control tick (time series), and the state and poses at ``rate_hz``."""
        t = float(record.t)
        if not t >= self._last_t:
            raise LogError(f"{self.path}: tick time {t} s is before the previous {self._last_t} s")
        self._last_t = t
        t_ns = round(t * 1e9)
        row = record_row(record)
        if row.shape[0] != self._row_len:
            raise LogError(
                f"{self.path}: tick record has {row.shape[0]} values, expected {self._row_len} "
                f"for {len(self.joint_names)} joints"
            )
        self._send(_ROW, t_ns, row.tobytes())
        self.n_ticks += 1
        self._last_data = mj_data
        k = math.floor(float(mj_data.time) * self.rate_hz + 1e-6)
        if k > self._last_state_k:
            self._last_state_k = k
            self._log_state(mj_data)

    def _log_state(self, mj_data: Any) -> None:
        """``/tf``, ``/sim/state`` and ``/scene`` markers, stamped with the state's own time.

        The body poses are recomputed from ``qpos`` (``mj_kinematics`` on a private MjData),
        so ``/tf`` matches ``/sim/state`` whether or not the caller ran ``mj_forward`` after
        ``mj_step`` (after ``mj_step``, ``data.xpos`` still belongs to the previous state).
        """
        import mujoco

        t_ns = round(float(mj_data.time) * 1e9)
        if t_ns <= self._last_state_ns:
            return
        self._last_state_ns = t_ns
        kd = self._kin_data
        kd.qpos[:] = mj_data.qpos
        mujoco.mj_kinematics(self._mj_model, kd)
        payload = np.concatenate(
            (
                (float(mj_data.time),),
                kd.xpos[1:].ravel(),
                kd.xquat[1:].ravel(),
                mj_data.qpos,
                mj_data.qvel,
            )
        )
        self._send(_STATE, t_ns, payload.tobytes())

    def add_metadata(self, name: str, data: dict[str, Any]) -> None:
        """An extra metadata record (values JSON-encoded)."""
        self._send(_META, 0, json.dumps({"name": name, "data": _json_values(data)}).encode())

    def close(self, summary: dict[str, Any] | None = None, timeout_s: float = 120.0) -> None:
        """Write the run summary and finish the file (summary section and index)."""
        if self._closed:
            return
        summary = dict(summary or {})
        summary.setdefault("ended", "completed")
        summary.setdefault("log_ticks", self.n_ticks)
        try:
            if self._last_data is not None:
                self._log_state(self._last_data)  # the final state, if not logged yet
            self._send(_FINISH, 0, json.dumps(_json_values(summary)).encode())
            self._pipe.close()
        except (LogError, OSError):
            pass
        self._closed = True
        try:
            code = self._proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            code = self._proc.wait()
        if code != 0:
            raise LogError(f"{self.path}: the log writer failed (exit code {code})")

    def __enter__(self) -> McapLogger:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._closed:
            return
        if exc_type is None:
            self.close({"ended": "completed"})
        else:
            ended = "interrupted" if issubclass(exc_type, KeyboardInterrupt) else "error"
            self.close({"ended": ended, "error": f"{exc_type.__name__}: {exc}"})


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
            qpos = v[1 + 7 * nb : 1 + 7 * nb + nq]
            qvel = v[1 + 7 * nb + nq :]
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
            state = {"t": float(t_sim), "qpos": qpos.tolist(), "qvel": qvel.tolist()}
            text = json.dumps(state, separators=(",", ":"))
            if not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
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
        summary = _json_values(
            {"ended": "aborted", "note": "the run loop stopped without closing the log"}
        )
    writer.add_metadata("summary", summary)
    writer.finish()
    out.close()
    return 0


# --------------------------------------------------------------------------- readers
@dataclass
class RunLog:
    """A log read back into arrays.

    Attributes:
        path: the file.
        metadata: metadata records as written (``run`` and ``summary`` JSON-decoded).
        summary: the run summary (``ended`` says how the run ended).
        series: per time-series topic, field key -> array (N,) or (N, size); enum fields are
            arrays of strings, bools arrays of bool, null read back as NaN.
        state_t, qpos, qvel: ``/sim/state`` (M,), (M, nq), (M, nv).
        tf_t: (K,) times of ``/tf``; tf_pos (K, nb, 3), tf_quat (K, nb, 4) w x y z;
            body_names (nb,).
        counts: messages per topic; complete: whether the file has its summary section.
    """

    path: Path
    metadata: dict[str, dict[str, Any]]
    summary: dict[str, Any]
    series: dict[str, dict[str, np.ndarray]]
    state_t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    tf_t: np.ndarray
    tf_pos: np.ndarray
    tf_quat: np.ndarray
    body_names: list[str]
    counts: dict[str, int] = field(default_factory=dict)
    complete: bool = True

    @property
    def ts(self) -> dict[str, np.ndarray]:
        """The ``/ts`` time series: field key -> (N,) or (N, size)."""
        return self.series[TS_TOPIC]

    @property
    def run(self) -> dict[str, Any]:
        return self.metadata.get("run", {})

    @property
    def scenario_text(self) -> str:
        return self.metadata.get("scenario", {}).get("text", "")

    @property
    def scenario_path(self) -> str:
        return self.metadata.get("scenario", {}).get("path", "")

    @property
    def joint_names(self) -> list[str]:
        return list(self.run.get("joint_names", []))


def _decode_metadata(name: str, data: dict[str, str]) -> dict[str, Any]:
    if name in ("run", "summary"):
        return {k: json.loads(v) for k, v in data.items()}
    return dict(data)


def _has_summary(f) -> bool:
    """Whether an open MCAP file has its summary section (a finished file)."""
    from mcap.exceptions import McapError
    from mcap.reader import SeekingReader

    try:
        return SeekingReader(f).get_summary() is not None
    except McapError:
        return False
    finally:
        f.seek(0)


def iter_messages(path: str | Path, topics: Sequence[str] | None = None) -> Iterator[tuple]:
    """``(topic, schema_name, log_time_ns, decoded_json)`` in log-time order.

    A file without its summary section (the writer was killed) is read from the start up to
    its last complete chunk, in file order (which is log-time order for our logs).
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, SeekingReader

    path = Path(path)
    with open(path, "rb") as f:
        if _has_summary(f):
            for schema, ch, msg in SeekingReader(f).iter_messages(topics=topics):
                yield ch.topic, schema.name if schema else "", msg.log_time, json.loads(msg.data)
            return
        n = 0
        try:
            it = NonSeekingReader(f).iter_messages(topics=topics, log_time_order=False)
            for schema, ch, msg in it:
                n += 1
                yield ch.topic, schema.name if schema else "", msg.log_time, json.loads(msg.data)
        except McapError:
            if n == 0 and f.tell() < 64:  # not even a header: not an MCAP file
                raise


@dataclass(frozen=True)
class ChannelInfo:
    """One channel of a log: topic, encodings, schema name and JSON schema, message count."""

    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    schema: dict[str, Any]
    count: int


def channels(path: str | Path) -> list[ChannelInfo]:
    """The channels listed in a complete log's summary section (raises LogError if none)."""
    from mcap.exceptions import McapError
    from mcap.reader import SeekingReader

    path = Path(path)
    try:
        with open(path, "rb") as f:
            summary = SeekingReader(f).get_summary()
    except (McapError, OSError) as exc:
        raise LogError(f"{path}: cannot read the MCAP summary: {exc}") from exc
    if summary is None:
        raise LogError(f"{path}: the MCAP file has no summary section")
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    out = []
    for cid, ch in sorted(summary.channels.items()):
        sch = summary.schemas.get(ch.schema_id)
        out.append(
            ChannelInfo(
                topic=ch.topic,
                message_encoding=ch.message_encoding,
                schema_name=sch.name if sch else "",
                schema_encoding=sch.encoding if sch else "",
                schema=json.loads(sch.data) if sch and sch.data else {},
                count=int(counts.get(cid, 0)),
            )
        )
    return out


def read_metadata(path: str | Path) -> tuple[dict[str, dict[str, Any]], bool]:
    """The metadata records and whether the file has its summary section (complete)."""
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, SeekingReader

    path = Path(path)
    out: dict[str, dict[str, Any]] = {}
    with open(path, "rb") as f:
        complete = _has_summary(f)
        try:
            reader = SeekingReader(f) if complete else NonSeekingReader(f)
            for m in reader.iter_metadata():
                out[m.name] = _decode_metadata(m.name, m.metadata)
        except McapError:
            if complete or not out and f.tell() < 64:
                raise
    return out, complete


def _as_array(values: list[Any], f: Field) -> np.ndarray:
    if f.kind == "b":
        return np.array(values, dtype=bool)
    if f.kind == "e":
        return np.array(values, dtype=str)
    return np.array(values, dtype=float)


def read_log(path: str | Path) -> RunLog:
    """Read a whole log into a :class:`RunLog` (raises :class:`LogError` on a bad file)."""
    from mcap.exceptions import McapError

    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such log file")
    try:
        metadata, complete = read_metadata(path)
        run = metadata.get("run", {})
        n_joints = len(run.get("joint_names", []))
        fields = ts_fields(n_joints)
        raw: dict[str, dict[str, list[Any]]] = {
            t: {f.key: [] for f in fs} for t, fs in fields.items()
        }
        state_t: list[float] = []
        qpos: list[list[float]] = []
        qvel: list[list[float]] = []
        tf_t: list[float] = []
        tf_pose: list[list[list[float]]] = []
        names: list[str] = list(run.get("body_names", []))
        counts: dict[str, int] = {}
        for topic, _schema, t_ns, msg in iter_messages(path):
            counts[topic] = counts.get(topic, 0) + 1
            if topic in raw:
                cols = raw[topic]
                for key, col in cols.items():
                    col.append(msg[key])
            elif topic == STATE_TOPIC:
                state_t.append(msg["t"])
                qpos.append(msg["qpos"])
                qvel.append(msg["qvel"])
            elif topic == TF_TOPIC:
                tfs = msg["transforms"]
                if not names:
                    names = [tr["child_frame_id"] for tr in tfs]
                tf_t.append(t_ns * 1e-9)
                tf_pose.append(
                    [
                        [
                            tr["translation"]["x"],
                            tr["translation"]["y"],
                            tr["translation"]["z"],
                            tr["rotation"]["w"],
                            tr["rotation"]["x"],
                            tr["rotation"]["y"],
                            tr["rotation"]["z"],
                        ]
                        for tr in tfs
                    ]
                )
    except McapError as exc:
        raise LogError(f"{path}: not a readable MCAP log: {exc}") from exc
    except (KeyError, json.JSONDecodeError) as exc:
        raise LogError(f"{path}: unexpected message content: {exc!r}") from exc
    series = {
        topic: {f.key: _as_array(raw[topic][f.key], f) for f in fs} for topic, fs in fields.items()
    }
    poses = np.array(tf_pose, dtype=float).reshape(len(tf_t), len(names), 7)
    nq, nv = int(run.get("nq", 0)), int(run.get("nv", 0))
    return RunLog(
        path=path,
        metadata=metadata,
        summary=metadata.get("summary", {}),
        series=series,
        state_t=np.array(state_t, dtype=float),
        qpos=np.array(qpos, dtype=float).reshape(len(state_t), nq if not qpos else -1),
        qvel=np.array(qvel, dtype=float).reshape(len(state_t), nv if not qvel else -1),
        tf_t=np.array(tf_t, dtype=float),
        tf_pos=poses[:, :, :3],
        tf_quat=poses[:, :, 3:],
        body_names=names,
        counts=counts,
        complete=complete,
    )


def main(argv: Sequence[str] | None = None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 2 or args[0] != "--writer-fd":
        print(
            "usage: python -m sim.mcap_log --writer-fd FD (internal: the log writer)",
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

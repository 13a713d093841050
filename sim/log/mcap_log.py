"""Run logs and the live view's feed: the logger used by the run loop, and the log readers.

Layout of a log (log time = SIMULATED time, ns; Foxglove's SDK writes it):

- ``/tf`` (``foxglove.FrameTransforms``, the SDK's type, protobuf): world pose of every
  MuJoCo body (the robot's links, named as in the URDF), at ``rate_hz`` (default 100 Hz).
- ``/scene`` (``foxglove.SceneUpdate``, protobuf): one message at t = 0 with the static
  entities (ground, the plan's footprints and reference CoM/ZMP paths, the robot's links as
  convex hulls and the curved soles as exact meshes, each locked to its body frame).
- ``/scene/markers`` (``foxglove.SceneUpdate``, protobuf) at ``rate_hz``: the ``markers``
  entity, reference and measured ZMP of each foot, total reference ZMP, reference and
  measured CoM, the CoM's ground projection, and an arrow for a push while one acts.
- ``/ts`` (``heeltoe.TickSample``, JSON with a JSON schema): one message per control tick
  (1 kHz) with the fields of :func:`ts_fields` (reference and measured ZMP, weights,
  contacts, pitch, CoM, base, joints, QP, push); numbers have a resolution of 1e-9 of their
  unit (see :class:`sim.log.mcap_writer._TopicFormatter`), weights are exact, NaN is
  written as ``null``.
- ``/sim/state`` (``heeltoe.SimState``, JSON): ``time``, ``qpos``, ``qvel`` exactly (17
  digits) at ``rate_hz``, for replay without re-simulating.
- metadata records ``scenario`` (path, text), ``versions``, ``git``, ``run`` (robot, joint
  and body names, rates, what the run loop passed) and, at close, ``summary`` (the run
  summary; ``ended`` says how the run ended). ``run`` and ``summary`` values are JSON text.

Logs written before the SDK (JSON ``/tf`` and ``/scene``, ``/sim/state`` time named ``t``, no
push fields) read back the same way (:func:`read_log`).

Cost: serialising ~200 floats to JSON takes ~25 us and publishing it ~10 us, so the run
loop's process only packs each tick into one float64 row (~10 us) and writes it to a pipe; a
child process (``python -m sim.log.mcap_writer``) formats the messages and publishes them
through the SDK to the MCAP file and/or the live view's WebSocket server
(:class:`WriterProcess`). The child finishes the file when the parent closes the logger, and
also when the parent dies without closing it (end of input: ``ended = "aborted"``), so a run
that raises, falls or is interrupted leaves a readable file. The child runs in its own
session, so Ctrl-C on the terminal reaches only the run loop.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from planner.errors import HeeltoeError
from sim.log.mcap_writer import (
    _FINISH,
    _HEADER,
    _META,
    _RAW,
    _ROW,
    _SETUP,
    _STATE,
    FAILED,
    LIVE_HOST,
    READY,
    STATE_TOPIC,
    TF_TOPIC,
    TS_TOPIC,
    Field,
    record_row,
    ts_fields,
)
from sim.log.mcap_writer import ENDINGS as ENDINGS  # re-exported: the log layout
from sim.log.mcap_writer import MARKERS_TOPIC as MARKERS_TOPIC
from sim.log.mcap_writer import PHASES as PHASES
from sim.log.mcap_writer import SCENE_TOPIC as SCENE_TOPIC
from sim.record import TickRecord
from sim.versions import git_info, versions

if TYPE_CHECKING:
    import mujoco
    from google.protobuf.message import Message
    from mcap.records import Channel, Schema

    from planner.plan import Plan


class LogError(HeeltoeError):
    """A log file cannot be written or read."""


#: Lowest rate of ``/tf``, ``/sim/state`` and the markers (Hz).
MIN_RATE_HZ = 100.0
#: Queued tick rows are written once they reach this size (~20 ticks), or with any other frame.
_FLUSH_BYTES = 32 * 1024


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
class WriterProcess:
    """The writer child (``python -m sim.log.mcap_writer``) and the pipe of frames to it.

    ``live_port``: the child also serves the live view (Foxglove's WebSocket protocol, the
    SDK's server) on 127.0.0.1:``live_port`` (0: a free port); a port in use is a one-line
    :class:`LogError`. The child says it is ready (with the port it listens on) before this
    returns.
    """

    def __init__(self, live_port: int | None = None, start_timeout_s: float = 60.0) -> None:
        cmd = [sys.executable, "-m", "sim.log.mcap_writer"]
        if live_port is not None:
            cmd += ["--live-port", str(int(live_port))]
        self._buf = bytearray()
        self._closed = False
        self._proc = subprocess.Popen(
            cmd,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            bufsize=0,  # unbuffered: flush() writes the batches itself
            start_new_session=True,
            cwd=str(Path(__file__).resolve().parent.parent.parent),
        )
        stdin, stdout = self._proc.stdin, self._proc.stdout
        assert stdin is not None and stdout is not None  # both are pipes (PIPE above)
        self._pipe: IO[bytes] = stdin
        self._out: IO[bytes] = stdout
        try:  # a 1 MiB pipe buffers ~0.6 s of ticks if the writer falls behind
            import fcntl

            fcntl.fcntl(self._pipe.fileno(), 1031, 1 << 20)  # F_SETPIPE_SZ
        except (ImportError, OSError):
            pass
        status = self._status_line(start_timeout_s)
        if not status.startswith(READY):
            self.close(timeout_s=5.0)
            what = status.removeprefix(FAILED).strip().removeprefix("FoxgloveError: ")
            if live_port is not None:
                raise LogError(
                    f"--live-port {live_port}: cannot serve the live view on "
                    f"{LIVE_HOST}:{live_port}: {what or 'the server did not start'}"
                )
            raise LogError(f"the log writer did not start: {what or 'no answer'}")
        port = status.removeprefix(READY).strip()
        #: the port the live view listens on (None without one)
        self.port: int | None = int(port) if port else None

    def _status_line(self, timeout_s: float) -> str:
        import selectors

        out = self._out
        with selectors.DefaultSelector() as sel:
            sel.register(out, selectors.EVENT_READ)
            if not sel.select(timeout_s):
                return ""
        line = b""
        while not line.endswith(b"\n"):
            chunk = os.read(out.fileno(), 1)
            if not chunk:
                break
            line += chunk
        return line.decode(errors="replace").strip()

    @property
    def closed(self) -> bool:
        return self._closed

    def send(self, kind: int, t_ns: int, payload: bytes, flush: bool = True) -> None:
        """Queue one frame and write the queue unless ``flush`` is False and it is small."""
        if self._closed:
            raise LogError("the log writer is closed")
        self._buf += _HEADER.pack(kind, len(payload), t_ns)
        self._buf += payload
        if flush or len(self._buf) >= _FLUSH_BYTES:
            self.flush()

    def flush(self) -> None:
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
                raise LogError(f"the log writer stopped (exit code {code})") from exc

    def close(self, timeout_s: float = 120.0) -> int:
        """End the input (after the queued frames) and wait for the child; its exit code."""
        if not self._closed:
            self._closed = True
            try:
                self.flush()
            except LogError:
                pass
            with contextlib.suppress(OSError):
                self._pipe.close()
        try:
            code = self._proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            code = self._proc.wait()
        with contextlib.suppress(OSError):
            self._out.close()
        return code


class McapLogger:
    """Writes a run to an MCAP file and/or the live view (see the module docstring).

    Args:
        path: output ``.mcap`` file (its directory must exist), or None for the live view only.
        mj_model: the simulated ``mujoco.MjModel`` (bodies for ``/tf``, geoms for ``/scene``).
        scenario_text, scenario_path: the scenario file's text and path.
        plan: the :class:`planner.plan.Plan` (footprints and reference paths), or None.
        joint_names: actuated joint names in the order of ``TickRecord.q``.
        rate_hz: rate of ``/tf``, ``/sim/state`` and the ``/scene/markers`` (>= 100 Hz; at
            most once per tick; the ``/ts`` time series are written every tick).
        metadata: extra run facts (robot, sole, qp_backend, ...) stored in the ``run`` record.
        process: a started :class:`WriterProcess` (the live view's, started before planning);
            None starts one.
        pace: called with each tick's simulated time before it returns (the live view's
            real-time pacing, :class:`sim.viewer.live.RealTimePacer`); it returns the seconds
            to wait, which the logger waits after handing the queued messages to the child.

    Use as a context manager, or call :meth:`close` with the run summary (in a ``finally``).
    Leaving the ``with`` block on an exception without a prior ``close`` writes a summary
    with ``ended = "interrupted"`` (KeyboardInterrupt) or ``"error"``.
    """

    def __init__(
        self,
        path: str | Path | None,
        *,
        mj_model: mujoco.MjModel,
        scenario_text: str,
        scenario_path: str | Path,
        plan: Plan | None,
        joint_names: Sequence[str],
        rate_hz: float = 100.0,
        metadata: dict[str, Any] | None = None,
        compression: str = "zstd",
        process: WriterProcess | None = None,
        pace: Callable[[float], float] | None = None,
    ) -> None:
        if not rate_hz >= MIN_RATE_HZ:
            raise LogError(
                f"McapLogger: rate_hz: {rate_hz} not allowed; allowed: >= {MIN_RATE_HZ:g} Hz "
                "(states and poses are logged at most once per tick)"
            )
        if compression not in ("zstd", "lz4", "none"):
            raise LogError(f"McapLogger: compression: {compression!r}; allowed zstd, lz4, none")
        if path is None and process is None:
            raise LogError("McapLogger: nothing to write to: give a path or a live view's process")
        self.path = Path(path) if path is not None else None
        self.rate_hz = float(rate_hz)
        self.joint_names = list(joint_names)
        self._last_state_k = -1
        self._last_state_ns = -1
        self._last_data: mujoco.MjData | None = None
        self._last_t = -math.inf
        self._closed = False
        self._pace = pace
        self.n_ticks = 0
        n_joints = len(self.joint_names)
        self._row_len = sum(f.size for fs in ts_fields(n_joints).values() for f in fs)
        log_path = None
        if self.path is not None:
            try:  # created (or emptied) here, so that a bad path fails in this process
                os.close(os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644))
            except OSError as exc:
                raise LogError(
                    f"{self.path}: cannot open the log for writing: {exc.strerror}"
                ) from exc
            log_path = str(self.path.resolve())
        self._proc = process if process is not None else WriterProcess()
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
            "log_path": log_path,
            "compression": compression,
            "n_joints": n_joints,
            "body_names": names,
            "nq": int(mj_model.nq),
            "nv": int(mj_model.nv),
            "metadata": {
                "scenario": {"path": str(scenario_path), "text": str(scenario_text)},
                "versions": versions(),
                "git": git_info(),
                "run": _json_values(run),
            },
        }
        self._send(_SETUP, 0, json.dumps(setup).encode())
        from sim.log.scene import static_scene

        try:
            scene = static_scene(mj_model, plan, t_ns=0).encode()
        except Exception as exc:  # leave a finished file that says why, then report it
            self.close({"ended": "error", "error": f"static scene: {exc!r}"})
            raise LogError(f"{self._name}: cannot build the static scene: {exc}") from exc
        self._send(_RAW, 0, b"\x00" + scene)

    @property
    def _name(self) -> str:
        return str(self.path) if self.path is not None else "live view"

    # -- writing ------------------------------------------------------------------------
    def _send(self, kind: int, t_ns: int, payload: bytes) -> None:
        """Queue one frame; tick rows are written in batches (see :meth:`WriterProcess.flush`)."""
        if self._closed:
            raise LogError(f"{self._name}: the logger is closed")
        try:
            self._proc.send(kind, t_ns, payload, flush=kind != _ROW)
        except LogError as exc:
            self._closed = True
            raise LogError(f"{self._name}: {exc}") from exc

    def tick(self, record: TickRecord, mj_data: mujoco.MjData) -> None:
        """Log one control tick (time series), and the state and poses at ``rate_hz``."""
        t = float(record.t)
        if not t >= self._last_t:
            raise LogError(f"{self._name}: tick time {t} s is before the previous {self._last_t} s")
        self._last_t = t
        t_ns = round(t * 1e9)
        row = record_row(record)
        if row.shape[0] != self._row_len:
            raise LogError(
                f"{self._name}: tick record has {row.shape[0]} values, expected "
                f"{self._row_len} for {len(self.joint_names)} joints"
            )
        self._send(_ROW, t_ns, row.tobytes())
        self.n_ticks += 1
        self._last_data = mj_data
        k = math.floor(float(mj_data.time) * self.rate_hz + 1e-6)
        if k > self._last_state_k:
            self._last_state_k = k
            self._log_state(mj_data)
        if self._pace is not None:
            wait = self._pace(float(mj_data.time))
            if wait > 0.0:
                self._proc.flush()  # what is queued is published while the loop waits
                time.sleep(wait)

    def _log_state(self, mj_data: mujoco.MjData) -> None:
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
        """Write the run summary and finish the file (summary section and index); the live
        view's server stops."""
        if self._closed:
            return
        summary = dict(summary or {})
        summary.setdefault("ended", "completed")
        summary.setdefault("log_ticks", self.n_ticks)
        try:
            if self._last_data is not None:
                self._log_state(self._last_data)  # the final state, if not logged yet
            self._send(_FINISH, 0, json.dumps(_json_values(summary)).encode())
        except (LogError, OSError):
            pass
        self._closed = True
        code = self._proc.close(timeout_s)
        if code != 0:
            raise LogError(f"{self._name}: the log writer failed (exit code {code})")

    def __enter__(self) -> McapLogger:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._closed:
            return
        if exc_type is None:
            self.close({"ended": "completed"})
        else:
            ended = "interrupted" if issubclass(exc_type, KeyboardInterrupt) else "error"
            self.close({"ended": ended, "error": f"{exc_type.__name__}: {exc}"})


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
        absent: the ``/ts`` fields of :data:`ADDED_FIELDS` that the log was written without
            (their arrays hold the default, not a measurement).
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
    absent: frozenset[str] = frozenset()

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


def _has_summary(f: IO[bytes]) -> bool:
    """Whether an open MCAP file has its summary section (a finished file)."""
    from mcap.exceptions import McapError
    from mcap.reader import SeekingReader

    try:
        return SeekingReader(f).get_summary() is not None
    except McapError:
        return False
    finally:
        f.seek(0)


class _Decoders:
    """Message decoders by schema: JSON (``json.loads``, a dict) or protobuf (the message
    class built from the schema's FileDescriptorSet by ``mcap-protobuf-support``)."""

    def __init__(self) -> None:
        self._by_schema: dict[int, Any] = {}
        self._protobuf: Any = None

    def __call__(self, schema: Schema | None, channel: Channel, data: bytes) -> Any:
        if channel.message_encoding == "json":
            return json.loads(data)
        sid = schema.id if schema is not None else 0
        decode = self._by_schema.get(sid)
        if decode is None:
            if self._protobuf is None:
                from mcap_protobuf.decoder import DecoderFactory

                self._protobuf = DecoderFactory()
            decode = self._protobuf.decoder_for(channel.message_encoding, schema)
            if decode is None:
                raise LogError(
                    f"channel {channel.topic}: message encoding {channel.message_encoding!r} "
                    "not readable; readable: json, protobuf"
                )
            self._by_schema[sid] = decode
        return decode(data)


def iter_messages(
    path: str | Path, topics: Sequence[str] | None = None
) -> Iterator[tuple[str, str, int, Any]]:
    """``(topic, schema_name, log_time_ns, message)`` in log-time order: ``message`` is a dict
    for JSON channels and a protobuf message for protobuf ones (:func:`as_dict` turns it into
    a dict).

    A file without its summary section (the writer was killed) is read from the start up to
    its last complete chunk, in file order (which is log-time order for our logs).
    """
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, SeekingReader

    decode = _Decoders()
    path = Path(path)
    with open(path, "rb") as f:
        if _has_summary(f):
            for schema, ch, msg in SeekingReader(f).iter_messages(topics=topics):
                name = schema.name if schema else ""
                yield ch.topic, name, msg.log_time, decode(schema, ch, msg.data)
            return
        n = 0
        try:
            it = NonSeekingReader(f).iter_messages(topics=topics, log_time_order=False)
            for schema, ch, msg in it:
                n += 1
                name = schema.name if schema else ""
                yield ch.topic, name, msg.log_time, decode(schema, ch, msg.data)
        except McapError:
            if n == 0 and f.tell() < 64:  # not even a header: not an MCAP file
                raise


def as_dict(message: dict[str, Any] | Message) -> dict[str, Any]:
    """A decoded message as a dict: JSON messages as they are, protobuf ones with their field
    names (every field present; times as ``{"sec", "nsec"}``, as in Foxglove's JSON)."""
    if isinstance(message, dict):
        return message
    from google.protobuf.json_format import MessageToDict

    doc = MessageToDict(message, preserving_proto_field_name=True,
                        always_print_fields_with_no_presence=True)  # fmt: skip
    return _times_as_sec_nsec(message, doc)


def _times_as_sec_nsec(message: Any, doc: Any) -> Any:
    """Replace ``google.protobuf.Timestamp``/``Duration`` strings (what ``MessageToDict``
    writes) with ``{"sec", "nsec"}``."""
    full = message.DESCRIPTOR.full_name
    if full in ("google.protobuf.Timestamp", "google.protobuf.Duration"):
        return {"sec": int(message.seconds), "nsec": int(message.nanos)}
    for fd in message.DESCRIPTOR.fields:
        if fd.message_type is None or fd.name not in doc:
            continue
        value = getattr(message, fd.name)
        if fd.is_repeated:
            doc[fd.name] = [_times_as_sec_nsec(v, d) for v, d in zip(value, doc[fd.name],
                                                                      strict=True)]  # fmt: skip
        else:
            doc[fd.name] = _times_as_sec_nsec(value, doc[fd.name])
    return doc


@dataclass(frozen=True)
class ChannelInfo:
    """One channel of a log: topic, encodings, schema name, JSON schema (empty for protobuf
    channels), message count."""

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
        json_schema = sch is not None and sch.encoding == "jsonschema" and sch.data
        doc = json.loads(sch.data) if sch is not None and json_schema else {}
        out.append(
            ChannelInfo(
                topic=ch.topic,
                message_encoding=ch.message_encoding,
                schema_name=sch.name if sch else "",
                schema_encoding=sch.encoding if sch else "",
                schema=doc,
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


#: Fields of ``/ts`` that logs written before them lack, and the value they read back as.
ADDED_FIELDS: dict[str, float | bool] = {"push_force": 0.0, "push_point": 0.0, "ik_bounded": False}


def _tf_poses(msg: Any) -> tuple[list[str], list[list[float]]]:
    """Child frame names and (x, y, z, qw, qx, qy, qz) rows of a FrameTransforms message
    (protobuf, or a dict in logs written before the SDK)."""
    if isinstance(msg, dict):
        tfs = msg["transforms"]
        names = [tr["child_frame_id"] for tr in tfs]
        rows = [
            [tr["translation"][k] for k in "xyz"] + [tr["rotation"][k] for k in "wxyz"]
            for tr in tfs
        ]
        return names, rows
    names = [tr.child_frame_id for tr in msg.transforms]
    rows = [
        [tr.translation.x, tr.translation.y, tr.translation.z,
         tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z]
        for tr in msg.transforms
    ]  # fmt: skip
    return names, rows


def read_log(path: str | Path) -> RunLog:
    """Read a whole log into a :class:`RunLog` (raises :class:`LogError` on a bad file).

    Reads logs written before the SDK too: JSON ``/tf``, ``/sim/state`` time named ``t``,
    and ``/ts`` without the :data:`ADDED_FIELDS` (read back as their defaults, named in
    ``RunLog.absent``).
    """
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
        absent: dict[str, set[str]] = {}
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
                if topic not in absent:
                    absent[topic] = {k for k in ADDED_FIELDS if k in cols and k not in msg}
                missing = absent[topic]
                for key, col in cols.items():
                    if key not in missing:
                        col.append(msg[key])
            elif topic == STATE_TOPIC:
                state_t.append(msg["time"] if "time" in msg else msg["t"])
                qpos.append(msg["qpos"])
                qvel.append(msg["qvel"])
            elif topic == TF_TOPIC:
                frames, rows = _tf_poses(msg)
                if not names:
                    names = frames
                tf_t.append(t_ns * 1e-9)
                tf_pose.append(rows)
    except McapError as exc:
        raise LogError(f"{path}: not a readable MCAP log: {exc}") from exc
    except (KeyError, TypeError, json.JSONDecodeError) as exc:
        raise LogError(f"{path}: unexpected message content: {exc!r}") from exc
    series = {}
    for topic, fs in fields.items():
        n = counts.get(topic, 0)
        series[topic] = {
            f.key: np.full((n, f.size) if f.size > 1 else n, ADDED_FIELDS[f.key])
            if f.key in absent.get(topic, ())
            else _as_array(raw[topic][f.key], f)
            for f in fs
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
        absent=frozenset(absent.get(TS_TOPIC, ())),
    )

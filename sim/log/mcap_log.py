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
  QP); numbers have a resolution of 1e-9 of their unit (see
  :class:`sim.log.mcap_writer._TopicFormatter`), weights are exact, NaN is written as ``null``.
- ``/sim/state`` (``heeltoe.SimState``): ``t``, ``qpos``, ``qvel`` exactly (17 digits) at
  ``rate_hz``, for replay without re-simulating.
- metadata records ``scenario`` (path, text), ``versions``, ``git``, ``run`` (robot, joint
  and body names, rates, what the run loop passed) and, at close, ``summary`` (the run
  summary; ``ended`` says how the run ended). ``run`` and ``summary`` values are JSON text.

Cost: serialising ~200 floats to JSON takes ~50-100 us in CPython, a third of a control tick,
so the run loop's process only packs each tick into one float64 row (~10 us) and writes it to
a pipe; a child process (``python -m sim.log.mcap_writer``) formats the JSON and writes the chunked,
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
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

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
class McapLogger:
    """Writes a run to an MCAP file (see the module docstring for the layout).

    Args:
        path: output ``.mcap`` file (its directory must exist).
        mj_model: the simulated ``mujoco.MjModel`` (bodies for ``/tf``, geoms for ``/scene``).
        scenario_text, scenario_path: the scenario file's text and path.
        plan: the :class:`planner.plan.Plan` (footprints and reference paths), or None.
        joint_names: actuated joint names in the order of ``TickRecord.q``.
        rate_hz: rate of ``/tf``, ``/sim/state`` and the ``/scene/markers`` (>= 100 Hz; at
            most once per tick; the ``/ts`` time series are written every tick).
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
        if not rate_hz >= MIN_RATE_HZ:
            raise LogError(
                f"McapLogger: rate_hz: {rate_hz} not allowed; allowed: >= {MIN_RATE_HZ:g} Hz "
                "(states and poses are logged at most once per tick)"
            )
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
                [sys.executable, "-m", "sim.log.mcap_writer", "--writer-fd", str(fd)],
                stdin=subprocess.PIPE,
                bufsize=0,  # unbuffered: _flush() writes the batches itself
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
                "versions": versions(),
                "git": git_info(),
                "run": _json_values(run),
            },
        }
        self._send(_SETUP, 0, json.dumps(setup).encode())
        from sim.log.scene import static_scene

        try:
            scene = static_scene(mj_model, plan, t_ns=0)
        except Exception as exc:  # leave a finished file that says why, then report it
            self.close({"ended": "error", "error": f"static scene: {exc!r}"})
            raise LogError(f"{self.path}: cannot build the static scene: {exc}") from exc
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

"""The live view: a run, or a recorded log, served to Foxglove over its WebSocket protocol.

``heeltoe run SCENARIO --live`` starts Foxglove SDK's WebSocket server on 127.0.0.1 before
planning (in the log writer's child process, :class:`sim.log.mcap_log.WriterProcess`), and
publishes there the channels of the log while the run simulates: paced at real time by
:class:`RealTimePacer` (the run loop waits when it is ahead), or as fast as it runs with
``--live-fast``. ``heeltoe replay RUN.mcap --live`` (:func:`serve_log`) serves a recorded
log's messages the same way, paced by their log times. In Foxglove: Open connection ->
Foxglove WebSocket -> the printed ``ws://`` address; the shipped layout
(:data:`sim.viewer.layout.LAYOUT_PATH`) arranges the panels. The server speaks the SDK's
protocol (subprotocol ``foxglove.sdk.v1``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from foxglove.websocket import ServerListener

from sim.log.mcap_log import LogError, WriterProcess
from sim.log.mcap_writer import LIVE_HOST, LIVE_LINGER_S, SCENE_TOPIC

if TYPE_CHECKING:
    from collections.abc import Iterator

    from foxglove.websocket import ChannelView, Client
    from mcap.records import Channel as McapChannel
    from mcap.records import Message as McapMessage
    from mcap.records import Schema as McapSchema

#: The port Foxglove's app suggests for a WebSocket connection.
DEFAULT_PORT = 8765


def check_port(port: int, flag: str = "--live-port") -> int:
    """``port`` if it is a TCP port number (0 picks a free one); a one-line LogError otherwise."""
    if not 0 <= port <= 65535:
        raise LogError(f"{flag}: {port} not allowed; allowed: 0 (a free port) to 65535")
    return port


def url(port: int) -> str:
    return f"ws://{LIVE_HOST}:{port}"


def _stderr(text: str) -> None:
    sys.stderr.write(text + "\n")
    sys.stderr.flush()


class RealTimePacer:
    """How long the run loop waits so that simulated time keeps pace with the wall clock.

    Called with each tick's simulated time (s); returns the seconds to wait (0 when the loop
    is behind, or less than ``min_wait_s`` ahead: the loop then waits in fewer, longer
    sleeps). A loop more than ``behind_s`` behind real time is told once, through
    ``notify``, that the machine is too slow for real time, and the schedule restarts from
    there (the loop never runs faster than real time to catch up).
    """

    def __init__(
        self,
        speed: float = 1.0,
        *,
        notify: Callable[[str], None] | None = None,
        behind_s: float = 0.25,
        min_wait_s: float = 1e-3,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        if not speed > 0:
            raise LogError(f"RealTimePacer: speed {speed} not allowed; allowed: > 0")
        self.speed = float(speed)
        self.notify = notify
        self.behind_s = float(behind_s)
        self.min_wait_s = float(min_wait_s)
        self.clock = clock
        self._start: tuple[float, float] | None = None  # (wall, sim) of the schedule's origin
        self._first: tuple[float, float] | None = None
        #: whether the loop fell behind real time (the notice was given)
        self.behind = False
        self.waited_s = 0.0

    def __call__(self, t_sim: float) -> float:
        now = self.clock()
        if self._start is None:
            self._start = self._first = (now, float(t_sim))
            return 0.0
        wall0, sim0 = self._start
        wait = wall0 + (t_sim - sim0) / self.speed - now
        if wait < -self.behind_s:
            if not self.behind:
                self.behind = True
                assert self._first is not None  # set with the schedule's first origin
                first_wall, first_sim = self._first
                rtf = (t_sim - first_sim) / max(now - first_wall, 1e-9)
                if self.notify is not None:
                    self.notify(
                        f"live view: this machine simulates at x{rtf:.2f} real time, slower "
                        "than real time; publishing as fast as the simulation runs"
                    )
            self._start = (now, float(t_sim))  # restart the schedule: no catching up
            return 0.0
        if wait < self.min_wait_s:
            return 0.0
        self.waited_s += wait
        return wait


class LiveView:
    """The live view of a run: the writer child serving on 127.0.0.1:``port`` (0: a free port).

    Start it before planning (a busy port is a one-line :class:`LogError`, nothing is
    planned); hand :attr:`process` and :attr:`pace` to :class:`sim.log.mcap_log.McapLogger`;
    :meth:`close` (also when the run never started) stops the server.
    """

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        fast: bool = False,
        notify: Callable[[str], None] | None = _stderr,
    ) -> None:
        self.process = WriterProcess(live_port=check_port(port))
        assert self.process.port is not None  # a writer with a live port reports the port
        self.port = int(self.process.port)
        self.url = url(self.port)
        self.pace = None if fast else RealTimePacer(notify=notify)

    def banner(self) -> str:
        """What ``heeltoe run --live`` prints: the address, and how to open it."""
        from sim.viewer.layout import LAYOUT_PATH

        pace = "as fast as it simulates" if self.pace is None else "at real time"
        return (
            f"live view on {self.url} ({pace}): in Foxglove, Open connection > Foxglove "
            f"WebSocket > {self.url}; layout to import: {LAYOUT_PATH}"
        )

    def close(self) -> None:
        if not self.process.closed:
            self.process.close(timeout_s=30.0)


# --------------------------------------------------------------------------- recorded logs
class _Listener(ServerListener):
    """The server's listener: who subscribed, and whether ``/scene`` must be sent again."""

    def __init__(self) -> None:
        import threading

        self.subscribed = threading.Event()
        self.scene_wanted = threading.Event()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.subscribed.set()
        if channel.topic == SCENE_TOPIC:
            self.scene_wanted.set()


def _recorded_messages(path: Path) -> Iterator[tuple[McapSchema | None, McapChannel, McapMessage]]:
    """``(schema, channel, message)`` of a log in log-time order (a file cut short: its
    complete chunks, in file order)."""
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader, SeekingReader

    from sim.log.mcap_log import _has_summary

    with open(path, "rb") as f:
        try:
            if _has_summary(f):
                yield from SeekingReader(f).iter_messages()
                return
            yield from NonSeekingReader(f).iter_messages(log_time_order=False)
        except McapError as exc:
            if f.tell() < 64:
                raise LogError(f"{path}: not a readable MCAP log: {exc}") from exc


def _recorded_channels(path: Path) -> dict[int, tuple[McapSchema | None, McapChannel]]:
    """Channel id -> (schema, channel) of every channel of a log (from its summary section,
    or from a pass over a file cut short)."""
    from mcap.exceptions import McapError
    from mcap.reader import SeekingReader

    from sim.log.mcap_log import _has_summary

    with open(path, "rb") as f:
        if _has_summary(f):
            try:
                summary = SeekingReader(f).get_summary()
            except McapError as exc:
                raise LogError(f"{path}: not a readable MCAP log: {exc}") from exc
            assert summary is not None  # _has_summary found it
            return {
                cid: (summary.schemas.get(ch.schema_id), ch)
                for cid, ch in sorted(summary.channels.items())
            }
    out: dict[int, tuple[McapSchema | None, McapChannel]] = {}
    for schema, ch, _msg in _recorded_messages(path):
        out.setdefault(ch.id, (schema, ch))
    return out


def serve_log(
    path: str | Path,
    port: int = DEFAULT_PORT,
    *,
    speed: float = 1.0,
    wait_for_client: bool = True,
    notify: Callable[[str], None] | None = _stderr,
) -> int:
    """Serve a recorded log live: its channels, with their schemas and encodings as recorded
    (so logs written before the SDK serve too), each message at its log time scaled by
    ``1 / speed``. Waits for a client's first subscription (``wait_for_client``), plays the
    log once, stops the server; Ctrl-C stops it cleanly. Returns the messages published."""
    import foxglove
    from foxglove import Channel, Schema
    from foxglove.websocket import Capability

    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such log file")
    if not speed > 0:
        raise LogError(f"serve_log: speed {speed} not allowed; allowed: > 0")
    listener = _Listener()
    ctx = foxglove.Context()
    try:
        server = foxglove.start_server(
            name="heeltoe replay", host=LIVE_HOST, port=check_port(port), context=ctx,
            capabilities=[Capability.Time], server_listener=listener,
        )  # fmt: skip
    except RuntimeError as exc:
        what = str(exc).removeprefix("FoxgloveError: ")
        raise LogError(
            f"--live-port {port}: cannot serve {path} on {LIVE_HOST}:{port}: {what}"
        ) from None
    n = 0
    try:
        recorded = _recorded_channels(path)
        if not recorded:
            raise LogError(f"{path}: the log has no channels to serve")
        channels = {}  # every channel advertised before the first message
        for cid, (schema, ch) in recorded.items():
            sch: Schema | dict[str, Any] = {}
            if schema is not None:
                sch = Schema(name=schema.name, encoding=schema.encoding, data=schema.data)
            channels[cid] = Channel(ch.topic, schema=sch, message_encoding=ch.message_encoding,
                                    context=ctx)  # fmt: skip
        if notify is not None:
            wait = ", waiting for a client" if wait_for_client else ""
            from sim.viewer.layout import LAYOUT_PATH

            notify(
                f"serving {path.name} on {url(server.port)}{wait} (Ctrl-C stops): in Foxglove, "
                f"Open connection > Foxglove WebSocket; layout to import: {LAYOUT_PATH}"
            )
        while wait_for_client and not listener.subscribed.wait(0.1):
            pass
        scene: tuple[Any, bytes, int] | None = None
        wall0, t0 = time.perf_counter(), None
        last_time_ns = -1
        for _schema, ch, msg in _recorded_messages(path):
            out = channels[ch.id]
            if t0 is None:
                t0 = msg.log_time
            lag = (msg.log_time - t0) * 1e-9 / speed - (time.perf_counter() - wall0)
            if lag > 1e-3:
                time.sleep(lag)
            out.log(msg.data, log_time=msg.log_time)
            n += 1
            if ch.topic == SCENE_TOPIC:
                scene = (out, msg.data, msg.log_time)
            if msg.log_time >= last_time_ns + 10_000_000:
                server.broadcast_time(msg.log_time)
                last_time_ns = msg.log_time
            if scene is not None and listener.scene_wanted.is_set():
                listener.scene_wanted.clear()
                scene[0].log(scene[1], log_time=scene[2])
        time.sleep(LIVE_LINGER_S)  # the server sends what it queued, then stops
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    if notify is not None:
        notify(f"served {n} messages of {path.name}")
    return n

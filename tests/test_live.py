"""The live view: a real WebSocket client (the ``websockets`` package) on 127.0.0.1 speaking
Foxglove's WebSocket protocol (subprotocol ``foxglove.sdk.v1``) to the SDK's server that
``heeltoe run --live`` and ``heeltoe replay --live`` start.

The client reads the server's advertisement, subscribes, and decodes the binary message
frames (opcode 1: subscription id u32, log time u64, payload) with the advertised schemas
(protobuf FileDescriptorSets, base64); what it receives is compared with the simulation's
state and with the log written in the same run.
"""

from __future__ import annotations

import asyncio
import base64
import json
import re
import signal
import socket
import struct
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from log_fixtures import SCENARIO_PATH, stand_old_format, walk_log
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory

from sim.log.mcap_log import MARKERS_TOPIC, SCENE_TOPIC, STATE_TOPIC, TF_TOPIC, TS_TOPIC, read_log
from sim.viewer.live import RealTimePacer

websockets = pytest.importorskip("websockets")

ROOT = Path(__file__).resolve().parent.parent
SUBPROTOCOL = "foxglove.sdk.v1"
ADDRESS = re.compile(r"ws://127\.0\.0\.1:(\d+)")


class FoxgloveClient:
    """A minimal client of Foxglove's WebSocket protocol: advertisements, subscriptions and
    message frames, kept per topic as (log time ns, payload bytes)."""

    def __init__(self, ws) -> None:
        self.ws = ws
        self.channels: dict[str, dict] = {}
        self.messages: dict[str, list[tuple[int, bytes]]] = {}
        self.server_info: dict = {}
        self._subs: dict[int, str] = {}
        self.times: list[int] = []

    @classmethod
    async def connect(cls, port: int, timeout_s: float = 60.0) -> FoxgloveClient:
        deadline = asyncio.get_running_loop().time() + timeout_s
        while True:
            try:
                ws = await websockets.connect(
                    f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], max_size=None
                )
                return cls(ws)
            except OSError:
                if asyncio.get_running_loop().time() > deadline:
                    raise
                await asyncio.sleep(0.1)

    async def _handle(self, frame) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg["op"] == "serverInfo":
                self.server_info = msg
            elif msg["op"] == "advertise":
                for ch in msg["channels"]:
                    self.channels[ch["topic"]] = ch
            return
        if frame[0] == 1:  # MessageData
            sub, t_ns = struct.unpack_from("<IQ", frame, 1)
            self.messages.setdefault(self._subs[sub], []).append((t_ns, bytes(frame[13:])))
        elif frame[0] == 2:  # Time
            self.times.append(struct.unpack_from("<Q", frame, 1)[0])

    async def wait_for_channels(self, topics, timeout_s: float = 120.0) -> None:
        async with asyncio.timeout(timeout_s):
            while not set(topics) <= set(self.channels):
                await self._handle(await self.ws.recv())

    async def subscribe(self, topics) -> None:
        subs = []
        for i, topic in enumerate(topics, start=len(self._subs) + 1):
            self._subs[i] = topic
            subs.append({"id": i, "channelId": self.channels[topic]["id"]})
        await self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    async def receive_until_closed(self, timeout_s: float) -> None:
        """Everything the server sends until it closes the connection."""
        async with asyncio.timeout(timeout_s):
            try:
                while True:
                    await self._handle(await self.ws.recv())
            except websockets.ConnectionClosed:
                pass

    async def receive(self, topic: str, n: int, timeout_s: float = 60.0) -> None:
        async with asyncio.timeout(timeout_s):
            while len(self.messages.get(topic, [])) < n:
                await self._handle(await self.ws.recv())

    def decoder(self, topic: str):
        ch = self.channels[topic]
        assert ch["encoding"] == ch["schemaEncoding"] == "protobuf"
        schema = Schema(id=ch["id"], name=ch["schemaName"], encoding="protobuf",
                        data=base64.b64decode(ch["schema"]))  # fmt: skip
        return DecoderFactory().decoder_for("protobuf", schema)


def _log_messages(path: Path, topic: str) -> dict[int, bytes]:
    with open(path, "rb") as f:
        return {m.log_time: m.data for _s, _c, m in make_reader(f).iter_messages(topics=[topic])}


async def _read_address(stream, lines: list[str], timeout_s: float = 120.0) -> int:
    async with asyncio.timeout(timeout_s):
        while True:
            line = (await stream.readline()).decode()
            if not line:
                raise AssertionError("the process ended before printing its address:\n" +
                                     "".join(lines))  # fmt: skip
            lines.append(line)
            found = ADDRESS.search(line)
            if found:
                return int(found.group(1))


async def _drain(stream, lines: list[str]) -> None:
    while line := await stream.readline():
        lines.append(line.decode())


async def _serve_live(
    command: list[str], channels: list[str], subscribe: list[str], timeout_s: float = 300.0
):
    """``heeltoe COMMAND --live --live-port 0`` in a process of its own: a client connects as
    soon as the server says its address (a run is still planning), waits for ``channels`` to
    be advertised, subscribes to ``subscribe`` and receives until the server closes. Returns
    (client, port, exit status, stdout, stderr)."""
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "sim.cli", *command, "--live", "--live-port", "0",
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT,
    )  # fmt: skip
    err: list[str] = []
    try:
        port = await _read_address(proc.stderr, err)
        drain = asyncio.ensure_future(_drain(proc.stderr, err))
        client = await FoxgloveClient.connect(port)
        await client.wait_for_channels(channels)
        await client.subscribe(subscribe)
        await client.receive_until_closed(timeout_s=timeout_s)
        out = await proc.stdout.read()
        code = await proc.wait()
        await drain
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    return client, port, code, out.decode(), "".join(err)


def test_run_live_serves_the_run_and_its_summary_is_unchanged(tmp_path):
    """``heeltoe run talos_short --live --live-port 0 --log``: the client connects while the
    run plans, is advertised /tf and /scene, subscribes, and decodes FrameTransforms whose
    base pose is the simulated one (the log's exact /sim/state) and which are the log's own
    messages; the server closes at the end; the summary equals the run without --live."""
    log_path = tmp_path / "live.mcap"
    client, port, code, out, err = asyncio.run(_serve_live(
        ["run", str(SCENARIO_PATH), "--no-progress", "--log", str(log_path)],
        [TF_TOPIC, SCENE_TOPIC, MARKERS_TOPIC, TS_TOPIC], [TF_TOPIC, SCENE_TOPIC],
    ))  # fmt: skip
    assert code == 0, err
    assert f"live view on ws://127.0.0.1:{port} (at real time)" in err
    assert client.server_info["name"] == "heeltoe"
    assert client.channels[TF_TOPIC]["schemaName"] == "foxglove.FrameTransforms"
    assert client.channels[SCENE_TOPIC]["schemaName"] == "foxglove.SceneUpdate"
    assert client.channels[TS_TOPIC]["encoding"] == "json"
    summary = json.loads(out)
    _path, walked = walk_log()  # the same scenario without --live
    for key in walked:
        if key != "real_time_factor":
            assert summary[key] == walked[key], key
    # paced: never faster than real time (unpaced, this walk runs at x1.4-2 here)
    assert summary["real_time_factor"] <= 1.01
    log = read_log(log_path)
    assert log.summary == {**summary, "log_ticks": log.counts[TS_TOPIC]}
    # the transforms: decoded with the advertised schema, the simulated base pose
    decode = client.decoder(TF_TOPIC)
    tfs = client.messages[TF_TOPIC]
    state = {round(t * 1e9): i for i, t in enumerate(log.state_t)}
    assert len(tfs) > 400  # ~100 Hz over 5.4 s (the client joined during planning)
    logged = _log_messages(log_path, TF_TOPIC)
    for t_ns, payload in tfs:
        tf = decode(payload)
        base = tf.transforms[0]
        assert base.child_frame_id == "base_link" and base.parent_frame_id == "world"
        qpos = log.qpos[state[t_ns]]
        p, q = base.translation, base.rotation
        np.testing.assert_array_equal([p.x, p.y, p.z], qpos[0:3])
        assert abs(np.dot([q.w, q.x, q.y, q.z], qpos[3:7])) == pytest.approx(1.0, abs=1e-12)
        assert payload == logged[t_ns]  # the log's own message
    assert tfs[-1][0] == round(log.state_t[-1] * 1e9)  # up to the final state
    scene = client.decoder(SCENE_TOPIC)(client.messages[SCENE_TOPIC][0][1])
    assert {"ground", "plan", "robot/base_link"} <= {e.id for e in scene.entities}
    assert client.times and client.times[-1] >= tfs[-2][0]  # the server's clock: sim time


def test_live_server_stops_cleanly_on_a_fall(tmp_path):
    """A live run that falls (talos_short pushed 60 N s sideways, served as fast as possible):
    exit status 1 with the fall in its summary, the server closes the client's connection,
    the client has the transforms up to the fallen state, and the log is complete."""
    log_path = tmp_path / "fall.mcap"
    client, _port, code, out, err = asyncio.run(_serve_live(
        ["run", str(SCENARIO_PATH), "--no-progress", "--live-fast", "--push", "1.0,0,600,0,0.1",
         "--log", str(log_path)],
        [TF_TOPIC], [TF_TOPIC],
    ))  # fmt: skip
    assert code == 1, err
    assert "(as fast as it simulates)" in err and "the robot fell at t = " in err
    summary = json.loads(out)
    assert summary["ended"] == "fell" and summary["fall_time_s"] > 1.0
    log = read_log(log_path)
    assert log.complete and log.summary["ended"] == "fell"
    tfs = client.messages[TF_TOPIC]
    assert tfs and tfs[-1][0] == round(log.state_t[-1] * 1e9)  # up to the fallen state
    assert log.state_t[-1] == pytest.approx(summary["fall_time_s"], abs=0.011)


def _free_port() -> tuple[socket.socket, int]:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    return s, s.getsockname()[1]


def test_busy_port_is_a_one_line_error_before_planning(tmp_path):
    blocker, port = _free_port()
    log_path = tmp_path / "never.mcap"
    with blocker:
        proc = subprocess.run(
            [sys.executable, "-m", "sim.cli", "run", "talos_short", "--live", "--live-port",
             str(port), "--log", str(log_path)],
            capture_output=True, text=True, cwd=ROOT, check=False,
        )  # fmt: skip
    assert proc.returncode == 2
    err = proc.stderr.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"heeltoe run: error: --live-port {port}: cannot serve the live view")
    assert "in use" in err
    assert not log_path.exists()  # nothing planned, nothing written


def test_live_flags_are_checked(capsys):
    from sim.cli import main

    assert main(["run", "talos_short", "--live-fast"]) == 2
    assert "--live-port and --live-fast need --live" in capsys.readouterr().err
    assert main(["run", "talos_short", "--live", "--live-port", "70000"]) == 2
    assert "--live-port: 70000 not allowed" in capsys.readouterr().err


def test_ctrl_c_stops_the_live_server_cleanly(tmp_path):
    """A run serving live (a standing robot paced at real time, in its own process) gets
    SIGINT: the log closes as interrupted and the server closes the client's connection."""
    script = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        import log_fixtures
        from sim.viewer.live import LiveView
        view = LiveView(0)
        print(view.url, flush=True)
        log_fixtures.stand({str(tmp_path / "int.mcap")!r}, 600_000, process=view.process,
                           pace=view.pace)
        """
    )
    log_path = tmp_path / "int.mcap"

    async def scenario():
        t0 = time.perf_counter()
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-c", script, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            cwd=ROOT,
        )  # fmt: skip
        lines: list[str] = []
        try:
            port = await _read_address(proc.stdout, lines)
            client = await FoxgloveClient.connect(port)
            await client.wait_for_channels([TF_TOPIC])
            await client.subscribe([TF_TOPIC])
            await client.receive(TF_TOPIC, 20)  # 0.2 s at real time
            await asyncio.sleep(0.5)
            proc.send_signal(signal.SIGINT)
            wall_s = time.perf_counter() - t0
            await client.receive_until_closed(timeout_s=60)
            code = await proc.wait()
        finally:
            if proc.returncode is None:
                proc.kill()
                await proc.wait()
        return client, code, wall_s

    client, code, wall_s = asyncio.run(scenario())
    assert code != 0  # KeyboardInterrupt ended the script
    log = read_log(log_path)
    assert log.complete and log.summary["ended"] == "interrupted"
    n = len(client.messages[TF_TOPIC])
    assert 20 <= n <= log.counts[TF_TOPIC]
    assert 0.2 <= log.state_t[-1] <= wall_s


@pytest.mark.parametrize("layout", ["sdk", "before the sdk"])
def test_replay_live_serves_a_recorded_log(tmp_path, layout):
    """``heeltoe replay LOG --live``: the recorded channels with their schemas, each message
    as recorded, in log-time order; the server closes at the end of the log."""
    if layout == "sdk":
        path = walk_log()[0]
        speed = ["--slow-motion", "0.2"]  # five times faster than real time
    else:
        path = tmp_path / "old.mcap"
        stand_old_format(path, 300)
        speed = []

    topics = [TF_TOPIC, STATE_TOPIC]
    client, _port, code, _out, err = asyncio.run(
        _serve_live(["replay", str(path), *speed], topics, topics, timeout_s=120)
    )
    assert code == 0, err
    for topic in (TF_TOPIC, STATE_TOPIC):
        logged = _log_messages(path, topic)
        got = client.messages[topic]
        assert [t for t, _ in got] == sorted(logged)  # every message, in order
        assert all(payload == logged[t] for t, payload in got)
    want = "protobuf" if layout == "sdk" else "json"
    assert client.channels[TF_TOPIC]["encoding"] == want


def test_pacer_waits_until_real_time_and_says_when_it_cannot():
    """The pacer against a fake clock: ahead of real time it returns the wait; behind by more
    than its tolerance it says so once and restarts its schedule (no catching up)."""
    now = [100.0]
    notes: list[str] = []
    pacer = RealTimePacer(notify=notes.append, behind_s=0.25, min_wait_s=5e-4,
                          clock=lambda: now[0])  # fmt: skip
    assert pacer(0.0) == 0.0  # the schedule starts at the first tick
    now[0] += 0.0004
    assert pacer(0.001) == pytest.approx(0.0006)
    now[0] += 0.0006  # it waited
    assert pacer(0.0012) == 0.0  # less than min_wait_s ahead: no sleep yet
    now[0] = 100.0 + 2.0  # the loop took 2 s for the next 1 s of simulation
    assert pacer(1.0) == 0.0 and pacer.behind
    assert len(notes) == 1 and "x0.50 real time" in notes[0]
    now[0] += 0.5
    assert pacer(1.6) == pytest.approx(0.1)  # the schedule restarted at (t = 1 s, 2 s)
    now[0] += 5.0
    pacer(2.0)
    assert len(notes) == 1  # said once
    fast = RealTimePacer(speed=2.0, clock=lambda: now[0])
    fast(0.0)
    assert fast(1.0) == pytest.approx(0.5)


def test_pacer_paces_a_loop_at_real_time():
    """On the real clock: 0.3 s of 1 ms ticks take at least 0.3 s of wall time."""
    import time

    pacer = RealTimePacer()
    t0 = time.perf_counter()
    for k in range(301):
        wait = pacer(k * 1e-3)
        if wait:
            time.sleep(wait)
    assert time.perf_counter() - t0 >= 0.3 - 2e-3

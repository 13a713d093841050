"""MCAP logs read back with the mcap reader: schemas, time stamps, values, interrupted runs.

The logs come from real MuJoCo runs (Talos standing under a PD hold, tests/log_fixtures.py);
every check compares what the reader decodes with what the run wrote. The Foxglove channels
(protobuf, written with Foxglove's SDK) are decoded with the mcap reader's protobuf support
(``mcap-protobuf-support``); logs in the layout written before the SDK still read back.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest
from log_fixtures import (
    SCENARIO_PATH,
    foxglove_schema_errors,
    schema_errors,
    stand,
    stand_old_format,
    walk_log,
)
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import SeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory

from sim.cli.info import describe
from sim.log import foxglove as fx
from sim.log.mcap_log import (
    MARKERS_TOPIC,
    SCENE_TOPIC,
    STATE_TOPIC,
    TF_TOPIC,
    TS_TOPIC,
    LogError,
    McapLogger,
    as_dict,
    channels,
    iter_messages,
    read_log,
)
from sim.log.mcap_writer import Field, _TopicFormatter
from sim.summary import summary_from_log

N_TICKS = 250
RATE_HZ = 100.0
# Time series are written to 1e-9 of their unit (9 significant digits in rows with a NaN).
RTOL = 1e-8
ATOL = 1e-9


@pytest.fixture(scope="module")
def standing(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "stand.mcap"
    run = stand(path, N_TICKS, rate_hz=RATE_HZ)
    return path, run


def test_file_is_chunked_compressed_with_summary_and_index(standing):
    path, _ = standing
    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
    assert summary is not None
    assert summary.chunk_indexes, "no chunk index"
    assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
    assert all(c.message_index_length > 0 for c in summary.chunk_indexes)
    assert summary.statistics.message_count == sum(c.count for c in channels(path))


SDK_TOPICS = {
    TF_TOPIC: "foxglove.FrameTransforms",
    SCENE_TOPIC: "foxglove.SceneUpdate",
    MARKERS_TOPIC: "foxglove.SceneUpdate",
}


def test_channels_use_the_sdk_types_and_json_schemas(standing):
    """/tf, /scene, /scene/markers carry the SDK's own protobuf types with the SDK's schemas;
    /ts and /sim/state are JSON with JSON schemas that Foxglove can load."""
    import foxglove.messages

    path, _ = standing
    info = {c.topic: c for c in channels(path)}
    assert set(info) == {*SDK_TOPICS, TS_TOPIC, STATE_TOPIC}
    with open(path, "rb") as f:
        summary = SeekingReader(f).get_summary()
    schemas = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
    for topic, name in SDK_TOPICS.items():
        c = info[topic]
        assert (c.schema_name, c.message_encoding, c.schema_encoding) == (
            name,
            "protobuf",
            "protobuf",
        )
        sdk = getattr(foxglove.messages, name.split(".")[1]).get_schema()
        assert schemas[topic].data == sdk.data  # the SDK's FileDescriptorSet
    for topic in (TS_TOPIC, STATE_TOPIC):
        c = info[topic]
        assert (c.message_encoding, c.schema_encoding) == ("json", "jsonschema")
        assert c.schema["title"] == c.schema_name
        assert foxglove_schema_errors(c.schema) == [], c.topic  # Foxglove can load it
    assert info[TS_TOPIC].count == N_TICKS
    n_state = int(N_TICKS / 1000 * RATE_HZ) + 1  # every 10 ms from t = 0, plus the final state
    assert info[TF_TOPIC].count == info[STATE_TOPIC].count == n_state


class JsonAsBytes(McapDecoderFactory):
    """JSON channels "decoded" to their bytes, which the tests parse strictly themselves."""

    def decoder_for(self, message_encoding, schema):
        return (lambda data: data) if message_encoding == "json" else None


def _reject_constant(name: str) -> None:
    pytest.fail(f"non-JSON constant {name} in a message")


@pytest.mark.parametrize("which", ["standing", "walking"])
def test_every_message_decodes_and_time_stamps_are_monotonic(standing, which):
    """JSON messages validate against their schema; protobuf ones decode with the mcap
    reader's protobuf support, with their header stamps equal to the log time."""
    path = standing[0] if which == "standing" else walk_log()[0]
    schemas = {c.topic: c.schema for c in channels(path)}
    last: dict[str, int] = {}
    seen: set[str] = set()
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory(), JsonAsBytes()])
        for _schema, ch, msg, proto in reader.iter_decoded_messages(log_time_order=False):
            if ch.topic in SDK_TOPICS:
                stamps = [tr.timestamp for tr in proto.transforms] if ch.topic == TF_TOPIC \
                    else [e.timestamp for e in proto.entities]  # fmt: skip
                assert stamps and all(
                    s.seconds * 1_000_000_000 + s.nanos == msg.log_time for s in stamps
                ), ch.topic
            else:
                # strict JSON: NaN/Infinity would break Foxglove's parser
                doc = json.loads(msg.data, parse_constant=_reject_constant)
                assert schema_errors(doc, schemas[ch.topic]) == [], ch.topic
                t = doc["t"] if ch.topic == TS_TOPIC else doc["time"]
                assert msg.log_time == round(t * 1e9)
            seen.add(ch.topic)
            assert msg.log_time >= last.get(ch.topic, -1), ch.topic
            last[ch.topic] = msg.log_time
    assert seen == set(schemas)


def test_schema_check_agrees_with_jsonschema_and_can_fail(standing):
    """The schema check used above accepts what the ``jsonschema`` package accepts (where
    installed) and rejects broken messages."""
    path, _ = standing
    schemas = {c.topic: c.schema for c in channels(path)}
    docs = {}
    for topic, _name, _t, doc in iter_messages(path):
        docs.setdefault(topic, doc)
    try:
        import jsonschema
    except ImportError:
        jsonschema = None
    docs = {topic: doc for topic, doc in docs.items() if topic in (TS_TOPIC, STATE_TOPIC)}
    for topic, doc in docs.items():
        if jsonschema is not None:
            jsonschema.Draft202012Validator.check_schema(schemas[topic])
            jsonschema.validate(doc, schemas[topic])
        assert schema_errors(doc, schemas[topic]) == []
    ts = dict(docs[TS_TOPIC])
    assert schema_errors({**ts, "phase": "X"}, schemas[TS_TOPIC])
    assert schema_errors({**ts, "q": ts["q"][:-1]}, schemas[TS_TOPIC])
    assert schema_errors({k: v for k, v in ts.items() if k != "t"}, schemas[TS_TOPIC])
    assert schema_errors({**ts, "extra": 1}, schemas[TS_TOPIC])
    state = dict(docs[STATE_TOPIC])
    assert schema_errors({**state, "time": "0"}, schemas[STATE_TOPIC])
    assert schema_errors({k: v for k, v in state.items() if k != "time"}, schemas[STATE_TOPIC])
    # and the Foxglove-loadability check can fail too
    assert foxglove_schema_errors(
        {"type": "object", "properties": {"x": {"type": ["number", "null"]}}}
    )
    assert foxglove_schema_errors(
        {"type": "object", "properties": {"a": {"type": "array", "items": {"type": "array"}}}}
    )


def test_time_series_equal_the_records(standing):
    path, run = standing
    log = read_log(path)
    recs = run.records
    t = np.array([r.t for r in recs])
    contact = body = joints = log.ts
    np.testing.assert_allclose(log.ts["t"], t, rtol=0, atol=1e-12)

    def same(logged, values):
        values = np.array(values, dtype=float)
        np.testing.assert_allclose(logged, values, rtol=RTOL, atol=ATOL, equal_nan=True)

    for side in ("r", "l"):
        same(contact[f"zmp_{side}_meas"], [getattr(r, f"zmp_{side}_meas") for r in recs])
        same(contact[f"zmp_{side}_meas_foot"], [getattr(r, f"zmp_{side}_meas_foot") for r in recs])
        same(contact[f"zmp_{side}_ref_foot"], [getattr(r, f"zmp_{side}_ref_foot") for r in recs])
        same(contact[f"zmp_{side}_ref"], [getattr(r.ref, f"zmp_{side}") for r in recs])
        same(contact[f"w_{side}_meas"], [getattr(r, f"w_{side}_meas") for r in recs])
        same(contact[f"w_{side}_ref"], [getattr(r.ref, f"w_{side}") for r in recs])
        same(contact[f"pitch_{side}_meas"], [getattr(r, f"pitch_{side}_meas") for r in recs])
        assert contact[f"contact_{side}_meas"].tolist() == [
            getattr(r, f"contact_{side}_meas") for r in recs
        ]
    assert contact["phase"].tolist() == [r.ref.phase for r in recs]
    same(body["com_meas"], [r.com_meas for r in recs])
    same(body["com_vel_meas"], [r.com_vel_meas for r in recs])
    same(body["com_ref"], [r.ref.com for r in recs])
    same(body["base_pos"], [r.base_pos for r in recs])
    same(body["base_quat"], [r.base_quat for r in recs])
    same(body["base_angvel"], [r.base_angvel for r in recs])
    for key in ("q", "qd", "tau_des", "tau_applied"):
        same(joints[key], [getattr(r, key) for r in recs])
    same(joints["qp_solve_time_s"], [r.qp_solve_time_s for r in recs])
    assert joints["qp_status"].tolist() == [r.qp_status for r in recs]
    assert joints["ik_bounded"].tolist() == [r.ik_bounded for r in recs]
    assert log.joint_names == run.joint_names
    # the standing robot really carries its weight on both feet
    assert np.all(contact["contact_r_meas"]) and np.all(contact["contact_l_meas"])
    np.testing.assert_allclose(contact["w_r_meas"] + contact["w_l_meas"], 1.0, atol=1e-9)


def test_state_and_tf_equal_the_simulation(standing):
    path, run = standing
    log = read_log(path)
    by_time = {round(s[0] * 1e9): s for s in run.states}
    assert len(log.state_t) == len(log.tf_t)
    for i, t in enumerate(log.state_t):
        time_, qpos, qvel, xpos, xquat = by_time[round(t * 1e9)]
        assert log.state_t[i] == time_
        np.testing.assert_array_equal(log.qpos[i], qpos)  # exact (17 significant digits)
        np.testing.assert_array_equal(log.qvel[i], qvel)
        np.testing.assert_allclose(log.tf_pos[i], xpos[1:], rtol=0, atol=1e-8)
        np.testing.assert_allclose(log.tf_quat[i], xquat[1:], rtol=0, atol=1e-8)
    assert log.body_names == [run.mj_model.body(i).name for i in range(1, run.mj_model.nbody)]


def test_metadata_records(standing):
    path, _ = standing
    log = read_log(path)
    assert log.scenario_text == SCENARIO_PATH.read_text()
    assert log.scenario_path == str(SCENARIO_PATH)
    versions = log.metadata["versions"]
    assert versions["mujoco"] == mujoco.__version__
    assert {"pin", "qpsolvers", "daqp", "osqp", "numpy", "mcap", "python"} <= set(versions)
    from importlib.metadata import version

    import pinocchio
    import qpsolvers

    assert versions["foxglove-sdk"] == version("foxglove-sdk")
    assert versions["pin"] == pinocchio.__version__
    assert versions["qpsolvers"] == qpsolvers.__version__
    assert "commit" in log.metadata["git"]
    assert log.run["robot"] == "talos" and log.run["rate_hz"] == RATE_HZ
    assert log.summary["ended"] == "completed"
    assert log.summary["log_ticks"] == N_TICKS
    extra = {k: json.loads(v) for k, v in log.metadata["controller"].items()}
    assert extra == {"kp": 3000.0, "kd": 30.0, "joints": log.joint_names[:2]}
    assert log.complete


def test_scene_has_ground_robot_and_curved_soles(standing):
    path, run = standing
    first = next(iter_messages(path, [SCENE_TOPIC]))
    _topic, _schema, t_ns, scene = first
    assert t_ns == 0
    ids = {e.id: e for e in scene.entities}
    assert "ground" in ids
    m = run.mj_model
    for side in ("right", "left"):
        g = m.geom(f"{side}_sole_geom")
        body = m.body(g.bodyid[0]).name
        ent = ids[f"robot/{body}"]
        assert ent.frame_id == body and ent.frame_locked
        # the exact sole mesh: as many triangles as MuJoCo's mesh has faces
        n_faces = int(m.mesh_facenum[g.dataid[0]])
        assert any(len(tri.indices) == 3 * n_faces for tri in ent.triangles)
    assert len(list(iter_messages(path, [SCENE_TOPIC]))) == 1  # static: one message only
    markers = [msg for _, _, _, msg in iter_messages(path, [MARKERS_TOPIC])]
    assert len(markers) == len(list(iter_messages(path, [TF_TOPIC])))
    assert all(msg.entities[0].id == "markers" for msg in markers)
    assert not any(msg.entities[0].arrows for msg in markers)  # no push: no arrow
    # the measured CoM marker is where the CoM was logged
    log = read_log(path)
    com = [msg.entities[0].spheres[-2].pose.position for msg in markers]
    com = np.array([[p.x, p.y, p.z] for p in com])
    # each marker message shows the last tick logged before the state it goes with
    idx = np.searchsorted(log.ts["t"], log.tf_t + 1e-9, side="right") - 1
    np.testing.assert_allclose(com, log.ts["com_meas"][idx], atol=2e-9)


def test_nan_is_written_as_null():
    fields = [
        Field("t"),
        Field("v", 3),
        Field("ok", kind="b"),
        Field("s", kind="e", choices=("a", "b")),
    ]
    fmt = _TopicFormatter(fields, 0)
    text = fmt(np.array([0.5, float("nan"), -float("inf"), 2.0, 1.0, 1.0]))
    doc = json.loads(text, parse_constant=_reject_constant)
    assert doc == {"t": 0.5, "v": [None, None, 2.0], "ok": True, "s": "b"}
    # finite rows: integer nano-units with an exponent, parsed back to the same floats
    text = fmt(np.array([0.003, -0.123456789, 1e-10, 2.5, 0.0, 0.0]))
    assert '"v":[-123456789e-9,0e-9,2500000000e-9]' in text
    assert json.loads(text) == {"t": 0.003, "v": [-0.123456789, 0.0, 2.5], "ok": False, "s": "a"}
    # magnitudes of 1e9 and more fall back to 9 significant digits
    assert json.loads(fmt(np.array([1.0, 3e9, 0.0, 0.0, 1.0, 0.0])))["v"][0] == 3e9


@pytest.mark.parametrize(
    ("exc", "ended"),
    [(RuntimeError("boom"), "error"), (KeyboardInterrupt(), "interrupted")],
)
def test_run_cut_short_leaves_a_complete_file(tmp_path, exc, ended):
    path = tmp_path / "cut.mcap"
    with pytest.raises(type(exc)):
        stand(path, 200, raise_at=60, exc=exc)
    log = read_log(path)
    assert log.complete
    assert log.summary["ended"] == ended
    assert log.summary["log_ticks"] == 60
    assert log.counts[TS_TOPIC] == 60
    # the last state the loop reached (stepped after tick 59, t = 60 ms) closes /sim/state
    assert log.state_t[-1] == pytest.approx(0.060, abs=1e-12)
    assert log.state_t[-2] == pytest.approx(0.050, abs=1e-12)


def test_run_loop_killed_without_closing(tmp_path):
    """The process dies (os._exit) mid-run: the writer still finishes the file."""
    path = tmp_path / "killed.mcap"
    script = textwrap.dedent(
        f"""
        import os, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        import log_fixtures, sim.log.mcap_log as ml
        real_tick = ml.McapLogger.tick
        def tick(self, rec, data):
            if self.n_ticks == 40:
                os._exit(9)
            real_tick(self, rec, data)
        ml.McapLogger.tick = tick
        log_fixtures.stand({str(path)!r}, 100)
        """
    )
    proc = subprocess.run([sys.executable, "-c", script], cwd=Path(__file__).parent.parent)
    assert proc.returncode == 9
    # the writer child may still be finishing: wait for the summary
    import time

    for _ in range(200):
        try:
            log = read_log(path)
            if log.complete:
                break
        except LogError:
            pass
        time.sleep(0.05)
    assert log.complete
    assert log.summary["ended"] == "aborted"
    # rows are written in batches, flushed with every /sim/state frame (10 ms): at most the
    # ticks since the last one are lost with the process
    assert 31 <= log.counts[TS_TOPIC] <= 40
    assert log.counts[STATE_TOPIC] == 4  # t = 0, 10, 20, 30 ms
    text = "\n".join(describe(path))
    assert "ended      aborted" in text
    assert "(recomputed from the log)" in text  # no tracking figures in an aborted summary


def test_truncated_file_reads_up_to_its_last_complete_chunk(tmp_path):
    """Both processes killed (e.g. SIGKILL of the group): no summary section, but the chunks
    already written still read back, in order, with the values that were logged."""
    path = tmp_path / "long.mcap"
    run = stand(path, 1500)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    log = read_log(cut)
    assert not log.complete and log.summary == {}
    n = log.counts[TS_TOPIC]
    assert 0 < n < 1500
    np.testing.assert_allclose(log.ts["t"], [r.t for r in run.records[:n]], atol=1e-12)
    np.testing.assert_allclose(log.ts["q"], [r.q for r in run.records[:n]], atol=ATOL)
    assert "INCOMPLETE" in describe(cut)[0]


def test_state_rate_is_configurable(tmp_path):
    path = tmp_path / "fast.mcap"
    stand(path, 100, rate_hz=250.0)
    log = read_log(path)
    # every 4 ms from t = 0 (25 states in 0..99 ms), plus the final state at 100 ms
    assert log.counts[TF_TOPIC] == log.counts[STATE_TOPIC] == 26
    np.testing.assert_allclose(np.diff(log.state_t[:-1]), 0.004, atol=1e-12)
    assert log.run["rate_hz"] == 250.0


def test_bad_output_path_is_a_clear_error(tmp_path):
    from log_fixtures import talos

    _robot, _sole, m, _pm = talos()
    bad = tmp_path / "no_such_dir" / "run.mcap"
    with pytest.raises(LogError, match="no_such_dir.*cannot open"):
        McapLogger(bad, mj_model=m, scenario_text="", scenario_path="x", plan=None, joint_names=[])
    with pytest.raises(LogError, match="rate_hz"):
        McapLogger(tmp_path / "a.mcap", mj_model=m, scenario_text="", scenario_path="x",
                   plan=None, joint_names=[], rate_hz=50.0)  # fmt: skip


def test_not_a_log_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_text("not an mcap file")
    with pytest.raises(LogError, match="bad.mcap"):
        read_log(bad)
    with pytest.raises(LogError, match="no such log"):
        read_log(tmp_path / "missing.mcap")


def test_frame_transforms_round_trip_through_protobuf():
    """The SDK's FrameTransforms, encoded and decoded with the schema's own descriptors:
    poses exact (doubles), quaternions reordered from w x y z to x y z w."""
    xpos = np.array([[0.1, 0.2, 0.3], [1.0, -2.0, 3e-9]])
    xquat = np.array([[1.0, 0.0, 0.0, 0.0], [0.5, 0.5, -0.5, 0.5]])
    msg = fx.frame_transforms(["a", "b"], 1_250_000_000, xpos, xquat)
    doc = as_dict(_decode(fx.FRAME_TRANSFORMS, msg.encode()))
    assert [tr["child_frame_id"] for tr in doc["transforms"]] == ["a", "b"]
    assert {tr["parent_frame_id"] for tr in doc["transforms"]} == {fx.WORLD_FRAME}
    assert doc["transforms"][1]["translation"] == {"x": 1.0, "y": -2.0, "z": 3e-9}
    assert doc["transforms"][1]["rotation"] == {"x": 0.5, "y": -0.5, "z": 0.5, "w": 0.5}
    assert doc["transforms"][0]["timestamp"] == {"sec": 1, "nsec": 250_000_000}


def _decode(schema_name: str, data: bytes):
    from mcap.records import Schema

    sch = fx.schema(schema_name)
    schema = Schema(id=1, name=sch.name, encoding=sch.encoding, data=sch.data)
    return DecoderFactory().decoder_for("protobuf", schema)(data)


def _rotate(q_xyzw, v):
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.array([q_xyzw.w, q_xyzw.x, q_xyzw.y, q_xyzw.z]))
    return R.reshape(3, 3) @ v


@pytest.mark.parametrize("force", [(0.0, 150.0, 0.0), (-40.0, 0.0, 0.0), (10.0, -20.0, 30.0)])
def test_push_arrow_points_along_the_force_to_the_pushed_point(force):
    """Foxglove draws an arrow from its pose along the pose's x axis: tail + length * x must
    land on the pushed point, along the force."""
    from sim.log.mcap_writer import PUSH_LENGTH_M, PUSH_M_PER_N, push_arrow

    force, point = np.array(force), np.array([0.3, -0.1, 1.0])
    arrow = _decode(fx.SCENE_UPDATE, fx.SceneUpdate(entities=[fx.scene_entity(
        "a", 0, arrows=[push_arrow(force, point)])]).encode()).entities[0].arrows[0]  # fmt: skip
    length = arrow.shaft_length + arrow.head_length
    expected = np.clip(np.linalg.norm(force) * PUSH_M_PER_N, *PUSH_LENGTH_M)
    assert length == pytest.approx(expected)
    x_axis = _rotate(arrow.pose.orientation, np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(x_axis, force / np.linalg.norm(force), atol=1e-12)
    tail = np.array([arrow.pose.position.x, arrow.pose.position.y, arrow.pose.position.z])
    np.testing.assert_allclose(tail + length * x_axis, point, atol=1e-12)
    assert push_arrow(np.zeros(3), point) is None


def test_walk_log_recomputes_the_run_summary():
    """Speed and tracking figures recomputed from the logged /ts series (definitions of
    docs/architecture.md and sim/summary.py, written out again here) equal the summary."""
    path, summary = walk_log()
    log = read_log(path)
    assert log.summary == {**summary, "log_ticks": summary_ticks(summary)}
    ts = log.ts
    t, base, com = ts["t"], ts["base_pos"], ts["com_meas"]
    assert len(t) == summary_ticks(summary)
    close = {"rel": 1e-7, "abs": 1e-9}
    # distance walked: each tick's displacement projected on the walking direction, the
    # direction in which the reference feet's midpoint, averaged over one stride
    # (2 x (ssp + dsp) = 1.6 s in talos_short, the record extended by its end values; a
    # convolution here), moves (central differences)
    w = round(0.8 / 1e-3)
    mid = 0.5 * (ts["foot_r_pos_ref"][:, :2] + ts["foot_l_pos_ref"][:, :2])
    padded = np.pad(mid, ((w, w), (0, 0)), mode="edge")
    kernel = np.ones(2 * w + 1) / (2 * w + 1)
    path = np.stack([np.convolve(padded[:, i], kernel, "valid") for i in (0, 1)], axis=1)
    tan = np.vstack([path[1] - path[0], (path[2:] - path[:-2]) / 2, path[-1] - path[-2]])
    norm = np.linalg.norm(tan, axis=1, keepdims=True)
    tan = np.divide(tan, norm, out=np.zeros_like(tan), where=norm > 1e-12)

    def along(xy):
        d = np.diff(xy[:, :2], axis=0)
        return np.r_[0.0, np.cumsum(np.sum(d * (tan[1:] + tan[:-1]) / 2, axis=1))]

    s_base = along(base)
    assert s_base[-1] == pytest.approx(summary["distance_m"], **close)
    # a straight walk: the x displacement while the feet walk
    assert s_base[-1] == pytest.approx(base[-1, 0] - base[0, 0], abs=0.01)
    # mean speed: from the plan's first lift-off to its last touch-down
    single = ~(ts["contact_r_ref"] & ts["contact_l_ref"])
    first, last = np.flatnonzero(single)[0], min(np.flatnonzero(single)[-1] + 1, len(t) - 1)
    v_mean = (s_base[last] - s_base[first]) / (t[last] - t[first])
    assert 3.6 * v_mean == pytest.approx(summary["mean_speed_kmh"], **close)
    # peak speed: the CoM's distance along its walk over one step period
    s_com = along(com)
    v_peak = np.max((s_com[w:] - s_com[:-w]) / (w * 1e-3))
    assert 3.6 * v_peak == pytest.approx(summary["peak_speed_kmh"], **close)
    # ZMP tracking of each support foot: measured ZMP in the measured sole frame against the
    # reference ZMP in the reference sole frame (mm); also in world coordinates
    errs, errs_w = {}, {}
    for side, s in (("right", "r"), ("left", "l")):
        sup = ts[f"contact_{s}_ref"] & ts[f"contact_{s}_meas"] & (ts[f"w_{s}_ref"] >= 0.25)
        d = (ts[f"zmp_{s}_meas_foot"] - ts[f"zmp_{s}_ref_foot"])[sup, :2]
        errs[side] = 1e3 * np.hypot(d[:, 0], d[:, 1])
        dw = (ts[f"zmp_{s}_meas"] - ts[f"zmp_{s}_ref"])[sup, :2]
        errs_w[side] = 1e3 * np.hypot(dw[:, 0], dw[:, 1])
        assert sup.sum() > 100  # the feet really supported the robot
    errs["all"] = np.concatenate([errs["right"], errs["left"]])
    for key, e in errs.items():
        assert np.sqrt(np.mean(e**2)) == pytest.approx(summary["zmp_rms_mm"][key], rel=1e-6)
        assert e.max() == pytest.approx(summary["zmp_peak_mm"][key], rel=1e-6)
    errs_w["all"] = np.concatenate([errs_w["right"], errs_w["left"]])
    for key, e in errs_w.items():
        assert np.sqrt(np.mean(e**2)) == pytest.approx(summary["zmp_world_rms_mm"][key], rel=1e-6)
    werr = ts["w_r_meas"] - ts["w_r_ref"]
    assert np.sqrt(np.mean(werr**2)) == pytest.approx(summary["weight_rms"], rel=1e-9)
    assert np.abs(werr).max() == pytest.approx(summary["weight_peak"], rel=1e-9)
    assert int(np.sum(ts["qp_status"] != "solved")) >= summary["qp_failures"] >= 0
    # the share of ticks with the IK at a bound, from the logged flags (standing start excluded)
    bounded = ts["ik_bounded"][t >= 0.5 - 1e-9]
    assert 100 * bounded.mean() == pytest.approx(summary["ik_bounded_pct"], abs=1e-9)
    # heeltoe info recomputes the same figures through sim.summary
    again = summary_from_log(log, 0.8)
    for key in ("distance_m", "mean_speed_kmh", "peak_speed_kmh", "weight_rms"):
        assert again[key] == pytest.approx(summary[key], **close)
    for key in ("right", "left", "all"):
        assert again["zmp_rms_mm"][key] == pytest.approx(summary["zmp_rms_mm"][key], rel=1e-6)
        assert again["zmp_world_rms_mm"][key] == pytest.approx(
            summary["zmp_world_rms_mm"][key], rel=1e-6
        )


def summary_ticks(summary: dict) -> int:
    return round(summary["duration_s"] / 1e-3)


def test_info_prints_scenario_outcome_tracking_and_channels(capsys):
    from sim.cli import main

    path, summary = walk_log()
    assert main(["info", str(path)]) == 0
    out = capsys.readouterr().out
    assert str(SCENARIO_PATH) in out
    assert "ended      completed" in out
    assert f"duration   {summary['duration_s']:.3f} s simulated" in out
    assert f"ZMP RMS {summary['zmp_rms_mm']['all']:.1f} mm" in out
    assert f"mean {summary['mean_speed_kmh']:.2f} km/h" in out
    reach = summary["leg_reach_mm"]
    assert f"in swing {reach['swing']:.1f} mm, in contact {reach['contact']:.1f} mm" in out
    sat, hf = summary["torque_saturation_pct"], summary["torque_hf_share"]
    ts = read_log(path).ts
    bounded = 100 * np.mean(ts["ik_bounded"][ts["t"] >= 0.5])
    assert (
        f"legs / torso / arms: at a limit in {sat['legs']:.1f} / {sat['torso']:.1f} / "
        f"{sat['arms']:.1f} % of the ticks after 0.5 s, variance above 20 Hz "
        f"{100 * hf['legs']:.1f} / {100 * hf['torso']:.1f} / {100 * hf['arms']:.1f} %; "
        f"the IK at a bound in {bounded:.1f} % of them"
    ) in out
    assert "(recomputed" not in out
    for c in channels(path):
        line = next(ln for ln in out.splitlines() if ln.strip().startswith(c.topic + " "))
        assert c.schema_name in line and f" {c.count} msgs" in line
    assert main(["info", str(path) + ".missing"]) == 2
    assert "no such log file" in capsys.readouterr().err


def test_ctrl_c_during_heeltoe_run_leaves_a_complete_log(tmp_path):
    """SIGINT (Ctrl-C) in the middle of ``heeltoe run --log``: exit 1, summary "interrupted"."""
    import os
    import signal
    import time

    path = tmp_path / "interrupted.mcap"
    cmd = [sys.executable, "-m", "sim.cli", "run", str(SCENARIO_PATH), "--log", str(path),
           "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # wait until the walk is well under way: the log grows by ~1 MB per simulated second
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            if path.exists() and path.stat().st_size > 2_500_000:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        os.kill(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    log = read_log(path)
    assert log.complete
    assert log.summary["ended"] == "interrupted"
    n = log.counts[TS_TOPIC]
    assert 0 < n < 5401 and log.summary["duration_s"] == pytest.approx(n * 1e-3)
    assert json.loads(out)["ended"] == "interrupted"


def _quat_xyzw_to_mat(q) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.array([q.w, q.x, q.y, q.z]))
    return R.reshape(3, 3)


def test_scene_meshes_composed_with_tf_are_where_mujoco_puts_the_geoms(standing):
    """What Foxglove draws: each entity's primitives (pose in the body frame) composed with
    the body's /tf pose. At t = 0 this must give MuJoCo's geom poses, and the sole meshes
    must touch the floor (the robot stands)."""
    path, run = standing
    m = run.mj_model
    _t, qpos, _qvel, _xpos, _xquat = run.states[0]
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    mujoco.mj_forward(m, d)
    scene = next(iter_messages(path, [SCENE_TOPIC]))[3]
    tf = next(iter_messages(path, [TF_TOPIC]))[3]
    frames = {tr.child_frame_id: tr for tr in tf.transforms}
    checked = 0
    sole_min_z = []
    for ent in scene.entities:
        if not ent.id.startswith("robot/"):
            continue
        body = ent.frame_id
        tr = frames[body]
        R_b = _quat_xyzw_to_mat(tr.rotation)
        p_b = np.array([getattr(tr.translation, k) for k in "xyz"])
        mesh = mujoco.mjtGeom.mjGEOM_MESH
        mesh_geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body(body).id
                      and m.geom_group[g] in (1, 2) and m.geom_type[g] == mesh]  # fmt: skip
        tris = ent.triangles
        assert len(tris) == len(mesh_geoms)
        for tri, g in zip(tris, mesh_geoms, strict=True):
            pos = np.array([getattr(tri.pose.position, k) for k in "xyz"])
            R = _quat_xyzw_to_mat(tri.pose.orientation)
            np.testing.assert_allclose(R_b @ pos + p_b, d.geom_xpos[g], atol=2e-6)
            np.testing.assert_allclose(R_b @ R, d.geom_xmat[g].reshape(3, 3), atol=1e-6)
            checked += 1
            if m.geom_group[g] == 2:
                pts = np.array([[p.x, p.y, p.z] for p in tri.points])
                world = (R_b @ (R @ pts.T + pos[:, None])).T + p_b
                sole_min_z.append(world[:, 2].min())
    assert checked > 40
    assert len(sole_min_z) >= 2
    np.testing.assert_allclose(sole_min_z, 0.0, atol=2e-3)  # the soles stand on the floor


def test_walk_scene_has_the_plan(standing):
    path, _summary = walk_log()
    scene = next(iter_messages(path, [SCENE_TOPIC]))[3]
    plan = next(e for e in scene.entities if e.id == "plan")
    walk = tomllib.loads(SCENARIO_PATH.read_text())["walk"]
    loops = [ln for ln in plan.lines if ln.type == fx.LINE_LOOP.value]
    assert len(loops) == 2 + len(walk["step_lengths"])  # one footprint per footstep
    strips = [ln for ln in plan.lines if ln.type == fx.LINE_STRIP.value]
    assert len(strips) == 3  # CoM, its ground track, ZMP


def test_ctrl_c_is_deferred_to_the_end_of_a_pipe_write():
    import os
    import signal
    import time

    from sim.log.mcap_log import deferred_sigint

    reached_end = False
    with pytest.raises(KeyboardInterrupt):
        with deferred_sigint():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler runs here: it must only record the signal
            reached_end = True
    assert reached_end
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_plan_the_scene_cannot_use_is_a_clear_error(tmp_path):
    from log_fixtures import talos

    _robot, _sole, m, _pm = talos()

    class BrokenPlan:
        footsteps = ()
        duration = 1.0

        def sample(self, t):
            raise RuntimeError("no samples")

    path = tmp_path / "broken.mcap"
    with pytest.raises(LogError, match="static scene"):
        McapLogger(path, mj_model=m, scenario_text="", scenario_path="x", plan=BrokenPlan(),
                   joint_names=[])  # fmt: skip
    log = read_log(path)  # the file is still finished, and says why
    assert log.complete and log.summary["ended"] == "error"
    assert "no samples" in log.summary["error"]


def test_heeltoe_run_log_rate_sets_the_pose_and_state_rate(tmp_path, capsys):
    """``--log-rate 250``: /tf and /sim/state every 4 ticks; below 100 Hz: one-line error."""
    from sim.cli import main

    path = tmp_path / "fast.mcap"
    code = main(["run", str(SCENARIO_PATH), "--log", str(path), "--log-rate", "250",
                 "--no-progress"])  # fmt: skip
    assert code == 0
    capsys.readouterr()
    log = read_log(path)
    n_ticks = log.counts[TS_TOPIC]
    times = [log_ns for _topic, _schema, log_ns, _msg in iter_messages(path, [TF_TOPIC])]
    # every 4 ms of simulated time between the first tick's and the last tick's poses
    assert np.all(np.diff(times)[1:-1] == 4_000_000)
    assert log.counts[TF_TOPIC] == log.counts[STATE_TOPIC] == len(times)
    assert abs(len(times) - n_ticks / 4) <= 2

    bad = tmp_path / "slow.mcap"
    code = main(["run", str(SCENARIO_PATH), "--log", str(bad), "--log-rate", "50",
                 "--no-progress"])  # fmt: skip
    assert code == 2 and not bad.exists()
    err = capsys.readouterr().err.strip()
    assert err == "heeltoe run: error: --log-rate: 50 Hz not allowed; allowed: >= 100 Hz"


def test_a_push_is_logged_in_ts_and_drawn_as_an_arrow(tmp_path):
    """A real push (MuJoCo xfrc_applied on the base for 30 ms): /ts has its force and point,
    /scene/markers an arrow onto the pushed point while it acts and none before or after."""
    path = tmp_path / "push.mcap"
    force = (0.0, 120.0, 0.0)
    run = stand(path, 80, push=(20, 50, force))
    log = read_log(path)
    pushed = np.array([20 <= k < 50 for k in range(80)])
    np.testing.assert_array_equal(log.ts["push_force"][pushed], np.tile(force, (30, 1)))
    np.testing.assert_array_equal(log.ts["push_force"][~pushed], 0.0)
    np.testing.assert_allclose(log.ts["push_point"][pushed],
                               [r.push_point for r in run.records if r.push_force.any()],
                               atol=ATOL)  # fmt: skip
    # the force moved the robot sideways: the base's y velocity grew while it acted
    assert log.ts["base_pos"][50, 1] > log.ts["base_pos"][20, 1]
    for t_ns, msg in [(t, m) for _, _, t, m in iter_messages(path, [MARKERS_TOPIC])]:
        arrows = msg.entities[0].arrows
        # each marker message shows the last tick logged before its state
        k = int(np.searchsorted(log.ts["t"], t_ns * 1e-9 + 1e-9, side="right")) - 1
        assert len(arrows) == int(pushed[k]), t_ns
        if arrows:
            arrow, length = arrows[0], arrows[0].shaft_length + arrows[0].head_length
            x_axis = _rotate(arrow.pose.orientation, np.array([1.0, 0.0, 0.0]))
            p = arrow.pose.position
            tip = np.array([p.x, p.y, p.z]) + length * x_axis
            np.testing.assert_allclose(tip, log.ts["push_point"][k], atol=1e-9)
            np.testing.assert_allclose(x_axis, [0.0, 1.0, 0.0], atol=1e-12)


def test_logs_written_before_the_sdk_still_read(tmp_path):
    """The layout written before the SDK (JSON /tf, /sim/state "t", no push fields nor
    ik_bounded): read_log, info and the summary recomputation work on it, and the missing
    fields are named as absent (info gives no IK share for them)."""
    path = tmp_path / "old.mcap"
    run = stand_old_format(path, 120)
    with open(path, "rb") as f:
        encodings = {ch.message_encoding for ch in SeekingReader(f).get_summary().channels.values()}
    assert encodings == {"json"}
    log = read_log(path)
    assert log.complete and log.summary["ended"] == "completed"
    np.testing.assert_allclose(log.ts["t"], [r.t for r in run.records], atol=1e-12)
    np.testing.assert_allclose(log.ts["q"], [r.q for r in run.records], atol=ATOL)
    np.testing.assert_array_equal(log.ts["push_force"], np.zeros((120, 3)))
    np.testing.assert_array_equal(log.ts["ik_bounded"], np.zeros(120, dtype=bool))
    assert log.absent == {"push_force", "push_point", "ik_bounded"}
    assert read_log(walk_log()[0]).absent == frozenset()
    by_time = {round(s[0] * 1e9): s for s in run.states}
    assert len(log.state_t) == 13  # every 10 ms from t = 0 to the final state at 120 ms
    for i, t in enumerate(log.state_t):
        _time, qpos, _qvel, xpos, _xquat = by_time[round(t * 1e9)]
        np.testing.assert_array_equal(log.qpos[i], qpos)
    np.testing.assert_allclose(log.tf_t, log.state_t)
    text = "\n".join(describe(path))
    assert "ended      completed" in text and "heeltoe.TickSample" in text
    assert "the IK at a bound" not in text
    werr = np.array([r.w_r_meas - r.ref.w_r for r in run.records])
    assert summary_from_log(log)["weight_rms"] == pytest.approx(np.sqrt(np.mean(werr**2)))


def test_walk_log_poses_read_with_the_protobuf_decoder_match_the_state():
    """/tf of the walk, decoded with mcap's protobuf support: the base link's pose is the
    simulated free joint's (qpos) at every logged state, and it moved the summary's distance."""
    path, summary = walk_log()
    log = read_log(path)
    base = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, _c, msg, tf in reader.iter_decoded_messages(topics=[TF_TOPIC]):
            tr = tf.transforms[0]
            base.append((msg.log_time, tr.translation.x, tr.translation.y, tr.translation.z,
                         tr.rotation.w, tr.rotation.x, tr.rotation.y, tr.rotation.z))  # fmt: skip
    base = np.array(base)
    assert len(base) == len(log.state_t) > 500
    np.testing.assert_array_equal(base[:, 0], np.round(log.state_t * 1e9))
    np.testing.assert_allclose(base[:, 1:4], log.qpos[:, 0:3], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(base[:, 4:] * log.qpos[:, 3:7], axis=1)), 1.0,
                               atol=1e-12)  # fmt: skip
    # the first pose is the first tick's; the distance is first to last tick (1 ms before the
    # final state)
    assert base[-1, 1] - base[0, 1] == pytest.approx(summary["distance_m"], abs=2e-3)

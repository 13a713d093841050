"""The shipped Foxglove layout: made by the SDK's layout types, and every topic, field and
frame it shows is one a heeltoe log has."""

from __future__ import annotations

import json
import re
from importlib.resources import files

from log_fixtures import walk_log

from sim.log.mcap_log import channels, read_log
from sim.log.mcap_writer import TS_TOPIC, ts_fields
from sim.viewer.layout import FOLLOW_FRAME, LAYOUT_PATH, layout_json

PATH = re.compile(r"^(/[\w/]+)\.(\w+)(?:\[(\d+)\])?$")


def _walk(node, out: dict) -> None:
    if isinstance(node, dict):
        if node.get("type") == "panel":
            out.setdefault(node["panelType"], []).append(node["config"])
        for v in node.values():
            _walk(v, out)
    elif isinstance(node, list):
        for v in node:
            _walk(v, out)


def test_shipped_layout_is_the_generated_one():
    shipped = files("sim.viewer").joinpath("heeltoe_layout.json")
    assert shipped.is_file() and LAYOUT_PATH.name == "heeltoe_layout.json"
    assert shipped.read_text(encoding="utf-8") == layout_json(), (
        "the shipped layout is stale: python -m sim.viewer.layout"
    )


def test_layout_shows_what_the_logs_have():
    doc = json.loads(LAYOUT_PATH.read_text(encoding="utf-8"))
    panels: dict = {}
    _walk(doc["content"], panels)
    path, _summary = walk_log()
    log = read_log(path)
    info = {c.topic: c for c in channels(path)}
    (scene,) = panels["ThreeDee"]
    assert scene["followTf"] == FOLLOW_FRAME and FOLLOW_FRAME in log.body_names
    for topic in scene["topics"]:
        assert info[topic].schema_name == "foxglove.SceneUpdate"
    sizes = {f.key: f.size for f in ts_fields(len(log.joint_names))[TS_TOPIC]}
    values = [s["value"] for plot in panels["Plot"] for s in plot["paths"]]
    assert len(panels["Plot"]) == 4 and len(values) == 11
    for value in values:
        topic, key, index = PATH.match(value).groups()
        assert topic in info, value
        if topic == TS_TOPIC:
            assert key in sizes and int(index or 0) < sizes[key], value
        else:  # /sim/state
            assert key in info[topic].schema["properties"], value
            assert int(index or 0) < log.qvel.shape[1], value
    # each foot's reference and measured ZMP x, the weights, the base speed
    for s in ("r", "l"):
        assert {f"/ts.zmp_{s}_ref_foot[0]", f"/ts.zmp_{s}_meas_foot[0]"} <= set(values)
        assert {f"/ts.w_{s}_ref", f"/ts.w_{s}_meas"} <= set(values)
    assert "/sim/state.qvel[0]" in values

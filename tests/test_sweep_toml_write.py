"""TOML written back from a parsed document: tomllib reads back the same document."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import pytest

import scenarios
from planner.scenario import load_scenario, parse_scenario
from sim.sweep.toml_write import TomlWriteError, dumps, key, value


@pytest.mark.parametrize("name", scenarios.names())
def test_every_shipped_scenario_round_trips(name):
    path = scenarios.path(name)
    doc = tomllib.loads(path.read_text())
    text = dumps(doc)
    assert tomllib.loads(text) == doc
    # and the planner's loader sees the same scenario (everything but the text)
    a, b = load_scenario(path), parse_scenario(text, str(path))
    for f in dataclasses.fields(a):
        if f.name != "text":
            assert getattr(a, f.name) == getattr(b, f.name), f.name


def test_awkward_values_round_trip():
    doc = {
        "s": 'quote " backslash \\ newline \n tab \t del \x7f bell \x07 unicode é ☃',
        "ints": [0, -3, 2**40],
        "floats": [0.1, -2.5e-12, 1e300, 1.0, -0.0],
        "nested": [[1, 2], [], ["a", True]],
        "inline": [{"a": 1}, 2],
        "dotted key": {"x y": 1, "ok_key-1": {"deep": [1.5]}},
        "empty": {},
        "steps": [
            {"foot": "right", "x": 0.0, "sub": {"k": 1}},
            {"foot": "left", "x": 0.3},
        ],
        "flag": False,
    }
    back = tomllib.loads(dumps(doc))
    assert back == doc
    assert math.copysign(1.0, back["floats"][4]) == -1.0


def test_non_finite_floats():
    back = tomllib.loads(dumps({"a": math.inf, "b": -math.inf, "c": math.nan}))
    assert back["a"] == math.inf and back["b"] == -math.inf and math.isnan(back["c"])


def test_keys_quoted_only_when_needed():
    assert key("walk") == "walk" and key("k_toe-1") == "k_toe-1"
    assert key("walk.ssp") == '"walk.ssp"' and key("") == '""'


def test_values_toml_cannot_hold_are_an_error():
    with pytest.raises(TomlWriteError, match="cannot write"):
        value(object())
    with pytest.raises(TomlWriteError):
        dumps({"a": None})

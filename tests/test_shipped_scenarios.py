"""The shipped scenarios as package data: every file loads, and names stand in for files."""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

import pytest

import scenarios
from planner.errors import ScenarioError
from planner.scenario import load_scenario
from sim.cli import main

REPO_SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_names_are_the_files_in_the_checkout():
    on_disk = sorted(f[:-5] for f in os.listdir(REPO_SCENARIOS) if f.endswith(".toml"))
    assert list(scenarios.names()) == on_disk and len(on_disk) > 10


@pytest.mark.parametrize("name", scenarios.names())
def test_every_shipped_scenario_loads_and_describes_itself(name):
    sc = load_scenario(str(scenarios.path(name)))
    assert sc.description and sc.description == scenarios.description(name)
    with open(REPO_SCENARIOS / f"{name}.toml", "rb") as f:
        assert tomllib.load(f)["description"] == sc.description


def test_resolve_by_name_with_and_without_suffix(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no scenario files here
    for arg in ("talos_short", "talos_short.toml"):
        p = Path(scenarios.resolve(arg))
        assert p.read_text() == (REPO_SCENARIOS / "talos_short.toml").read_text()


def test_a_file_wins_over_a_shipped_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "talos_short").write_text("local file")
    assert scenarios.resolve("talos_short") == "talos_short"


def test_a_path_is_left_to_the_loader(tmp_path):
    missing = str(tmp_path / "talos_short.toml")
    assert scenarios.resolve(missing) == missing
    with pytest.raises(ScenarioError, match=r"file: not found$"):
        load_scenario(scenarios.resolve(missing))


def test_unknown_name_is_one_line_listing_the_shipped_ones():
    with pytest.raises(ScenarioError) as e:
        scenarios.resolve("talos_nonexistent")
    msg = str(e.value)
    assert "\n" not in msg and e.value.field == "file"
    assert msg.startswith("talos_nonexistent: file: not found")
    assert all(n in msg for n in scenarios.names())


def test_heeltoe_scenarios_lists_each_with_its_description(capsys):
    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out.splitlines()
    for name in scenarios.names():
        (line,) = [s for s in out if s.split() and s.split()[0] == name]
        assert line.endswith(scenarios.description(name))


def test_plan_by_name_from_another_directory(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "paper_fig8"]) == 0
    assert "12 footsteps" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []

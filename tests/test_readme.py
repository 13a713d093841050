"""The README's examples work as written: its scenario plans, its commands exist."""

from __future__ import annotations

import re
from pathlib import Path

from planner.plan import plan
from planner.scenario import parse_scenario
from sim.cli.main import COMMANDS, build_parser

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_readme_scenario_plans():
    (toml,) = re.findall(r"```toml\n(.*?)```", README, re.S)
    sc = parse_scenario(toml, "README.md")
    p = plan(sc)
    assert p.converged and sc.robot == {"name": "talos"}
    assert max(p.feet.evaluate(p.com_zmp.t_knots).pitch.ravel()) > 0.0  # it rolls onto the toe


def test_readme_commands_are_the_cli_commands():
    table = re.findall(r"^\| `heeltoe (\w+)` \|", README, re.M)
    assert sorted(table) == sorted(COMMANDS)
    parser = build_parser()
    # the examples column of the commands table, the shell blocks, inline commands with options
    examples = [
        c.split() for c in re.findall(r"^\| `heeltoe \w+` \| .* \| `(.*)` \|$", README, re.M)
    ]
    examples += [c.split() for c in re.findall(r"`(heeltoe [^`]* --[^`]*)`", README)]
    examples += [
        line.split("#")[0].split()
        for block in re.findall(r"```sh\n(.*?)```", README, re.S)
        for line in block.splitlines()
        if line.startswith("heeltoe ")
    ]
    assert len(examples) > 10
    for argv in examples:
        if "COMMAND" not in argv:
            parser.parse_args(argv[1:])  # exits (fails the test) on an unknown option
    assert len(README.splitlines()) <= 250

"""Sweep files: a base scenario and overrides of its fields by dotted name.

A sweep file (TOML)::

    description = "..."                  # optional
    base = "talos_flat"                  # a file relative to the sweep file, or a shipped name
    [set]                                # optional: overrides applied to every run
    "planner.com_height" = 0.86
    [grid]                               # every combination of these values
    "walk.ssp" = [0.5, 0.6]
    "sole" = [{ kind = "circular", ... }, { kind = "clothoid", ... }]   # a whole table
    [[runs]]                             # optional explicit list, each run x every grid point
    "walk.step_lengths" = [0.3, 0.4, 0.4, 0.3, 0.0]

A dotted name addresses a value of the scenario's TOML document: ``walk.ssp``,
``controller.ik.w_com`` (missing tables are created), ``footsteps[3].x`` or
``walk.step_lengths[2]`` (an existing element). Names under ``options.`` are not scenario
fields but what ``heeltoe run`` takes as flags (:data:`RUN_OPTIONS`: ``options.qp``,
``options.filter_passes``, and ``options.replan`` where the run loop replans). Each run's
document is the base document with its overrides applied, written back as TOML
(:mod:`sim.sweep.toml_write`) and validated by the planner's loader
(:func:`planner.scenario.parse_scenario`), the robot lookup and the controller overrides
exactly as ``heeltoe run`` would, all before anything runs. Every problem
is a one-line :class:`planner.errors.ScenarioError` naming the sweep file and the field
(``grid."walk.ssp"``, ``runs[2]."walk.step_lengths"``).
"""

from __future__ import annotations

import copy
import itertools
import json
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.errors import ScenarioError
from sim.sweep.toml_write import TomlWriteError, dumps

if TYPE_CHECKING:
    from planner.scenario import Scenario

#: Top-level keys of a sweep file.
SWEEP_KEYS = ("description", "base", "set", "grid", "runs")
#: Run options a sweep may set by ``options.<name>``: run_scenario's keyword -> (the
#: ``heeltoe run`` flag, what is allowed); offered when run_scenario takes the keyword.
RUN_OPTIONS: dict[str, tuple[str, str]] = {
    "qp": ("--qp", "a QP back end name (daqp, osqp, qpsolvers:<solver>)"),
    "filter_passes": ("--dynamics-filter", "an integer >= 0"),
    "replan": ("--replan / --no-replan", "true or false"),
}
OPTION_PREFIX = "options."
_SEGMENT = re.compile(r"^([A-Za-z0-9_-]+)((?:\[\d+\])*)$")
_INDEX = re.compile(r"\[(\d+)\]")


@dataclass(frozen=True)
class Run:
    """One run of a sweep.

    Attributes:
        index: 0-based position in the sweep's expansion (the ``run`` column).
        overrides: (dotted name, value) of this run's grid and ``[[runs]]`` overrides, in the
            sweep's column order (the ``[set]`` overrides are in ``text`` but not here).
        text: the run's scenario as TOML (base document with every override applied).
        label: the scenario path the run reports (``<sweep file>#<index>``).
    """

    index: int
    overrides: tuple[tuple[str, Any], ...]
    text: str
    label: str
    #: keyword arguments of ``sim.run.run_scenario`` (the ``options.*`` names), all runs'
    #: ``[set]`` ones included
    options: tuple[tuple[str, Any], ...] = ()

    def describe(self) -> str:
        """``name = value, ...`` of the overrides (one line)."""
        return ", ".join(f"{n} = {show(v)}" for n, v in self.overrides) or "(base)"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file.

    Attributes:
        path: the sweep file.
        base: the base scenario file (resolved).
        description: the optional ``description``.
        names: the override columns (``[[runs]]`` names in order of appearance, then the grid's).
        runs: every run, validated.
    """

    path: str
    base: str
    description: str
    names: tuple[str, ...]
    runs: tuple[Run, ...]


def show(value: Any) -> str:
    """A value as it appears in messages and CSV cells: strings bare, the rest as JSON."""
    return value if isinstance(value, str) else json.dumps(value, separators=(",", ":"))


def parse_name(name: str) -> tuple[str | int, ...]:
    """Path of a dotted name: ``"footsteps[3].x"`` -> ``("footsteps", 3, "x")``.

    Raises:
        ValueError: not a dotted name (the message says what is allowed).
    """
    if not isinstance(name, str) or not name:
        raise ValueError("empty name")
    out: list[str | int] = []
    for seg in name.split("."):
        m = _SEGMENT.match(seg)
        if not m:
            raise ValueError(
                f"{name!r} is not a dotted name (keys of letters, digits, _ or -, joined by '.', "
                "each optionally followed by [index], e.g. walk.ssp or footsteps[3].x)"
            )
        out.append(m.group(1))
        out += [int(i) for i in _INDEX.findall(m.group(2))]
    return tuple(out)


def apply_override(doc: dict[str, Any], name: str, value: Any) -> None:
    """Set the value at dotted ``name`` in ``doc`` (in place; missing tables are created).

    Raises:
        ValueError: the path runs through a value that is not a table or array, or an index is
            out of range.
    """
    path = parse_name(name)
    node: Any = doc
    walked: list[str | int] = []

    def where() -> str:
        return "".join(f"[{p}]" if isinstance(p, int) else f".{p}" for p in walked).lstrip(".")

    for i, part in enumerate(path):
        last = i == len(path) - 1
        if isinstance(part, int):
            if not isinstance(node, list):
                raise ValueError(f"{where()} is {_kind(node)}, not an array: no [{part}]")
            if part >= len(node):
                raise ValueError(f"{where()} has {len(node)} elements: no [{part}]")
            if last:
                node[part] = copy.deepcopy(value)
                return
        else:
            if not isinstance(node, dict):
                raise ValueError(f"{where()} is {_kind(node)}, not a table: no key {part!r}")
            if last:
                node[part] = copy.deepcopy(value)
                return
            if part not in node:
                node[part] = {} if isinstance(path[i + 1], str) else []
        node = node[part]
        walked.append(part)


def _kind(x: Any) -> str:
    if isinstance(x, bool):
        return "a boolean"
    if isinstance(x, int | float):
        return "a number"
    if isinstance(x, str):
        return "a string"
    if isinstance(x, list):
        return "an array"
    return "a table"


def resolve_base(base: Any, sweep_path: Path) -> Path:
    """The base scenario file: relative to the sweep file's directory, else a shipped name."""
    import scenarios

    if not isinstance(base, str) or not base:
        raise ScenarioError(
            str(sweep_path),
            "base",
            f"must be a scenario file name (relative to the sweep file) or a shipped scenario's "
            f"name, got {_short(base)}",
        )
    local = sweep_path.parent / base
    if local.is_file():
        return local
    if Path(base).name == base:
        try:
            return scenarios.path(base)
        except ScenarioError:
            pass
    raise ScenarioError(
        str(sweep_path),
        "base",
        f"{base!r} is neither a file next to the sweep file ({sweep_path.parent}) nor a "
        f"shipped scenario; shipped: {', '.join(scenarios.names())}",
    )


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate sweep file ``path`` (every run's scenario included).

    Raises:
        ScenarioError: one line naming the sweep file and the field.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ScenarioError(str(path), "file", "not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(path), "file", f"cannot be read ({exc})") from None
    return parse_sweep(text, p)


def parse_sweep(text: str, path: str | Path) -> Sweep:
    """Validate sweep TOML ``text`` of file ``path`` (the base is looked up beside it)."""
    from planner.scenario import load_scenario

    p = Path(path)
    sp = str(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(sp, "toml", f"not valid TOML ({exc})") from None
    for k in doc:
        if k not in SWEEP_KEYS:
            allowed = ", ".join(SWEEP_KEYS)
            raise ScenarioError(sp, k, f"unknown key in top level; allowed: {allowed}")
    if "base" not in doc:
        raise ScenarioError(
            sp, "base", 'missing; a sweep names its base scenario (base = "talos_flat")'
        )
    description = doc.get("description", "")
    if not isinstance(description, str):
        raise ScenarioError(sp, "description", f"must be a string, got {_short(description)}")
    base = resolve_base(doc["base"], p)
    base_sc = load_scenario(base)  # the base itself must be a valid scenario
    base_doc = tomllib.loads(base_sc.text)

    fixed = _overrides(doc, "set", sp, lists=False)
    grid = _overrides(doc, "grid", sp, lists=True)
    runs_raw = doc.get("runs", [])
    if not isinstance(runs_raw, list) or not all(isinstance(r, dict) for r in runs_raw):
        raise ScenarioError(sp, "runs", "must be an array of tables [[runs]]")
    if "runs" in doc and not runs_raw:
        raise ScenarioError(sp, "runs", "empty; give at least one [[runs]] table")
    runs_list = [
        _overrides({"r": r}, "r", sp, lists=False, label=f"runs[{j}]")
        for j, r in enumerate(runs_raw)
    ]
    if not grid and not runs_list:
        raise ScenarioError(
            sp, "grid", 'missing; give a [grid] of dotted names with lists of values ("walk.ssp" '
            "= [0.5, 0.6]) and/or [[runs]] tables of overrides"
        )  # fmt: skip

    origin: dict[str, str] = {n: "set" for n in fixed}
    run_names: list[str] = []
    for j, r in enumerate(runs_list):
        for n in r:
            if n in fixed:
                raise ScenarioError(sp, f'runs[{j}]."{n}"', "also in [set]; give it in one place")
            if n not in run_names:
                run_names.append(n)
    for n in grid:
        if n in fixed or n in run_names:
            other = "[set]" if n in fixed else "[[runs]]"
            raise ScenarioError(sp, f'grid."{n}"', f"also in {other}; give it in one place")
        origin[n] = "grid"
    names = tuple(run_names) + tuple(grid)

    runs: list[Run] = []
    grid_points = list(itertools.product(*grid.values())) if grid else [()]
    for j, r in enumerate(runs_list or [{}]):
        for point in grid_points:
            index = len(runs)
            values = {**r, **dict(zip(grid, point, strict=True))}
            origins = {**origin, **{n: f"runs[{j}]" for n in r}}
            overrides = tuple((n, values[n]) for n in names if n in values)
            runs.append(
                _make_run(sp, base_doc, fixed, overrides, index, origins, f"{p.name}#{index}")
            )
    return Sweep(sp, str(base), description, names, tuple(runs))


def _overrides(
    doc: Mapping[str, Any], table: str, sp: str, *, lists: bool, label: str | None = None
) -> dict[str, Any]:
    """The dotted-name table ``doc[table]`` (empty if absent), names checked; with ``lists``
    each value must be a non-empty list (the grid's candidate values)."""
    label = label or table
    if table not in doc:
        return {}
    t = doc[table]
    if not isinstance(t, dict):
        raise ScenarioError(sp, label, f"must be a table of dotted names, got {_short(t)}")
    if not t:
        raise ScenarioError(
            sp, label, 'empty; give dotted names of scenario fields ("walk.ssp" = ...)'
        )
    out = {}
    for name, v in t.items():
        field = f'{label}."{name}"'
        try:
            parse_name(name)
        except ValueError as exc:
            raise ScenarioError(sp, field, str(exc)) from None
        if lists and (not isinstance(v, list) or not v):
            raise ScenarioError(
                sp, field, f"must be a non-empty list of the values to try, got {_short(v)}"
            )
        out[name] = v
    return out


def _make_run(
    sp: str,
    base_doc: dict[str, Any],
    fixed: dict[str, Any],
    overrides: tuple[tuple[str, Any], ...],
    index: int,
    origins: dict[str, str],
    label: str,
) -> Run:
    from planner.scenario import parse_scenario

    doc = copy.deepcopy(base_doc)
    everything = (*fixed.items(), *overrides)
    options = []
    for name, value in everything:
        if name.startswith(OPTION_PREFIX):
            options.append(_option(sp, f'{origins[name]}."{name}"', name, value, index))
            continue
        try:
            apply_override(doc, name, value)
        except ValueError as exc:
            raise ScenarioError(sp, f'{origins[name]}."{name}"', str(exc)) from None
    try:
        text = dumps(doc)
    except TomlWriteError as exc:  # defensive: values came from TOML
        raise ScenarioError(sp, f"run {index}", str(exc)) from None
    run = Run(index, overrides, text, label, tuple(options))
    try:
        sc = parse_scenario(text, label)
        check_stages(sc)
    except ScenarioError as exc:
        raise _variant_error(sp, run, everything, origins, exc) from None
    return run


def run_options() -> tuple[str, ...]:
    """The ``options.*`` names this installation's ``run_scenario`` takes."""
    import inspect

    from sim.run import run_scenario

    params = inspect.signature(run_scenario).parameters
    return tuple(k for k in RUN_OPTIONS if k in params)


def _option(sp: str, field: str, name: str, value: Any, index: int) -> tuple[str, Any]:
    """(run_scenario keyword, value) of an ``options.*`` override, checked."""
    key = name[len(OPTION_PREFIX) :]
    allowed = run_options()
    if key not in allowed:
        names = ", ".join(OPTION_PREFIX + k for k in allowed)
        raise ScenarioError(sp, field, f"unknown run option; allowed: {names}")
    what = RUN_OPTIONS[key][1]
    bad = ScenarioError(sp, field, f"must be {what}, got {_short(value)} (run {index})")
    if key == "qp":
        from control.qp import QpBackendError, make_backend

        if not isinstance(value, str):
            raise bad
        try:
            make_backend(value)
        except QpBackendError as exc:
            raise ScenarioError(sp, field, f"{exc} (run {index})") from None
    elif key == "filter_passes":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise bad
    elif not isinstance(value, bool):
        raise bad
    return key, value


def check_stages(sc: Scenario) -> None:
    """What ``heeltoe run`` checks before planning: the robot, the controller overrides and
    the QP back end they name."""
    from control.qp import QpBackendError, make_backend
    from sim.controller_config import scenario_controller
    from sim.run import check_scenario, scenario_robot

    scenario_robot(sc)  # a sweep runs its scenarios: [robot] name is required
    check_scenario(sc)
    backend = scenario_controller(sc).qp_backend
    try:
        make_backend(backend)
    except QpBackendError as exc:
        raise ScenarioError(sc.path, "controller.qp_backend", str(exc)) from None


def _variant_error(
    sp: str,
    run: Run,
    everything: tuple[tuple[str, Any], ...],
    origins: dict[str, str],
    exc: ScenarioError,
) -> ScenarioError:
    """The loader's error on a run's scenario, named by the override that caused it (or by the
    run, with its overrides, when the problem is in a field no override touched)."""
    where = f"run {run.index}" if len(everything) else "base"

    def caused_by(name: str) -> bool:
        f = exc.field
        # the field itself, a field inside it, or a table the override created on its way
        return f == name or f.startswith((name + ".", name + "[")) or name.startswith(f + ".")

    for name, _ in reversed(everything):
        if caused_by(name):
            inner = "" if exc.field == name else f"{exc.field}: "
            field = f'{origins[name]}."{name}"'
            return ScenarioError(sp, field, f"{inner}{exc.problem} ({where})")
    problem = f"{exc.field}: {exc.problem} (with {run.describe()})"
    return ScenarioError(sp, f"run {run.index}", problem)

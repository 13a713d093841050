"""The scenarios shipped with heeltoe, installed as package data, and their lookup by name.

``heeltoe run talos_fast_hold`` walks ``scenarios/talos_fast_hold.toml`` from any directory:
a scenario argument that is not a file is looked up here by name (:func:`resolve`).
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from planner.errors import ScenarioError

#: The scenario ``heeltoe run`` walks when none is given (a Talos walk that must succeed).
DEFAULT = "talos_flat"


def directory() -> Path:
    """The directory holding the shipped scenario files."""
    return Path(str(resources.files(__name__)))


def names() -> tuple[str, ...]:
    """Names of the shipped scenarios (file names without ``.toml``), sorted."""
    return tuple(sorted(p.stem for p in directory().glob("*.toml")))


def path(name: str) -> Path:
    """The file of shipped scenario ``name`` (with or without ``.toml``).

    Raises:
        ScenarioError: no shipped scenario has that name (the message lists them).
    """
    stem = name.removesuffix(".toml")
    p = directory() / f"{stem}.toml"
    if Path(stem).name != stem or not p.is_file():
        raise ScenarioError(
            name,
            "file",
            "not found, and no shipped scenario has that name; shipped: "
            f"{', '.join(names())} (heeltoe scenarios lists them)",
        )
    return p


def resolve(arg: str) -> str:
    """The scenario file a command-line argument names: ``arg`` itself when it is a file or a
    path (a missing file is then the loader's error), else the shipped scenario of that name.
    """
    return arg if Path(arg).is_file() or Path(arg).name != arg else str(path(arg))


def description(name: str) -> str:
    """The ``description`` of shipped scenario ``name`` ("" when it has none)."""
    with path(name).open("rb") as f:
        value = tomllib.load(f).get("description", "")
    return value if isinstance(value, str) else ""

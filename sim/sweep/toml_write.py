"""TOML text from a parsed document (the inverse of ``tomllib.loads`` for scenario files).

A sweep applies its overrides to the base scenario's parsed document and writes the result
back as TOML, so that each run's scenario is validated by the planner's own loader
(:func:`planner.scenario.parse_scenario`) and stored in its log like a scenario file. Comments
of the base file are not kept. Supported values: tables, arrays of tables, arrays (inline),
strings, booleans, integers and floats (``inf``, ``nan``); ``tomllib.loads(dumps(doc)) ==
doc`` for every such document.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


class TomlWriteError(TypeError):
    """A value that TOML (as written here) cannot hold."""


def dumps(doc: Mapping[str, Any]) -> str:
    """TOML text of ``doc`` (a table: str keys to values, tables, arrays of tables)."""
    lines: list[str] = []
    _table(doc, (), lines)
    return "\n".join(lines).strip("\n") + "\n"


def key(name: str) -> str:
    """``name`` as a TOML key: bare when it can be, else a quoted string."""
    return name if _BARE_KEY.match(name) else _string(name)


def value(x: Any) -> str:
    """An inline TOML value (arrays and tables inline)."""
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)
    if isinstance(x, str):
        return _string(x)
    if isinstance(x, list | tuple):
        return "[" + ", ".join(value(v) for v in x) + "]"
    if isinstance(x, Mapping):
        return "{" + ", ".join(f"{key(str(k))} = {value(v)}" for k, v in x.items()) + "}"
    raise TomlWriteError(f"cannot write {type(x).__name__} {x!r} as TOML")


def _string(s: str) -> str:
    # JSON escapes are TOML basic-string escapes; TOML also wants DEL escaped
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _is_table_array(x: Any) -> bool:
    return isinstance(x, list) and bool(x) and all(isinstance(v, Mapping) for v in x)


def _header(path: tuple[str, ...]) -> str:
    return ".".join(key(p) for p in path)


def _table(t: Mapping[str, Any], path: tuple[str, ...], lines: list[str]) -> None:
    for k, v in t.items():
        if not isinstance(v, Mapping) and not _is_table_array(v):
            lines.append(f"{key(str(k))} = {value(v)}")
    for k, v in t.items():
        sub = (*path, str(k))
        if isinstance(v, Mapping):
            lines += ["", f"[{_header(sub)}]"]
            _table(v, sub, lines)
        elif _is_table_array(v):
            for item in v:
                lines += ["", f"[[{_header(sub)}]]"]
                _table(item, sub, lines)

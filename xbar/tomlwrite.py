"""A small, deterministic TOML writer for the nested tables xbar produces (cards, configs)."""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else json.dumps(k)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps(data: Mapping[str, Any], *, header: str = "") -> str:
    """Render nested mappings as TOML text.

    Within a table: scalars first, then sub-tables, then arrays of tables (lists of
    mappings, as ``[[name]]``), each in insertion order; ``None`` values are left out
    (TOML has no null).  Floats are written with ``repr`` so they read back bit-for-bit.
    """
    lines: list[str] = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    _table(data, [], lines, array_item=False)
    return "\n".join(lines).strip("\n") + "\n"


def _is_table_array(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and bool(v) and all(isinstance(x, Mapping) for x in v)


def _table(data: Mapping[str, Any], path: list[str], lines: list[str], *, array_item: bool) -> None:
    scalars = [
        (k, v)
        for k, v in data.items()
        if v is not None and not isinstance(v, Mapping) and not _is_table_array(v)
    ]
    tables = [(k, v) for k, v in data.items() if isinstance(v, Mapping)]
    arrays = [(k, v) for k, v in data.items() if _is_table_array(v)]
    header = ".".join(_key(p) for p in path)
    if array_item:
        lines += ["", f"[[{header}]]"]
    elif path and (scalars or not (tables or arrays)):
        lines += ["", f"[{header}]"]
    for k, v in scalars:
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in tables:
        _table(v, path + [k], lines, array_item=False)
    for k, items in arrays:
        for item in items:
            _table(item, path + [k], lines, array_item=True)

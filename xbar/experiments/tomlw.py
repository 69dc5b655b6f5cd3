"""A minimal TOML writer for resolved configs (tables of scalars, lists, arrays of tables)."""

from __future__ import annotations

import math
from typing import Any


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
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps(doc: dict[str, Any], header: str = "") -> str:
    """Render ``doc``: top-level scalars, then ``[table]``s, then ``[[array]]``s of tables.

    ``None`` values are left out (TOML has no null).
    """
    lines = [f"# {h}" for h in header.splitlines()] if header else []
    scalars = {k: v for k, v in doc.items() if not isinstance(v, dict)
               and not (isinstance(v, list) and v and isinstance(v[0], dict))}
    for k, v in scalars.items():
        if v is not None:
            lines.append(f"{k} = {_value(v)}")
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append("")
            lines.append(f"[{k}]")
            for kk, vv in v.items():
                if vv is not None:
                    lines.append(f"{kk} = {_value(vv)}")
    for k, v in doc.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines.append("")
                lines.append(f"[[{k}]]")
                for kk, vv in item.items():
                    if vv is not None:
                        lines.append(f"{kk} = {_value(vv)}")
    return "\n".join(lines) + "\n"

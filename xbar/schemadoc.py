"""Documentation made from the schema records: numpydoc sections and the config reference.

The records' fields carry their meaning, unit, range and default in :func:`xbar.schema.spec`
metadata; :func:`documented` writes them into a record's docstring (``help()``, the API pages)
and :func:`reference` / :func:`file_reference` into the Markdown tables of
``docs/config-reference.md`` (``xbar config reference``).
"""

from __future__ import annotations

import dataclasses
import inspect
import typing
from typing import Any

from xbar.schema import Rule, _is_record, _optional_inner


def documented(cls: type) -> type:
    """A class decorator: append to a record's docstring a numpydoc ``Parameters`` section
    made from its fields' :func:`spec` metadata (type, meaning, unit, range, default), so that
    ``help()`` and the API pages say what :func:`reference` says.

    Parameters
    ----------
    cls
        A dataclass whose fields carry :func:`spec` metadata.

    Returns
    -------
    type
        ``cls``, its ``__doc__`` extended.
    """
    hints = typing.get_type_hints(cls)
    lines = ["", "Parameters", "----------"]
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        lines.append(f"{f.name} : {_type_name(hints[f.name])}")
        doc = f.metadata.get("doc", "")
        rule = f.metadata.get("rule")
        extra = []
        unit = f.metadata.get("unit", "")
        if unit:
            extra.append(unit)
        if rule is not None and rule.describe() and hints[f.name] is not bool:
            extra.append(rule.describe())
        default = _default_text(f)
        if default:
            extra.append(f"default {default}")
        text = doc + (f" ({'; '.join(extra)})" if extra else "")
        lines.append(f"    {text}" if text else "    See the field's metadata.")
    cls.__doc__ = (inspect.cleandoc(cls.__doc__ or "") + "\n" + "\n".join(lines)).rstrip()
    return cls


def _type_name(tp: Any) -> str:
    inner = _optional_inner(tp)
    if inner is not None:
        return _type_name(inner)
    if typing.get_origin(tp) is tuple:
        return f"array of {_type_name(typing.get_args(tp)[0])}"
    if typing.get_origin(tp) is dict:
        return f"table of {_type_name(typing.get_args(tp)[1])}"
    if _is_record(tp):
        return "table"
    return {float: "number", int: "integer", bool: "boolean", str: "string"}.get(tp, str(tp))


def _default_text(f: dataclasses.Field) -> str:
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return "required"
    if f.metadata.get("default_text"):
        return str(f.metadata["default_text"])
    if value is None:
        return "(none)"
    if dataclasses.is_dataclass(value):
        return "(table)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple):
        return "[" + ", ".join(_default_text_value(v) for v in value) + "]"
    return _default_text_value(value)


def _default_text_value(value: Any) -> str:
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def reference(cls: type, table: str) -> str:
    """Every field of record ``cls`` (and its nested tables) as Markdown.

    Parameters
    ----------
    cls
        A record dataclass.
    table
        Its TOML table name as a user writes it (e.g. ``"network"``, ``"[tasks]"``).

    Returns
    -------
    str
        One section per table: a heading and a table of key, type, default, unit,
        allowed values and meaning.
    """
    hints = typing.get_type_hints(cls)
    rows = []
    nested: list[tuple[type, str]] = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        tp = hints[f.name]
        base = _optional_inner(tp) or tp
        meta = f.metadata
        rule: Rule | None = meta.get("rule")
        allowed = ""
        if rule is not None and base is not bool:
            allowed = rule.describe()
            if allowed == "any finite value" and base is str:
                allowed = "any text"
        if meta.get("min_items"):
            n_min = meta["min_items"]
            least = "not empty" if n_min == 1 else f"at least {n_min} items"
            allowed = (allowed + "; " if allowed else "") + least
        if meta.get("unique"):
            allowed = (allowed + "; " if allowed else "") + "no repeats"
        doc = " ".join(str(meta.get("doc", "")).split()).replace("|", "\\|")
        rows.append(
            f"| `{f.name}` | {_type_name(tp)} | {_default_text(f)} | {meta.get('unit', '')} "
            f"| {allowed} | {doc} |"
        )
        if _is_record(base):
            nested.append((base, f"{table}.{f.name}"))
        elif typing.get_origin(base) is dict and _is_record(typing.get_args(base)[1]):
            nested.append((typing.get_args(base)[1], f"{table}.{f.name}.NAME"))
        elif typing.get_origin(base) is tuple and _is_record(typing.get_args(base)[0]):
            nested.append((typing.get_args(base)[0], f"[{table}.{f.name}]"))
    title = table if table.startswith("[") else f"[{table}]"
    doc = (cls.__doc__ or "").strip().split("\n\n")[0]
    lines = [f"### `{title}`", "", " ".join(doc.split()), ""]
    if rows:
        lines += [
            "| key | type | default | unit | allowed | meaning |",
            "|---|---|---|---|---|---|",
            *rows,
            "",
        ]
    out = "\n".join(lines)
    for sub, name in nested:
        out += "\n" + reference(sub, name)
    return out


def file_reference(cls: type) -> str:
    """The reference of a record that is a whole file (its fields are the file's tables):
    each table as a section of its own, named as the file names it."""
    hints = typing.get_type_hints(cls)
    return "\n".join(
        reference(_optional_inner(hints[f.name]) or hints[f.name], f.name)
        for f in dataclasses.fields(cls)
        if f.init
    )

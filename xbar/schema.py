"""Typed, validated TOML records: the one mechanism behind every card and config.

A record type is a frozen dataclass whose fields carry their documentation,
unit and allowed range in ``metadata`` (built with :func:`spec`).  The loader
:func:`build` turns a parsed TOML table into such a dataclass, checking every
field on the way and raising :class:`xbar.errors.CardError` (or the error type
the caller asks for) that names the file, the dotted field path, the value and
the rule.  Unknown keys get a "did you mean" hint.

Supported field types: ``float``, ``int``, ``bool``, ``str``, a nested record
dataclass, ``Optional[record]`` (an optional table), and ``dict[str, record]``
(a table of named sub-tables, e.g. the conditions of a card).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from xbar.errors import CardError, InputError


@dataclass(frozen=True)
class Rule:
    """The allowed values of a numeric or string field.

    Parameters
    ----------
    lo, hi
        Bounds; ``None`` for none.
    lo_open, hi_open
        Whether the bound itself is excluded.
    choices
        For strings: the allowed values.
    """

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple[str, ...] | None = None

    def admits(self, value: Any) -> bool:
        """Whether ``value`` satisfies the rule."""
        if self.choices is not None:
            return value in self.choices
        if isinstance(value, float) and math.isnan(value):
            return False
        if self.lo is not None and (value < self.lo or (self.lo_open and value == self.lo)):
            return False
        if self.hi is not None and (value > self.hi or (self.hi_open and value == self.hi)):
            return False
        return True

    def describe(self) -> str:
        """The rule in words, e.g. ``'> 0'`` or ``'in [0, 1]'``."""
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.lo is not None and self.hi is not None:
            left = "(" if self.lo_open else "["
            right = ")" if self.hi_open else "]"
            return f"in {left}{_fmt(self.lo)}, {_fmt(self.hi)}{right}"
        if self.lo is not None:
            return f"{'>' if self.lo_open else '>='} {_fmt(self.lo)}"
        if self.hi is not None:
            return f"{'<' if self.hi_open else '<='} {_fmt(self.hi)}"
        return "any finite value"


def _fmt(x: float) -> str:
    return f"{x:g}"


def spec(
    doc: str,
    *,
    unit: str = "",
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    choices: tuple[str, ...] | None = None,
    allow_inf: bool = False,
) -> dict[str, Any]:
    """Field metadata: documentation, unit and allowed range.

    Use as ``x_S: float = field(metadata=spec("...", unit="S", lo=0, lo_open=True))``.
    ``allow_inf`` admits ``inf`` (e.g. an infinite retention time).
    """
    return {
        "doc": doc,
        "unit": unit,
        "rule": Rule(lo, hi, lo_open, hi_open, choices),
        "allow_inf": allow_inf,
    }


def _is_record(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def _optional_inner(tp: Any) -> Any | None:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return args[0]
    return None


def _path(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def build(
    cls: type,
    data: Mapping[str, Any],
    *,
    source: str,
    prefix: str = "",
    error: type[InputError] = CardError,
) -> Any:
    """Build record ``cls`` from a parsed TOML table, validating every field.

    Parameters
    ----------
    cls
        A frozen dataclass whose fields carry :func:`spec` metadata.
    data
        The parsed table.
    source
        The file name, for messages.
    prefix
        Dotted path of ``data`` inside the file, for messages.
    error
        The :class:`InputError` subclass to raise.

    Raises
    ------
    InputError
        (of type ``error``) naming the file, the field path and the rule.
    """
    if not isinstance(data, Mapping):
        raise error(
            f"must be a table, got {type(data).__name__}", source=source, field=prefix or None
        )
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    for key in data:
        if key not in fields:
            close = difflib.get_close_matches(str(key), list(fields), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            allowed = ", ".join(fields)
            raise error(
                f"unknown field{hint} (allowed here: {allowed})",
                source=source,
                field=_path(prefix, str(key)),
            )
    values: dict[str, Any] = {}
    for name, f in fields.items():
        path = _path(prefix, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                rule = f.metadata.get("rule")
                what = f" ({rule.describe()}{_unit(f)})" if rule else ""
                raise error(f"is required{what}", source=source, field=path)
            continue
        values[name] = _convert(hints[name], f, data[name], source=source, path=path, error=error)
    return cls(**values)


def _unit(f: dataclasses.Field) -> str:
    unit = f.metadata.get("unit", "")
    return f", unit {unit}" if unit else ""


def _convert(
    tp: Any,
    f: dataclasses.Field,
    value: Any,
    *,
    source: str,
    path: str,
    error: type[InputError],
) -> Any:
    inner = _optional_inner(tp)
    if inner is not None:
        tp = inner
    if _is_record(tp):
        return build(tp, value, source=source, prefix=path, error=error)
    if typing.get_origin(tp) is dict:
        _, vtype = typing.get_args(tp)
        if not isinstance(value, Mapping):
            raise error(
                f"must be a table of named entries, got {type(value).__name__}",
                source=source,
                field=path,
            )
        out = {}
        for key, sub in value.items():
            sub_path = _path(path, str(key))
            if _is_record(vtype):
                out[str(key)] = build(vtype, sub, source=source, prefix=sub_path, error=error)
            else:
                out[str(key)] = _scalar(vtype, f, sub, source=source, path=sub_path, error=error)
        return out
    return _scalar(tp, f, value, source=source, path=path, error=error)


def _scalar(
    tp: Any,
    f: dataclasses.Field,
    value: Any,
    *,
    source: str,
    path: str,
    error: type[InputError],
) -> Any:
    rule: Rule | None = f.metadata.get("rule")
    if tp is bool:
        if not isinstance(value, bool):
            raise error(f"must be true or false (got {value!r})", source=source, field=path)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise error(f"must be an integer (got {value!r})", source=source, field=path)
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise error(f"must be a number (got {value!r})", source=source, field=path)
        value = float(value)
        if math.isnan(value) or (math.isinf(value) and not f.metadata.get("allow_inf")):
            raise error(f"must be finite (got {value!r})", source=source, field=path)
    elif tp is str:
        if not isinstance(value, str):
            raise error(f"must be a string (got {value!r})", source=source, field=path)
    if rule is not None and not rule.admits(value):
        raise error(
            f"must be {rule.describe()}{_unit(f)} (got {value!r})",
            source=source,
            field=path,
            value=value,
        )
    return value


def numeric_paths(record: Any, prefix: str = "") -> dict[str, float]:
    """Every ``float`` field of a record (recursively), by dotted path.

    These are the parameters that device-to-device spread may vary.
    """
    out: dict[str, float] = {}
    if record is None:
        return out
    hints = typing.get_type_hints(type(record))
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        path = _path(prefix, f.name)
        tp = _optional_inner(hints[f.name]) or hints[f.name]
        if _is_record(tp):
            out.update(numeric_paths(value, path))
        elif typing.get_origin(tp) is dict and value:
            for key, sub in value.items():
                if dataclasses.is_dataclass(sub):
                    out.update(numeric_paths(sub, _path(path, key)))
        elif tp is float:
            out[path] = value
    return out


def field_rule(record: Any, path: str) -> tuple[Rule | None, bool]:
    """The :class:`Rule` and ``allow_inf`` flag of the float field at ``path`` in ``record``."""
    parts = path.split(".")
    obj = record
    for i, part in enumerate(parts):
        if isinstance(obj, dict):
            obj = obj[part]
            continue
        fmap = {f.name: f for f in dataclasses.fields(obj)}
        f = fmap[part]
        if i == len(parts) - 1:
            return f.metadata.get("rule"), bool(f.metadata.get("allow_inf"))
        obj = getattr(obj, part)
    return None, False


def to_mapping(record: Any) -> dict[str, Any]:
    """The record as nested plain dicts (``None`` optional tables left out), for writing TOML."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(record):
        if not f.init:
            continue
        value = getattr(record, f.name)
        if value is None:
            continue
        if dataclasses.is_dataclass(value):
            out[f.name] = to_mapping(value)
        elif isinstance(value, dict):
            out[f.name] = {
                k: (to_mapping(v) if dataclasses.is_dataclass(v) else v) for k, v in value.items()
            }
        else:
            out[f.name] = value
    return out

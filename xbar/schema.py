"""Typed, validated TOML records: the one mechanism behind every card and config.

A record type is a frozen dataclass whose fields carry their documentation,
unit and allowed range in ``metadata`` (built with :func:`spec`).  The loader
:func:`build` turns a parsed TOML table into such a dataclass, checking every
field on the way and raising :class:`xbar.errors.CardError` (or the error type
the caller asks for) that names the file, the dotted field path, the value and
the rule.  Unknown keys get a "did you mean" hint.

Supported field types: ``float``, ``int``, ``bool``, ``str``, each optionally
``| None`` (a field that may be left out, default ``None``), a nested record
dataclass, ``Optional[record]`` (an optional table), ``tuple[scalar, ...]`` (a
TOML array; the field's rule applies to every element), ``tuple[record, ...]``
(an array of tables, e.g. ``[[tasks]]``), and ``dict[str, record]`` (a table of
named sub-tables, e.g. the conditions of a card).

A record may define ``check(self) -> list[tuple[str, str]]`` for rules that tie
fields together: it returns ``(field name, message)`` problems, and
:func:`build` raises the first one with the field's dotted path.

:func:`validate` applies the same checks to a record built in Python, and
:func:`reference` writes every field of a record as a Markdown table (the
generated ``docs/config-reference.md``).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import types
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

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
    min_items: int = 0,
    unique: bool = False,
    default_text: str = "",
) -> dict[str, Any]:
    """Field metadata: documentation, unit and allowed range.

    Use as ``x_S: float = field(metadata=spec("...", unit="S", lo=0, lo_open=True))``.
    ``allow_inf`` admits ``inf`` (e.g. an infinite retention time).  For a tuple
    field, ``min_items`` is the least number of elements and ``unique`` refuses
    repeated ones; the bounds and choices apply to each element.
    ``default_text`` describes a default computed at run time (shown in the
    reference instead of ``None``).
    """
    return {
        "doc": doc,
        "unit": unit,
        "rule": Rule(lo, hi, lo_open, hi_open, choices),
        "allow_inf": allow_inf,
        "min_items": min_items,
        "unique": unique,
        "default_text": default_text,
    }


def param(default: Any = dataclasses.MISSING, doc: str = "", **rule: Any) -> Any:
    """A record field: ``field(default=default, metadata=spec(doc, **rule))``.

    ``x_s: float = param(0.02, "A time constant.", unit="s", lo=0, lo_open=True)``; without a
    default (``param(doc="...")``) the field is required.  ``rule`` takes the keywords of
    :func:`spec`.
    """
    return dataclasses.field(default=default, metadata=spec(doc, **rule))


def closest(key: str, allowed: Any) -> str:
    """A ``"; did you mean 'x'?"`` hint for a misspelt ``key`` (empty when nothing is close)."""
    close = difflib.get_close_matches(str(key), [str(a) for a in allowed], n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def check_keys(
    data: Mapping[str, Any],
    allowed: Any,
    *,
    source: str | None,
    prefix: str = "",
    error: type[InputError] = CardError,
    what: str = "field",
) -> None:
    """Refuse a key of ``data`` that is not in ``allowed``, with a close-match hint.

    Raises
    ------
    InputError
        (of type ``error``) naming the dotted path of the first unknown key and
        listing the allowed ones.
    """
    allowed = list(allowed)
    for key in data:
        if key not in allowed:
            raise error(
                f"unknown {what}{closest(key, allowed)} (allowed here: {', '.join(allowed)})",
                source=source,
                field=_path(prefix, str(key)),
            )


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
    what: str = "field",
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
    what
        What an unknown key of ``data`` is called in the message (``"table"`` for a
        record that is a whole file).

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
    check_keys(data, fields, source=source, prefix=prefix, error=error, what=what)
    values: dict[str, Any] = {}
    for name, f in fields.items():
        path = _path(prefix, name)
        if data.get(name) is None:  # absent (a mapping built in Python may say None)
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                rule = f.metadata.get("rule")
                detail = f" ({rule.describe()}{_unit(f)})" if rule else ""
                if _is_record(hints[name]):
                    detail = f": a table [{path}]"
                raise error(f"is required{detail}", source=source, field=path)
            continue
        values[name] = _convert(hints[name], f, data[name], _Where(source, path, error))
    record = cls(**values)
    check = getattr(record, "check", None)
    if callable(check):
        for name, message in check() or ():
            raise error(
                message,
                source=source,
                field=_path(prefix, name),
                value=getattr(record, name, None),
            )
    return record


def validate(
    record: Any,
    *,
    source: str | None = None,
    prefix: str = "",
    error: type[InputError] = CardError,
) -> None:
    """Check a record built in Python by the rules :func:`build` applies to a file.

    Raises
    ------
    InputError
        (of type ``error``) naming the first field that breaks its rule.
    """
    build(type(record), to_mapping(record), source=source or "<python>", prefix=prefix, error=error)


def _unit(f: dataclasses.Field) -> str:
    """The field's unit as a suffix: ``" s"`` after a bound, ``" (V)"`` otherwise."""
    unit = f.metadata.get("unit", "")
    if not unit:
        return ""
    rule = f.metadata.get("rule")
    bounded = rule is not None and (rule.lo is not None or rule.hi is not None)
    return f" {unit}" if bounded else f" ({unit})"


class _Where(NamedTuple):
    """Where a value being checked came from: the file, the dotted field, the error type."""

    source: str
    path: str
    error: type[InputError]


def _convert(
    tp: Any,
    f: dataclasses.Field,
    value: Any,
    at: _Where,
) -> Any:
    source, path, error = at
    inner = _optional_inner(tp)
    if inner is not None:
        tp = inner
    if _is_record(tp):
        if dataclasses.is_dataclass(value) and isinstance(value, tp):
            value = to_mapping(value)
        return build(tp, value, source=source, prefix=path, error=error)
    if typing.get_origin(tp) is tuple:
        return _sequence(tp, f, value, at)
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
                out[str(key)] = _scalar(vtype, f, sub, _Where(source, sub_path, error))
        return out
    return _scalar(tp, f, value, at)


def _sequence(
    tp: Any,
    f: dataclasses.Field,
    value: Any,
    at: _Where,
) -> tuple:
    source, path, error = at
    args = typing.get_args(tp)
    etype = args[0]
    if not isinstance(value, (list, tuple)):
        raise error(
            f"must be an array [...] (got {value!r})", source=source, field=path, value=value
        )
    n_min = f.metadata.get("min_items", 0)
    if len(value) < n_min:
        raise error(
            f"must list at least {n_min} item{'s' if n_min > 1 else ''} (got {len(value)})",
            source=source,
            field=path,
            value=value,
        )
    out = []
    for i, item in enumerate(value):
        sub = f"{path}[{i}]"
        if _is_record(etype):
            if dataclasses.is_dataclass(item):
                item = to_mapping(item)
            out.append(build(etype, item, source=source, prefix=sub, error=error))
        else:
            out.append(_scalar(etype, f, item, _Where(source, sub, error)))
    if f.metadata.get("unique"):
        seen: list[Any] = []
        for item in out:
            if item in seen:
                raise error(f"lists {item} more than once", source=source, field=path, value=value)
            seen.append(item)
    return tuple(out)


def _scalar(
    tp: Any,
    f: dataclasses.Field,
    value: Any,
    at: _Where,
) -> Any:
    source, path, error = at
    rule: Rule | None = f.metadata.get("rule")
    if hasattr(value, "dtype") and getattr(value, "shape", None) == ():
        value = value.item()  # a NumPy scalar (e.g. from a sweep's grid) as its Python value
    if tp is bool:
        if not isinstance(value, bool):
            raise error(f"must be true or false (got {value!r})", source=source, field=path)
        return value
    bounds = ""
    if rule is not None and rule.choices is None and (rule.lo is not None or rule.hi is not None):
        bounds = " " + rule.describe()
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise error(f"must be an integer{bounds} (got {value!r})", source=source, field=path)
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise error(
                f"must be a number{bounds}{_unit(f)} (got {value!r})", source=source, field=path
            )
        value = float(value)
        if math.isnan(value) or (math.isinf(value) and not f.metadata.get("allow_inf")):
            raise error(
                f"must be finite{bounds and ' and' + bounds}{_unit(f)} (got {value!r})",
                source=source,
                field=path,
            )
    elif tp is str:
        if not isinstance(value, str):
            raise error(f"must be a string (got {value!r})", source=source, field=path)
    if rule is not None and not rule.admits(value):
        hint = closest(value, rule.choices) if rule.choices and isinstance(value, str) else ""
        kind = "an integer " if tp is int else ""
        raise error(
            f"must be {kind}{rule.describe()}{_unit(f)} (got {value!r}){hint}",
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
        elif isinstance(value, tuple):
            out[f.name] = [to_mapping(v) if dataclasses.is_dataclass(v) else v for v in value]
        elif isinstance(value, dict):
            out[f.name] = {
                k: (to_mapping(v) if dataclasses.is_dataclass(v) else v) for k, v in value.items()
            }
        else:
            out[f.name] = value
    return out

"""The rule registry: names, parameter records, constants and traces for compiled code.

Each rule's module provides its parameter record (fields with :func:`xbar.schema.spec`
metadata), its constants record (a NamedTuple built from the parameters), its traces (a
NamedTuple of arrays) and its compiled hooks (:mod:`xbar.learning.hooks`: ``on_pre``,
``on_post``, the trace decay and, for ASP, the decay phase); :data:`REGISTRY` joins them under
the rule's name.  Adding a rule is its own module and one registry entry: the network's loops
call the hooks and never name a rule.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from xbar import schema
from xbar.compiled import constants_from
from xbar.errors import ConfigError
from xbar.learning.asp import ASPConstants, ASPParams, asp_constants, asp_traces
from xbar.learning.hooks import NoRule, no_traces
from xbar.learning.powerlaw import (
    PowerLawConstants,
    PowerLawParams,
    powerlaw_traces,
)
from xbar.learning.stdp import STDPConstants, STDPParams, stdp_traces
from xbar.learning.terms import NetworkTerms

RuleParams = STDPParams | PowerLawParams | ASPParams


@dataclass(frozen=True)
class RuleEntry:
    """One learning rule as the network sees it.

    Parameters
    ----------
    params
        The rule's parameter record class (a frozen dataclass with ``spec`` metadata).
    constants_class
        The NamedTuple class of its constants (the hooks are registered for it).
    constants
        ``constants(params, net) -> rc``: the rule's constants for compiled code, or
        ``None``: every constant is the parameter record's value of its name
        (:func:`xbar.compiled.constants_from`).
    traces
        ``traces(n_inputs, n_neurons)``: the rule's traces before any spike.
    """

    params: type
    constants_class: type
    constants: Callable[[Any, NetworkTerms], Any] | None
    traces: Callable[[int, int], Any]


#: Rule name -> its entry.
REGISTRY: dict[str, RuleEntry] = {
    "stdp": RuleEntry(STDPParams, STDPConstants, None, stdp_traces),
    "powerlaw": RuleEntry(PowerLawParams, PowerLawConstants, None, powerlaw_traces),
    "asp": RuleEntry(ASPParams, ASPConstants, asp_constants, asp_traces),
}
RULE_NAMES: tuple[str, ...] = tuple(REGISTRY)
#: Rule name -> parameter class.
RULES: dict[str, type] = {name: e.params for name, e in REGISTRY.items()}


def rule_from_dict(
    name: str, values: dict[str, Any] | None = None, *, source: str | None = None
) -> RuleParams:
    """Build and validate the parameters of rule ``name`` from a config table.

    :func:`xbar.schema.build` checks every field against its :func:`xbar.schema.spec`
    metadata, then the record's ``check()`` (rules between fields, e.g. ASP's
    ``w_base <= w_max``).

    Parameters
    ----------
    name
        The rule's name, one of :data:`RULE_NAMES`; it is also the table's path in messages.
    values
        The table (``None``: every default).
    source
        The file (or other origin) the table came from, for messages.

    Returns
    -------
    STDPParams, PowerLawParams or ASPParams
        The rule's parameter record.

    Raises
    ------
    ConfigError
        For an unknown rule or field (with a close-match hint) or an out-of-range value,
        naming ``<rule>.<field>``.
    """
    if name not in REGISTRY:
        raise ConfigError(
            f"unknown rule {name!r}; choose from {', '.join(RULE_NAMES)}"
            + schema.closest(name, RULE_NAMES),
            source=source,
            field="rules",
            value=name,
        )
    cls = REGISTRY[name].params
    if values is None:
        values = {}
    elif not isinstance(values, Mapping):
        raise ConfigError(
            f"must be a table, got {type(values).__name__}", source=source, field=name
        )
    values = dict(values)
    known = {f.name for f in dataclasses.fields(cls)}
    for key in values:
        others = [r for r, e in REGISTRY.items() if r != name and _has_field(e.params, key)]
        if key not in known and others:
            raise ConfigError(
                f"is a key of [{others[0]}], not of [{name}]",
                source=source,
                field=f"{name}.{key}",
                value=values[key],
            )
    presets = getattr(cls, "presets", None)
    if presets is not None:
        preset = values.get("preset", _default(cls, "preset"))
        if isinstance(preset, str) and preset in presets:
            values = {**presets[preset], **values}
        # else: the schema refuses the value, naming <rule>.preset and the choices
    return schema.build(cls, values, source=source or "", prefix=name, error=ConfigError)


def _has_field(cls: type, key: str) -> bool:
    return any(f.name == key for f in dataclasses.fields(cls))


def _default(cls: type, key: str) -> Any:
    return next(f.default for f in dataclasses.fields(cls) if f.name == key)


def kernel_rule(
    rule: RuleParams | None, net: NetworkTerms
) -> tuple[Any, Callable[[int, int], Any]]:
    """The constants and the traces factory of ``rule`` for compiled code.

    Parameters
    ----------
    rule
        The rule's parameters, or ``None`` for no learning.
    net
        What the rule's constants may read of the network.

    Returns
    -------
    tuple
        ``(rc, traces)``: the constants record (:class:`~xbar.learning.hooks.NoRule` for
        ``None``) and ``traces(n_inputs, n_neurons)``, which makes the rule's traces.

    Raises
    ------
    ConfigError
        For a parameter object of no registered rule, or one (built in Python) whose
        field breaks its rule, naming ``<rule>.<field>``.
    """
    if rule is None:
        return NoRule(), no_traces
    entry = REGISTRY.get(getattr(rule, "name", ""))
    if entry is None or not isinstance(rule, entry.params):
        raise ConfigError(
            f"unknown rule parameters {type(rule).__name__}; "
            f"registered: {', '.join(e.params.__name__ for e in REGISTRY.values())}"
        )
    schema.validate(rule, prefix=rule.name, error=ConfigError)
    if entry.constants is None:
        return constants_from(entry.constants_class, rule), entry.traces
    return entry.constants(rule, net), entry.traces

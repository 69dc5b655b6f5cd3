"""The rule registry: names, parameter classes, the compiled loop's codes and constants.

Each rule's module provides its parameter record (fields with :func:`xbar.schema.spec`
metadata), its named places ``RC_*`` in the compiled loop's rule-constant vector ``rc``
and the function that fills that vector; :data:`REGISTRY` joins them under the rule's
name.  Adding a rule touches its own module and this registry (and the compiled loop).

The per-neuron post traces ``post1``/``post2`` and the per-input accumulating trace
mean different things under different rules; the table of what each holds is in the
docstring of :class:`xbar.snn.network.NetworkState`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from xbar import schema
from xbar.errors import ConfigError
from xbar.learning.asp import ASPParams, asp_constants
from xbar.learning.powerlaw import PowerLawParams, powerlaw_constants
from xbar.learning.stdp import STDPParams, stdp_constants
from xbar.learning.terms import NetworkTerms

RuleParams = STDPParams | PowerLawParams | ASPParams

#: Integer codes of the rules inside the compiled time-step loop.
RULE_NONE, RULE_STDP, RULE_POWERLAW, RULE_ASP = 0, 1, 2, 3


@dataclass(frozen=True)
class RuleEntry:
    """One learning rule as the network sees it.

    Parameters
    ----------
    params
        The rule's parameter record class (a frozen dataclass with ``spec`` metadata).
    code
        The rule's code in the compiled loop (``RULE_*``).
    constants
        ``constants(params, net) -> rc``: the rule's constant vector for the compiled
        loop, indexed by the ``RC_*`` names of the rule's module.
    """

    params: type
    code: int
    constants: Callable[[Any, NetworkTerms], np.ndarray]


#: Rule name -> its entry.
REGISTRY: dict[str, RuleEntry] = {
    "stdp": RuleEntry(STDPParams, RULE_STDP, stdp_constants),
    "powerlaw": RuleEntry(PowerLawParams, RULE_POWERLAW, powerlaw_constants),
    "asp": RuleEntry(ASPParams, RULE_ASP, asp_constants),
}
RULE_NAMES: tuple[str, ...] = tuple(REGISTRY)
#: Rule name -> parameter class.
RULES: dict[str, type] = {name: e.params for name, e in REGISTRY.items()}
#: Rule name -> code in the compiled loop.
RULE_CODES: dict[str, int] = {name: e.code for name, e in REGISTRY.items()}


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
    return schema.build(
        REGISTRY[name].params, values or {}, source=source or "", prefix=name, error=ConfigError
    )


def kernel_rule(rule: RuleParams | None, net: NetworkTerms) -> tuple[int, np.ndarray]:
    """The compiled loop's rule code and constant vector for ``rule``.

    Parameters
    ----------
    rule
        The rule's parameters, or ``None`` for no learning.
    net
        What the rule's constants may read of the network.

    Returns
    -------
    tuple of int and numpy.ndarray
        ``(code, rc)``; ``(RULE_NONE, zeros(1))`` for ``None``.

    Raises
    ------
    ConfigError
        For a parameter object of no registered rule, or one (built in Python) whose
        field breaks its rule, naming ``<rule>.<field>``.
    """
    if rule is None:
        return RULE_NONE, np.zeros(1)
    entry = REGISTRY.get(getattr(rule, "name", ""))
    if entry is None or not isinstance(rule, entry.params):
        raise ConfigError(
            f"unknown rule parameters {type(rule).__name__}; "
            f"registered: {', '.join(e.params.__name__ for e in REGISTRY.values())}"
        )
    schema.validate(rule, prefix=rule.name, error=ConfigError)
    return entry.code, entry.constants(rule, net)

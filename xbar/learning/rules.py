"""Rule selection: names, the parameter union, and the codes the compiled loop uses."""

from __future__ import annotations

import dataclasses
import difflib
from typing import Any, Union

from xbar.errors import ConfigError
from xbar.learning.asp import ASPParams
from xbar.learning.powerlaw import PowerLawParams
from xbar.learning.stdp import STDPParams

RuleParams = Union[STDPParams, PowerLawParams, ASPParams]

#: Rule name -> parameter class.
RULES: dict[str, type] = {"stdp": STDPParams, "powerlaw": PowerLawParams, "asp": ASPParams}
RULE_NAMES: tuple[str, ...] = tuple(RULES)

#: Integer codes of the rules inside the compiled time-step loop.
RULE_NONE, RULE_STDP, RULE_POWERLAW, RULE_ASP = 0, 1, 2, 3
RULE_CODES: dict[str, int] = {"stdp": RULE_STDP, "powerlaw": RULE_POWERLAW, "asp": RULE_ASP}


def rule_from_dict(name: str, values: dict[str, Any] | None = None, *,
                   source: str | None = None) -> RuleParams:
    """Build and validate the parameters of rule ``name`` from a config table.

    Raises
    ------
    ConfigError
        For an unknown rule or field (with a close-match hint) or an out-of-range value.
    """
    if name not in RULES:
        hint = difflib.get_close_matches(name, RULE_NAMES, n=1)
        raise ConfigError(
            f"unknown rule {name!r}; choose from {', '.join(RULE_NAMES)}"
            + (f" (did you mean {hint[0]!r}?)" if hint else ""),
            source=source, field="rules", value=name,
        )
    cls = RULES[name]
    values = dict(values or {})
    fields = {f.name for f in dataclasses.fields(cls)}
    for key in values:
        if key not in fields:
            hint = difflib.get_close_matches(key, fields, n=1)
            raise ConfigError(
                "unknown field" + (f" (did you mean {hint[0]!r}?)" if hint else
                                   f"; allowed: {', '.join(sorted(fields))}"),
                source=source, field=f"{name}.{key}", value=values[key],
            )
    try:
        params = cls(**values)
    except TypeError as exc:  # pragma: no cover - guarded above
        raise ConfigError(str(exc), source=source, field=name) from exc
    params.validate(source)
    return params

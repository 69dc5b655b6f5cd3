"""Parsing of quantities with units at the edge (command line, configs).

Inside xbar every quantity is a float in SI units; strings such as ``"30min"``
are turned into seconds here and nowhere else.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal

from xbar.errors import InputError

#: Seconds per time unit accepted in durations.
TIME_UNITS_S: dict[str, float] = {
    "ms": 1e-3,
    "s": 1.0,
    "min": 60.0,
    "h": 3600.0,
}

_DURATION = re.compile(r"^\s*([0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*([a-zA-Z]+)\s*$")


def parse_duration_s(text: str, *, source: str | None = None, field: str | None = None) -> float:
    """Parse a duration such as ``"30min"``, ``"1.5h"`` or ``"350ms"`` into seconds.

    Parameters
    ----------
    text
        A non-negative number immediately followed (spaces allowed) by one of
        ``ms``, ``s``, ``min``, ``h``.
    source, field
        Where the text came from, for the error message.

    Returns
    -------
    float
        The duration in seconds.

    Raises
    ------
    InputError
        If the text is not a number with a known unit.

    Examples
    --------
    >>> parse_duration_s("30min")
    1800.0
    """
    m = _DURATION.match(text)
    if not m:
        raise InputError(
            f"bad duration {text!r}: expected a number and a unit "
            f"({', '.join(TIME_UNITS_S)}), e.g. '30min'",
            source=source,
            field=field,
            value=text,
        )
    number, unit = m.groups()
    if unit not in TIME_UNITS_S:
        raise InputError(
            f"bad duration {text!r}: unknown unit {unit!r}; allowed units are "
            f"{', '.join(TIME_UNITS_S)}",
            source=source,
            field=field,
            value=text,
        )
    # decimal arithmetic so that '350ms' is exactly 0.35, not 0.35000000000000003
    value = float(Decimal(number) * Decimal(repr(TIME_UNITS_S[unit])))
    if not math.isfinite(value):
        raise InputError(
            f"bad duration {text!r}: too large", source=source, field=field, value=text
        )
    return value

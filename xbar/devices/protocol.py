"""Condition protocols: ``"7*(h2:30min,air:10min),air:48h"`` -> a list of phases.

Grammar (whitespace ignored)::

    protocol := item ("," item)*
    item     := CONDITION ":" DURATION  |  COUNT "*" "(" protocol ")"

``DURATION`` is a number with a unit ``ms``, ``s``, ``min`` or ``h``; ``COUNT``
a positive integer; repetitions nest.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

from xbar.errors import ProtocolError
from xbar.units import parse_duration_s

#: Most phases a protocol may expand to (a guard against typos like 10000000*(...)).
MAX_PHASES = 100_000
#: Deepest nesting of N*(...) repetitions a protocol may have.
MAX_NESTING = 50

#: What a condition name may look like (cards are checked against it too).
CONDITION_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_\-]*$")

_TOKEN = re.compile(
    r"\s*(?:(?P<num>\d+)\s*\*|(?P<open>\()|(?P<close>\))|(?P<comma>,)|"
    r"(?P<step>[A-Za-z_][A-Za-z0-9_\-]*\s*:\s*[0-9.eE+\-]+\s*[A-Za-z]+))"
)


@dataclass(frozen=True)
class Phase:
    """One constant-condition phase of a protocol."""

    condition: str
    duration_s: float


def parse_protocol(
    text: str, *, conditions: Iterable[str] | None = None, source: str = "--protocol"
) -> list[Phase]:
    """Parse a protocol string into phases.

    Parameters
    ----------
    text
        e.g. ``"15*(h2:30min,air:10min)"``.
    conditions
        If given, every condition must be one of these.
    source
        Where the text came from, for messages.

    Raises
    ------
    ProtocolError
        For a malformed string (the message shows the position), a zero or
        negative duration or count, or an unknown condition.

    Examples
    --------
    >>> [(p.condition, p.duration_s) for p in parse_protocol("2*(h2:1min),air:1s")]
    [('h2', 60.0), ('h2', 60.0), ('air', 1.0)]
    """
    tokens = _tokenize(text, source)
    phases, pos = _parse_items(tokens, 0, text, source)
    if pos != len(tokens):
        _fail(
            text,
            tokens[pos][1],
            "unexpected ')'" if tokens[pos][0] == "close" else "expected ',' between items",
            source,
        )
    if not phases:
        raise ProtocolError("is empty: give items like 'h2:30min'", source=source)
    if conditions is not None:
        allowed = tuple(conditions)
        for ph in phases:
            if ph.condition not in allowed:
                raise ProtocolError(
                    f"uses condition {ph.condition!r}, which the card does not define "
                    f"(defined: {', '.join(allowed)})",
                    source=source,
                    value=ph.condition,
                )
    return phases


def _tokenize(text: str, source: str) -> list[tuple[str, int, str]]:
    tokens = []
    pos = 0
    while pos < len(text):
        if text[pos:].strip() == "":
            break
        m = _TOKEN.match(text, pos)
        if not m:
            _fail(text, pos, "expected CONDITION:DURATION (e.g. h2:30min) or N*(...)", source)
        kind = m.lastgroup
        start = m.start(kind)
        tokens.append((kind, start, m.group(kind)))
        pos = m.end()
    return tokens


def _parse_items(tokens, i, text, source, depth: int = 0) -> tuple[list[Phase], int]:
    phases: list[Phase] = []
    expect_item = True
    while i < len(tokens):
        kind, pos, value = tokens[i]
        if expect_item:
            if kind == "step":
                name, _, dur = value.partition(":")
                d = parse_duration_s(dur.strip(), source=source)
                if d <= 0:
                    _fail(text, pos, f"duration must be > 0 (got {dur.strip()!r})", source)
                phases.append(Phase(name.strip(), d))
                i += 1
            elif kind == "num":
                n = int(value.rstrip("*").strip())
                if n < 1:
                    _fail(text, pos, "repeat count must be >= 1", source)
                if i + 1 >= len(tokens) or tokens[i + 1][0] != "open":
                    _fail(text, pos, "expected '(' after 'N*'", source)
                if depth >= MAX_NESTING:
                    _fail(text, pos, f"nests repetitions more than {MAX_NESTING} deep", source)
                inner, j = _parse_items(tokens, i + 2, text, source, depth + 1)
                if j >= len(tokens) or tokens[j][0] != "close":
                    _fail(text, len(text), "missing ')'", source)
                if not inner:
                    _fail(text, pos, "empty repetition", source)
                if n * len(inner) + len(phases) > MAX_PHASES:
                    _fail(text, pos, f"expands to more than {MAX_PHASES} phases", source)
                phases.extend(inner * n)
                i = j + 1
            else:
                if kind == "close":
                    return phases, i
                _fail(text, pos, "expected an item", source)
            expect_item = False
        else:
            if kind == "comma":
                expect_item = True
                i += 1
            else:
                return phases, i
    if expect_item and phases:
        _fail(text, len(text), "trailing ','", source)
    return phases, i


def _fail(text: str, pos: int, why: str, source: str):
    lo = max(0, pos - 30)
    around = ("..." if lo else "") + text[lo : pos + 30] + ("..." if pos + 30 < len(text) else "")
    raise ProtocolError(
        f"is malformed at character {pos + 1} ({around!r}): {why}", source=source, value=text
    )

"""SPICE netlists as plain ordered data, rendered deterministically.

A :class:`Netlist` holds a title, library text copied from ``circuits/``,
options, elements and analyses, and renders them in that fixed order with
``\\n`` line endings.  Element and node names are sanitised and unique;
numbers are written with Python's shortest round-trip representation
(``repr(float)``), so a value read back from a netlist is bit-for-bit the
value written; a value that is not finite is refused.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from xbar.errors import DataError

_BAD_CHARS = re.compile(r"[^a-z0-9_]")


def sanitize_name(name: str) -> str:
    """A SPICE-safe name: lower case, ``[a-z0-9_]`` only, never empty.

    Parameters
    ----------
    name
        Any text.

    Returns
    -------
    str
        The name.

    Examples
    --------
    >>> sanitize_name("Col 3/A+")
    'col_3_a_'
    """
    out = _BAD_CHARS.sub("_", str(name).strip().lower())
    return out or "_"


def format_value(value: float, *, what: str = "value") -> str:
    """Format a number for a netlist, round-trip exact; refuse NaN and infinities.

    Parameters
    ----------
    value
        The number.
    what
        What it is, for the error message.

    Returns
    -------
    str
        The shortest text that reads back as ``value``.

    Raises
    ------
    InputError
        For NaN or an infinity.

    Examples
    --------
    >>> format_value(2.5e-05)
    '2.5e-05'
    >>> float(format_value(0.1)) == 0.1
    True
    """
    if isinstance(value, bool):
        raise DataError(f"{what} must be a number (got {value!r})", field=what, value=value)
    x = float(value)
    if not math.isfinite(x):
        raise DataError(
            f"{what} must be finite to be written to a netlist (got {x!r})", field=what, value=x
        )
    if x == 0:
        return "0"
    if x == int(x) and abs(x) < 1e15:
        return str(int(x))
    return repr(x)


@dataclass(frozen=True)
class Element:
    """One netlist line: a device or subcircuit instance.

    Attributes
    ----------
    name
        Element name; its first letter is the SPICE device type (``r``, ``v``, ``x``, ``b``).
    nodes
        Node names, in the device's pin order.
    value
        The value field (a number, or text such as ``"dc 0.3"`` or a subcircuit name).
    params
        ``(name, number)`` instance parameters (for subcircuits), in order.
    """

    name: str
    nodes: tuple[str, ...]
    value: str | float | None = None
    params: tuple[tuple[str, float], ...] = ()

    def render(self) -> str:
        """The element's netlist line (without newline)."""
        parts = [self.name, *self.nodes]
        if self.value is not None:
            parts.append(
                self.value
                if isinstance(self.value, str)
                else format_value(self.value, what=self.name)
            )
        for key, val in self.params:
            parts.append(f"{key}={format_value(val, what=f'{self.name}.{key}')}")
        return " ".join(parts)


@dataclass
class Netlist:
    """An ordered SPICE netlist.

    Render order: title, comments, libraries, options, elements, analyses, ``.end``.

    Parameters
    ----------
    title
        The title line.
    comments
        Comment lines after the title.
    libraries
        ``(path, section)`` pairs of ``.lib`` lines.
    options
        ``.options`` names and values.
    elements
        The circuit's elements.
    analyses
        Analysis lines (``.op``, ``.tran ...``).
    """

    title: str
    comments: list[str] = field(default_factory=list)
    libraries: list[tuple[str, str]] = field(default_factory=list)
    options: dict[str, float] = field(default_factory=dict)
    elements: list[Element] = field(default_factory=list)
    analyses: list[str] = field(default_factory=list)
    _names: dict[str, str] = field(default_factory=dict, repr=False)
    _nodes: dict[str, str] = field(default_factory=dict, repr=False)

    def add(self, name: str, nodes, value=None, params=()) -> Element:
        """Add an element with sanitised element and node names.

        Raises
        ------
        DataError
            For a duplicate element name, or two different element or node names
            that sanitise to the same one (``"n-1"`` and ``"n_1"``), which would
            silently merge them.
        """
        clean = sanitize_name(name)
        if clean in self._names:
            first = self._names[clean]
            why = (
                "" if first == str(name) else f" ({first!r} and {str(name)!r} both sanitise to it)"
            )
            raise DataError(
                f"duplicate element name {clean!r}{why} in netlist {self.title!r}",
                field="element",
                value=str(name),
            )
        clean_nodes = []
        for n in nodes:
            c = sanitize_name(n)
            first = self._nodes.setdefault(c, str(n))
            if first != str(n):
                raise DataError(
                    f"node names {first!r} and {str(n)!r} both sanitise to {c!r} in netlist "
                    f"{self.title!r}; they would be merged into one node",
                    field="node",
                    value=str(n),
                )
            clean_nodes.append(c)
        self._names[clean] = str(name)
        el = Element(clean, tuple(clean_nodes), value, tuple(params))
        self.elements.append(el)
        return el

    def add_library(self, label: str, text: str) -> None:
        """Copy a library's text into the netlist (so the file runs on its own)."""
        self.libraries.append((label, text))

    def render(self) -> str:
        """The netlist text, ``\\n`` line endings, ending with ``.end`` and a newline."""
        lines = [self.title.replace("\n", " ")]
        lines += [f"* {c}" for c in self.comments]
        for label, text in self.libraries:
            lines.append(f"* ---- begin {label} ----")
            lines += [ln.rstrip() for ln in text.replace("\r\n", "\n").strip("\n").split("\n")]
            lines.append(f"* ---- end {label} ----")
        if self.options:
            opts = " ".join(f"{k}={format_value(v, what=k)}" for k, v in self.options.items())
            lines.append(f".options {opts}")
        lines += [el.render() for el in self.elements]
        lines += self.analyses
        lines.append(".end")
        return "\n".join(lines) + "\n"

"""The physical description of a crossbar array (geometry and parasitics)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from xbar.errors import ConfigError
from xbar.ranges import MAX_RESISTANCE_OHM, MIN_RESISTANCE_OHM
from xbar.schema import param, spec

#: Array topologies understood by the solvers and the netlist exporter.
TOPOLOGIES: tuple[str, ...] = ("1R", "1T1R")


@dataclass(frozen=True)
class CrossbarParams:
    """Geometry and parasitic resistances of a crossbar.

    Word line ``i`` (input ``i``, ``0 <= i < rows``) is driven at its column-0 end
    through ``r_driver_ohm``; its nodes ``(i, 0) … (i, cols-1)`` are joined by
    segments of ``r_wire_row_ohm``.  Bit line ``j`` (output ``j``) runs from row 0
    to row ``rows-1``; its nodes are joined by segments of ``r_wire_col_ohm``, and
    its row ``rows-1`` end reaches the sense amplifier's virtual ground (0 V)
    through ``r_sense_ohm``.  The cell ``(i, j)`` joins word node ``(i, j)`` to bit
    node ``(i, j)``; in ``1T1R`` it is in series with an access transistor of
    on-resistance ``r_access_on_ohm``.

    Attributes
    ----------
    rows
        Number of word lines (inputs), >= 1.
    cols
        Number of bit lines (outputs), >= 1.
    topology
        ``"1R"`` (passive) or ``"1T1R"`` (one access transistor per cell).
    r_wire_row_ohm
        Resistance of one word-line segment between adjacent cells, ohm, >= 0.
    r_wire_col_ohm
        Resistance of one bit-line segment between adjacent cells, ohm, >= 0.
    r_driver_ohm
        Output resistance of each word-line driver, ohm, >= 0.
    r_sense_ohm
        Resistance from each bit line's end to the virtual ground, ohm, >= 0.
    r_access_on_ohm
        On-resistance of the access transistor (``1T1R`` only), ohm, >= 0.
    """

    rows: int
    cols: int
    topology: str = "1R"
    r_wire_row_ohm: float = 0.0
    r_wire_col_ohm: float = 0.0
    r_driver_ohm: float = 0.0
    r_sense_ohm: float = 0.0
    r_access_on_ohm: float = 0.0

    def __post_init__(self) -> None:
        for name in ("rows", "cols"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(
                    f"must be an integer >= 1 (got {value!r})", field=name, value=value
                )
        if self.topology not in TOPOLOGIES:
            raise ConfigError(
                f"must be one of {', '.join(TOPOLOGIES)} (got {self.topology!r})",
                field="topology",
                value=self.topology,
            )
        for name in (
            "r_wire_row_ohm",
            "r_wire_col_ohm",
            "r_driver_ohm",
            "r_sense_ohm",
            "r_access_on_ohm",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(
                    f"must be a number of ohms (got {value!r})", field=name, value=value
                )
            if not math.isfinite(value) or value < 0:
                raise ConfigError(
                    f"must be a finite resistance >= 0 ohm (got {value!r})", field=name, value=value
                )
            object.__setattr__(self, name, float(value))

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (self.rows, self.cols)

    @property
    def is_ideal(self) -> bool:
        """True when every wire, driver and sense resistance is zero (the read is Gᵀ·V)."""
        return (
            self.r_wire_row_ohm == 0
            and self.r_wire_col_ohm == 0
            and self.r_driver_ohm == 0
            and self.r_sense_ohm == 0
        )

    @property
    def all_resistive(self) -> bool:
        """True when every wire, driver and sense resistance is > 0 (the fast solver's case)."""
        return (
            self.r_wire_row_ohm > 0
            and self.r_wire_col_ohm > 0
            and self.r_driver_ohm > 0
            and self.r_sense_ohm > 0
        )


def _resistance(doc: str):
    return field(default=0.0, metadata=spec(doc, unit="ohm", lo=0))


#: The config keys of the resistances (ohm) and their CrossbarParams fields.
RESISTANCES = {
    "r_wire_row": "r_wire_row_ohm",
    "r_wire_col": "r_wire_col_ohm",
    "r_driver": "r_driver_ohm",
    "r_sense": "r_sense_ohm",
    "r_access_on": "r_access_on_ohm",
}
RESISTANCE_KEYS = tuple(RESISTANCES)


@dataclass(frozen=True, kw_only=True)
class WireTable:
    """An array's topology and parasitic resistances as a config table gives them: the fields
    an array config's ``[array]`` table and an experiment's ``[synapses]`` table share."""

    topology: str = param(
        "1R",
        '"1R" (a cell at each crossing) or "1T1R" (an access transistor in series).',
        choices=TOPOLOGIES,
    )
    r_wire_row: float = _resistance("Resistance of each word-line segment between two cells.")
    r_wire_col: float = _resistance("Resistance of each bit-line segment between two cells.")
    r_driver: float = _resistance("Resistance at each word line's driven end.")
    r_sense: float = _resistance("Resistance from each bit line's end to virtual ground.")
    r_access_on: float = _resistance("Access transistor on-resistance (1T1R only).")

    def check(self) -> list[tuple[str, str]]:
        """Each resistance is 0 (none) or inside the range the solvers support."""
        for key in RESISTANCES:
            val = getattr(self, key)
            if 0 < val < MIN_RESISTANCE_OHM or val > MAX_RESISTANCE_OHM:
                return [
                    (
                        key,
                        f"= {val!r} ohm is outside the supported range: 0 (none), or "
                        f"{MIN_RESISTANCE_OHM:g} to {MAX_RESISTANCE_OHM:g} ohm",
                    )
                ]
        return []

    def crossbar(self, rows: int, cols: int) -> CrossbarParams:
        """The :class:`CrossbarParams` of a ``rows x cols`` array with these wires."""
        values = {ohm: getattr(self, key) for key, ohm in RESISTANCES.items()}
        return CrossbarParams(rows=rows, cols=cols, topology=self.topology, **values)

"""SPICE export of crossbar arrays and the ngspice backend.

Layers: imports :mod:`xbar.array` and below; PySpice is imported only when the
shared-library backend is first used.
"""

from xbar.spice.crossbar import TIGHT_OPTIONS, crossbar_netlist, node_names
from xbar.spice.netlist import Element, Netlist, format_value, sanitize_name
from xbar.spice.ngspice import (
    INSTALL_HINT,
    NgspiceError,
    NgspiceNotFoundError,
    available,
    find_library,
    find_program,
    run_netlist,
    solve_ngspice,
)
from xbar.spice.raw import RawPlot, read_raw

__all__ = [
    "INSTALL_HINT",
    "TIGHT_OPTIONS",
    "Element",
    "Netlist",
    "NgspiceError",
    "NgspiceNotFoundError",
    "RawPlot",
    "available",
    "crossbar_netlist",
    "find_library",
    "find_program",
    "format_value",
    "node_names",
    "read_raw",
    "run_netlist",
    "sanitize_name",
    "solve_ngspice",
]

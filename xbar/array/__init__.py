"""Crossbar arrays: weight/conductance mapping, ideal and exact nodal reads, DAC/ADC.

Layers: imports :mod:`xbar.devices` (optionally, for cards) and nothing above it.
"""

from xbar.array.errors import ConvergenceError, FloatingNodeError, SolverError
from xbar.array.iv import OhmicIV, SeriesIV, SinhIV, iv_from_card
from xbar.array.linesolver import LineSolver
from xbar.array.nodal import CrossbarSolver, NodalResult
from xbar.array.params import TOPOLOGIES, CrossbarParams
from xbar.array.reads import effective_conductance, ideal_read, kcl_residual

__all__ = [
    "TOPOLOGIES",
    "ConvergenceError",
    "CrossbarParams",
    "CrossbarSolver",
    "FloatingNodeError",
    "LineSolver",
    "NodalResult",
    "OhmicIV",
    "SeriesIV",
    "SinhIV",
    "SolverError",
    "effective_conductance",
    "ideal_read",
    "iv_from_card",
    "kcl_residual",
]

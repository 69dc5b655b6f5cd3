"""Single-cell reads with sneak paths: floating lines, V/2 and V/3 biasing.

Reading cell ``(i, j)`` applies ``v_read_V`` to word line ``i`` and senses bit
line ``j`` at its virtual ground.  What the other lines do is the scheme:

``"floating"``
    Unselected word lines are disconnected from their drivers and unselected
    bit lines from their sense amplifiers: in a 1R array sneak currents flow
    through every other cell.
``"v/2"``
    Unselected word lines and bit lines are driven at ``v_read/2``: unselected
    cells of the selected lines see ``v/2``, all others 0.
``"v/3"``
    Unselected word lines at ``v/3`` and bit lines at ``2v/3``: every unselected
    cell sees at most ``v/3`` in magnitude.

In a 1T1R array only the selected row's access transistors are on; the other
rows' cells are isolated (open), so there is no sneak path; an unselected word
line left floating then touches nothing and its voltage is reported as NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xbar.array import network as _net
from xbar.array.checks import check_conductances
from xbar.array.iv import OhmicIV
from xbar.array.params import CrossbarParams
from xbar.array.reads import element_law
from xbar.errors import InputError

SCHEMES: tuple[str, ...] = ("floating", "v/2", "v/3")


@dataclass(frozen=True)
class CellReadResult:
    """The outcome of a single-cell read.

    Attributes
    ----------
    current_A
        Current into the selected bit line's sense amplifier, A.
    cell_current_A
        Current through the selected cell itself, A.
    ideal_A
        The selected cell's current at the full read voltage with no parasitics
        and no other cells, A.
    sneak_A
        ``current_A − cell_current_A``: what other cells add to the sensed current, A.
    w_V, b_V
        ``(rows, cols)`` word-side and bit-side node voltages, V (NaN: isolated).
    """

    current_A: float
    cell_current_A: float
    ideal_A: float
    sneak_A: float
    w_V: np.ndarray
    b_V: np.ndarray


def read_cell(
    params: CrossbarParams,
    g_S: np.ndarray,
    row: int,
    col: int,
    v_read_V: float,
    *,
    scheme: str = "v/2",
    iv=None,
) -> CellReadResult:
    """Read one cell of a crossbar with a biasing scheme.

    Parameters
    ----------
    params
        The array (any resistances, 1R or 1T1R).
    g_S
        ``(rows, cols)`` cell conductances, S.
    row, col
        The selected cell.
    v_read_V
        Read voltage applied to the selected word line, V.
    scheme
        ``"floating"``, ``"v/2"`` or ``"v/3"``.
    iv
        Cell law (ohmic by default; nonlinear laws are solved by Newton).

    Returns
    -------
    CellReadResult

    Raises
    ------
    InputError
        For an unknown scheme or a cell outside the array.
    xbar.array.errors.FloatingNodeError
        When conducting cells are left without a path to any source.
    """
    g = check_conductances(params, g_S)
    R, C = params.shape
    if scheme not in SCHEMES:
        raise InputError(f"must be one of {', '.join(SCHEMES)} (got {scheme!r})", field="scheme")
    if not (0 <= row < R and 0 <= col < C):
        raise InputError(f"cell ({row}, {col}) is outside the {R}x{C} array", field="row, col")
    if not np.isfinite(v_read_V):
        raise InputError(f"must be finite (got {v_read_V!r})", field="v_read_V")
    iv = OhmicIV() if iv is None else iv
    law = element_law(params, iv)
    v = float(v_read_V)

    v_rows = np.zeros(R)
    v_cols = np.zeros(C)
    drive = np.ones(R, bool)
    sense = np.ones(C, bool)
    if scheme == "floating":
        drive[:] = False
        sense[:] = False
        drive[row] = True
        sense[col] = True
    elif scheme == "v/2":
        v_rows[:] = v / 2
        v_cols[:] = v / 2
    else:
        v_rows[:] = v / 3
        v_cols[:] = 2 * v / 3
    v_rows[row] = v
    v_cols[col] = 0.0
    mask = g > 0
    if params.topology == "1T1R":
        on = np.zeros((R, C), bool)
        on[row] = True
        mask &= on
    net = _net.build_network(params, drive_rows=drive, sense_cols=sense, cell_mask=mask)
    if getattr(law, "linear", True):
        from xbar.array.reads import effective_conductance

        w, b, i_term = _net.solve_linear(net, effective_conductance(params, g), v_rows, v_cols)
    else:
        w, b, i_term, _ = _net.solve_nonlinear(net, g, law, v_rows, v_cols)
    w, b = w[0], b[0]
    current = float(i_term[0, R + col])
    cell_v = w[row, col] - b[row, col]
    cell_i = float(law.current(np.array(g[row, col]), np.array(cell_v)))
    ideal = float(law.current(np.array(g[row, col]), np.array(v)))
    return CellReadResult(
        current_A=current,
        cell_current_A=cell_i,
        ideal_A=ideal,
        sneak_A=current - cell_i,
        w_V=w,
        b_V=b,
    )

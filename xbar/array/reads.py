"""Cell-element laws, ideal reads and the KCL balance of a solved crossbar.

A cell *element* is what joins word node ``W[i, j]`` to bit node ``B[i, j]``: the
cell, or for 1T1R the cell in series with its access transistor's on-resistance.
The ideal reads here ignore every wire, driver and sense resistance; the KCL terms
are the net current leaving each node of a solution, each element in difference form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xbar.array.checks import check_voltages
from xbar.array.iv import OhmicIV, SeriesIV
from xbar.array.params import CrossbarParams


@dataclass(frozen=True)
class NodalResult:
    """The solution of a batch of reads.

    Attributes
    ----------
    currents_A
        ``(reads, cols)`` output current of each bit line into its sense amplifier, A.
    w_V, b_V
        ``(reads, rows, cols)`` word-side and bit-side node voltage of each cell, V.
    cell_v_V
        ``(reads, rows, cols)`` voltage across each cell itself (for 1T1R without
        the transistor's drop), V.
    iterations
        CG iterations (ohmic, fast path) or Newton iterations (nonlinear) of the
        last solve; 0 for direct solves.
    method
        The path that produced it: ``"lines"``, ``"sparse"`` or ``"ideal"``; after an
        automatic fallback, ``"sparse (fallback: <why>)"``.
    """

    currents_A: np.ndarray
    w_V: np.ndarray
    b_V: np.ndarray
    cell_v_V: np.ndarray
    iterations: int = 0
    method: str = ""


def element_law(params: CrossbarParams, iv=None):
    """The law of one cell element: the cell, or for 1T1R the cell in series with the transistor."""
    iv = OhmicIV() if iv is None else iv
    if params.topology == "1T1R" and params.r_access_on_ohm > 0:
        return SeriesIV(iv, params.r_access_on_ohm)
    return iv


def effective_conductance(params: CrossbarParams, g_S: np.ndarray) -> np.ndarray:
    """Conductance of each ohmic cell element (S): ``G``, or ``G / (1 + G r_on)`` for 1T1R.

    Parameters
    ----------
    params
        The array (its topology and access on-resistance).
    g_S
        ``(rows, cols)`` cell conductances, S.

    Returns
    -------
    numpy.ndarray
        ``(rows, cols)`` element conductances, S.
    """
    g = np.asarray(g_S, dtype=float)
    if params.topology == "1T1R" and params.r_access_on_ohm > 0:
        return g / (1.0 + g * params.r_access_on_ohm)
    return g


def ideal_read(g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
    """The ideal crossbar read ``I = Gᵀ·V``.

    Parameters
    ----------
    g_S
        ``(rows, cols)`` conductances, S.
    v_V
        ``(rows,)`` or ``(reads, rows)`` read voltages, V.

    Returns
    -------
    ndarray
        ``(cols,)`` or ``(reads, cols)`` column currents, A.

    Examples
    --------
    >>> ideal_read(np.array([[1e-6, 2e-6]]), np.array([0.5]))
    array([5.e-07, 1.e-06])
    """
    return np.asarray(v_V, float) @ np.asarray(g_S, float)


def ideal_element_read(
    params: CrossbarParams, g_S: np.ndarray, v_V: np.ndarray, iv=None
) -> np.ndarray:
    """Column currents without wire, driver or sense parasitics (each cell sees its full V_i).

    For ohmic 1R cells this is ``Gᵀ·V``; a 1T1R cell keeps its access
    transistor in series; a nonlinear cell its own law.  ``(reads, cols)``, A.
    """
    v = check_voltages(params, v_V)
    law = element_law(params, iv)
    if getattr(law, "linear", True):
        return v @ effective_conductance(params, g_S)
    return law.current(np.asarray(g_S, float)[None], v[:, :, None]).sum(axis=1)


def cell_voltage(law, g_S: np.ndarray, v_elem: np.ndarray) -> np.ndarray:
    """The voltage across each cell from the voltage across its element (cell and access
    device in series for 1T1R)."""
    if isinstance(law, SeriesIV):
        return law.cell_voltage(g_S, v_elem)
    return v_elem


def kcl_terms(
    params: CrossbarParams, law, g_S: np.ndarray, v: np.ndarray, w: np.ndarray, b: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Net current leaving each word and bit node, each element in difference form.

    Parameters
    ----------
    params
        The array; every wire, driver and sense resistance must be > 0.
    law
        The cell-element law (:func:`element_law`).
    g_S
        ``(rows, cols)`` cell conductances, S.
    v
        ``(reads, rows)`` driver voltages, V.
    w, b
        ``(reads, rows, cols)`` word and bit node voltages, V.

    Returns
    -------
    fw, fb : ndarray, shape (reads, rows, cols)
        Net current leaving each word and each bit node, A.
    """
    gw, gb = 1 / params.r_wire_row_ohm, 1 / params.r_wire_col_ohm
    gd, gs = 1 / params.r_driver_ohm, 1 / params.r_sense_ohm
    i_cell = law.current(g_S, w - b)
    fw = i_cell.copy()
    seg = gw * (w[..., 1:] - w[..., :-1])  # current from j+1 to j
    fw[..., 1:] += seg
    fw[..., :-1] -= seg
    fw[..., 0] += gd * (w[..., 0] - v)
    fb = -i_cell
    segb = gb * (b[..., 1:, :] - b[..., :-1, :])
    fb[..., 1:, :] += segb
    fb[..., :-1, :] -= segb
    fb[..., -1, :] += gs * b[..., -1, :]
    return fw, fb


def kcl_residual(
    params: CrossbarParams, g_S: np.ndarray, v_V: np.ndarray, result: NodalResult, *, iv=None
) -> np.ndarray:
    """Net current leaving every node, computed element by element from a solution.

    An independent check of a solve: every wire segment, driver, sense resistor
    and cell current is recomputed from the node voltages and summed at each
    node.  Only for arrays with every wire, driver and sense resistance > 0.

    Parameters
    ----------
    params
        The array.
    g_S
        ``(rows, cols)`` cell conductances, S.
    v_V
        ``(reads, rows)`` read voltages, V.
    result
        The solution to check.
    iv
        The cells' read law (default: ohmic).

    Returns
    -------
    ndarray, shape (reads, 2, rows, cols)
        ``[:, 0]`` at word nodes, ``[:, 1]`` at bit nodes, A.
    """
    if not params.all_resistive:
        raise ValueError("kcl_residual needs every wire, driver and sense resistance > 0")
    law = element_law(params, iv)
    v = check_voltages(params, v_V)
    fw, fb = kcl_terms(params, law, np.asarray(g_S, float), v, result.w_V, result.b_V)
    return np.stack([fw, fb], axis=1)

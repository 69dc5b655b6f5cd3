"""The IR drop of a solved read, and a read's error against the ideal one."""

from __future__ import annotations

import numpy as np

from xbar.errors import InputError


def ir_drop_V(v_in_V: np.ndarray, cell_v_V: np.ndarray) -> tuple[np.ndarray, ...]:
    """The IR drop of each cell of one read: ``V_in - V_cell``.

    Parameters
    ----------
    v_in_V
        The read's input voltages, shape ``(rows,)``, V.
    cell_v_V
        The voltage across each cell, shape ``(rows, cols)``, V.

    Returns
    -------
    v_in, v_cell, drop : ndarray
        Each ``(rows, cols)``: the row's input, the cell's voltage and their difference, V.
    """
    v_in_V = np.asarray(v_in_V, float)
    cell_v_V = np.asarray(cell_v_V, float)
    if v_in_V.ndim != 1 or cell_v_V.shape[:1] != v_in_V.shape:
        raise InputError(
            f"need v_in_V (rows,) and cell_v_V (rows, cols); got "
            f"{v_in_V.shape} and {cell_v_V.shape}"
        )
    v_in = np.broadcast_to(v_in_V[:, None], cell_v_V.shape)
    return v_in, cell_v_V, v_in - cell_v_V


def relative_error(actual_A: np.ndarray, ideal_A: np.ndarray) -> np.ndarray:
    """``(actual - ideal) / |ideal|`` element by element; where the ideal current is 0, 0 if
    the actual one is too, else ``inf``.

    Parameters
    ----------
    actual_A, ideal_A
        Currents of the same shape, A.

    Returns
    -------
    numpy.ndarray
        The relative errors.
    """
    actual_A = np.asarray(actual_A, dtype=float)
    ideal_A = np.asarray(ideal_A, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(
            ideal_A != 0,
            (actual_A - ideal_A) / np.abs(ideal_A),
            np.where(actual_A == 0, 0.0, np.inf),
        )

"""The read of an array config split over tiles (``[array] tile_rows``, ``tile_cols``).

Each tile is its own crossbar (its wires, drivers and sense amplifiers); column ``j``'s output
is the sum of the sense currents of the tiles that hold it, as a tiled chip sums partial outputs
digitally.  One tile is the whole array.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from xbar.array.config import ArrayConfig
from xbar.array.params import CrossbarParams

#: ``solve(params, g_S, v_V) -> currents_A`` of one tile (another backend than the nodal one).
TileSolve = Callable[[CrossbarParams, np.ndarray, np.ndarray], np.ndarray]


def tiled_read(cfg: ArrayConfig, v_V: np.ndarray, *, solve: TileSolve | None = None) -> np.ndarray:
    """Column currents ``(reads, cols)`` of ``cfg`` for the reads ``v_V`` ``(reads, rows)``.

    Parameters
    ----------
    cfg
        The array config (its tiles, wires, cells and read law).
    v_V
        Word-line voltages, V.
    solve
        One tile's solve, ``solve(params, g_S, v_V) -> currents_A`` (e.g. through ngspice,
        which this layer does not import); default: the exact nodal solve
        (:class:`~xbar.array.CrossbarSolver`).  Each tile is solved on its own.

    Returns
    -------
    numpy.ndarray
        The currents, A, summed over each column's tiles (:func:`tiled_read_notes` also
        returns the tiles' solver fallback notes).
    """
    return tiled_read_notes(cfg, v_V, solve=solve)[0]


def tiled_read_notes(
    cfg: ArrayConfig, v_V: np.ndarray, *, solve: TileSolve | None = None
) -> tuple[np.ndarray, list[str]]:
    """:func:`tiled_read` and the fallback notes of the tiles' nodal solvers (none: ``[]``)."""
    from xbar.array import CrossbarSolver

    v_V = np.atleast_2d(np.asarray(v_V, dtype=float))
    currents = np.zeros((v_V.shape[0], cfg.params.cols))
    notes: list[str] = []
    for k in range(cfg.n_tiles):
        rows, cols = cfg.tile_block(k)
        p, g, v = cfg.tile_params(k), cfg.g_S[rows, cols], v_V[:, rows]
        if solve is None:
            solver = CrossbarSolver(p, g, iv=cfg.iv)
            currents[:, cols] += solver.read(v)
            if solver.fallback is not None:
                notes.append(str(solver.fallback))
        else:
            currents[:, cols] += solve(p, g, v)
    return currents, notes

"""A tiled device crossbar's nodal read: each tile's transfer matrix, calibration and gain.

:func:`refresh_tiles` solves each tile of a store (:mod:`xbar.synapses.tiles`) with its own
wires (:class:`xbar.array.CrossbarSolver`), writes what a read of the tile sees -- its raw
weights (before calibration and gain), read noise variances and rows' conductances -- and,
when asked, fits each tile's per-column calibration (:func:`xbar.synapses.reads.fit_calibration`:
known inputs read against the weights the controller believes it programmed).
:func:`corrected_reads` turns the raw weights into the read weights every later read uses:
the tile's calibration, then each column's digital gain.
"""

from __future__ import annotations

import numpy as np

from xbar.synapses import reads as R
from xbar.synapses.layout import DeviceState
from xbar.synapses.tiles import TileGrid


def refresh_tiles(
    D: DeviceState,
    grid: TileGrid,
    solver_params: list,
    *,
    scale_S: float,
    read_noise: float,
    calibrate: bool,
    read_energy_per_S: float,
) -> tuple[np.ndarray, float]:
    """Solve every tile of ``D`` at its present conductances (and calibrate it); the tiles'
    transfer matrices side by side in threads (:func:`xbar.array.nodal.transfer_matrices`).

    Parameters
    ----------
    D
        The store's state: ``noise_var``, ``ref_var`` and ``row_g_S`` are written, and with
        ``calibrate`` ``cal_gain`` and ``cal_offset``.
    grid
        The store's tiles.
    solver_params
        Each tile's :class:`~xbar.array.params.CrossbarParams`.
    scale_S
        Conductance per raw weight unit.
    read_noise
        The card's relative read noise.
    calibrate
        Fit each tile's column calibration from its known-input reads.
    read_energy_per_S
        ``v_read^2 t_read``: a calibration read's energy per siemens of driven rows, J/S.

    Returns
    -------
    w_raw, e_calibration_J
        ``(rows, n_out)`` raw read weights; the calibration reads' energy (0 without).
    """
    from xbar.array.nodal import CrossbarSolver, transfer_matrices

    rows_all, n_cols = D.w.shape[0], grid.n_cols
    G = D.cells["g_S"].reshape(n_cols, rows_all).T
    w_raw = np.empty(D.w.shape)
    D.row_g_S[...] = 0.0
    energy = 0.0
    solvers = [
        CrossbarSolver(solver_params[k], G[grid.rows_of(k)][:, grid.cols_of(k)])
        for k in range(grid.n_tiles)
    ]
    for k, T in enumerate(transfer_matrices(solvers)):
        rows = grid.rows_of(k)
        wcols = grid.weight_cols_of(k)
        raw, noise_var, ref_var, row_g = R.nodal_read_terms(
            T,
            n_out=wcols.size,
            differential=grid.differential,
            scale_S=scale_S,
            read_noise=read_noise,
        )
        w_raw[rows, wcols] = raw
        D.noise_var[rows, wcols] = noise_var
        D.ref_var[rows, k % grid.n_col_tiles] = ref_var
        D.row_g_S[rows] += row_g
        if calibrate:
            gain = scale_S / D.col_scale_S[wcols]
            expected = D.w_belief[rows][:, wcols] / gain  # the believed raw weights
            patterns = R.calibration_patterns(raw.shape[0])
            a, b = R.fit_calibration(raw, expected, patterns)
            rt = k // grid.n_col_tiles
            D.cal_gain[rt, wcols] = a
            D.cal_offset[rt, wcols] = b
            energy += read_energy_per_S * float((patterns @ row_g).sum())
    return w_raw, energy


def corrected_reads(D: DeviceState, w_raw: np.ndarray, tile_rows: int, scale_S: float) -> None:
    """``D.w_read`` from the raw read weights: each row tile's calibration
    ``(w - offset) / gain``, then each column's digital gain."""
    rt_of_row = np.arange(w_raw.shape[0]) // tile_rows
    gain = scale_S / D.col_scale_S
    D.w_read[...] = (w_raw - D.cal_offset[rt_of_row]) / D.cal_gain[rt_of_row] * gain

"""A device crossbar's whole state (compiled): set up, derived, brought to a time, replayed.

What derives from the cells -- the programmed weights ``w``, the read noise variances, the
rows' conductance sums -- is kept current by every change (:mod:`xbar.synapses.cellstep`);
these kernels set it up (:func:`initialise`), recompute it (:func:`derive_all`,
:func:`derive_rows`, :func:`derive_columns`), bring the stored conductances of relaxing cells
to a time (:func:`sync`), read every conductance at a time (:func:`conductances_at`) and apply
a recorded schedule (:func:`replay_records`).
"""

from __future__ import annotations

import numba
import numpy as np

from xbar.devices import packed as P
from xbar.devices.packed import load_params
from xbar.synapses import cellstep as C
from xbar.synapses.decay import leak_column
from xbar.synapses.layout import load_settings


@numba.njit(cache=True)
def derive_columns(D, cols_mask):
    """Weight columns ``cols_mask``'s weights, true and believed, from the stored
    conductances and the columns' scales (what a change of a column's digital gain changes;
    the noise variances and conductance sums do not depend on it)."""
    S = load_settings(D.settings[0])
    derive_columns_rows(D, S, cols_mask, np.ones(S.rows, dtype=np.bool_))


@numba.njit(cache=True)
def derive_rows(D, rows_mask):
    """Rows ``rows_mask``'s weights (true and believed), and for an ideal read their noise
    variances and conductance sums, from the stored conductances (the loops run down the
    columns, the order the cells are stored in)."""
    S = load_settings(D.settings[0])
    cols = S.cols
    rows = S.rows
    n = S.n_out
    every = np.ones(n, dtype=np.bool_)
    derive_columns_rows(D, S, every, rows_mask)
    if S.nodal:
        return
    cells = D.cells
    sigma2 = C.noise_scale(S)
    differential = S.differential
    for r in range(rows):
        if rows_mask[r]:
            D.row_g_S[r] = 0.0
    for col in range(cols):
        base = col * rows
        for r in range(rows):
            if rows_mask[r]:
                D.row_g_S[r] += cells[base + r].g_S
    for j in range(n):
        for r in range(rows):
            if not rows_mask[r]:
                continue
            g = cells[j * rows + r].g_S
            if differential:
                g2 = cells[(j + n) * rows + r].g_S
                D.noise_var[r, j] = sigma2 * (g * g + g2 * g2)
            else:
                D.noise_var[r, j] = sigma2 * g * g
    if not differential:
        for ct in range(S.n_col_tiles):
            base = (n + ct) * rows
            for r in range(rows):
                if rows_mask[r]:
                    g_ref = cells[base + r].g_S
                    D.ref_var[r, ct] = sigma2 * g_ref * g_ref


@numba.njit(cache=True, inline="always")
def derive_columns_rows(D, S, cols_mask, rows_mask):
    """The weights, true and believed, of columns ``cols_mask`` on rows ``rows_mask``."""
    rows = S.rows
    scale = D.col_scale_S
    cells = D.cells
    B = D.belief
    for j in range(S.n_out):
        if not cols_mask[j]:
            continue
        for r in range(rows):
            if rows_mask[r]:
                g_other = cells[C.other_cell(S, r, j)].g_S
                D.w[r, j] = (cells[j * rows + r].g_S - g_other) / scale[j]
        if not S.belief_is_cells:
            for r in range(rows):
                if rows_mask[r]:
                    g_other = B[C.other_cell(S, r, j)].g_S
                    D.w_belief[r, j] = (B[j * rows + r].g_S - g_other) / scale[j]


@numba.njit(cache=True)
def derive_all(D):
    """:func:`derive_rows` of every row."""
    derive_rows(D, np.ones(D.settings[0].rows, dtype=np.bool_))


@numba.njit(cache=True)
def initialise(D, w0, t_s):
    """Put every weight cell at the conductance of ``w0`` (and the other cells at ``g_min``),
    at equilibrium (:func:`xbar.devices.packed.set_state`); not part of the pulse schedule.
    The model controller's belief is the same target's state under the nominal card."""
    S = load_settings(D.settings[0])
    p0 = load_params(D.params[0])
    pn = load_params(D.nominal[0])
    rows = S.rows
    n = S.n_out
    g_other = S.g_other_S
    for r in range(rows):
        for col in range(S.cols):
            c = col * rows + r
            p = p0 if S.param_stride == 0 else load_params(D.params[c])
            target = g_other + w0[r, col] * D.col_scale_S[col] if col < n else g_other
            x0, x1 = P.set_state(S.model, S.levels, S.positions, p, target)
            cell = D.cells[c]
            cell.x0 = x0
            cell.x1 = x1
            cell.t_anchor_s = t_s
            cell.t_pulse_s = t_s
            cell.g_S = C.present(S, p, x0, x1, cell.stuck, 0.0)
            if not S.belief_is_cells:  # the controller knows the state it wrote (nominal card)
                b = D.belief[c]
                bx0, bx1 = P.set_state(S.model, S.levels, S.positions, pn, target)
                b.x0 = bx0
                b.x1 = bx1
                b.t_anchor_s = t_s
                b.t_pulse_s = t_s
                b.g_S = C.present(S, pn, bx0, bx1, P.STUCK_NONE, 0.0)
    derive_all(D)


@numba.njit(cache=True)
def sync(D, t_s):
    """Bring the stored conductances, true and believed (and what derives from them), up to
    ``t_s``."""
    S = load_settings(D.settings[0])
    p0 = load_params(D.params[0])
    pn = load_params(D.nominal[0])
    nu = S.drift_nu
    rows = S.rows
    changed = np.zeros(rows, dtype=np.bool_)
    hold = C.NO_HOLD
    hold_b = C.NO_HOLD
    for col in range(S.cols):
        if nu <= 0.0 and D.col_t_s[col] >= t_s - 1e-9:
            continue  # every cell of the column was made current at t_s
        D.col_t_s[col] = t_s
        for r in range(rows):
            c = col * rows + r
            cell = D.cells[c]
            if nu <= 0.0 and cell.t_anchor_s >= t_s - 1e-9:
                continue  # changed at t_s (within 1 ns): its stored conductance is current
            p = p0 if S.param_stride == 0 else load_params(D.params[c])
            x0, x1, hold = C.relax(S.model, p, cell.x0, cell.x1, t_s - cell.t_anchor_s, hold)
            g = C.present(S, p, x0, x1, cell.stuck, t_s - cell.t_pulse_s)
            if g != cell.g_S:
                cell.g_S = g
                changed[r] = True
        if not S.belief_is_cells:  # the controller's belief relaxes by the nominal card
            for r in range(rows):
                b = D.belief[col * rows + r]
                if nu <= 0.0 and b.t_anchor_s >= t_s - 1e-9:
                    continue
                _, _, g, hold_b = C.believed(S, pn, b, t_s, hold_b)
                if g != b.g_S:
                    b.g_S = g
                    changed[r] = True
    if changed.any():
        derive_rows(D, changed)


@numba.njit(cache=True)
def conductances_at(D, t_s, out):
    """Every cell's presented conductance at ``t_s`` into ``out`` ``(rows, cols)``, S."""
    S = load_settings(D.settings[0])
    p0 = load_params(D.params[0])
    rows = S.rows
    hold = C.NO_HOLD
    for r in range(out.shape[0]):
        for col in range(S.cols):
            c = col * rows + r
            cell = D.cells[c]
            p = p0 if S.param_stride == 0 else load_params(D.params[c])
            x0, x1, hold = C.relax(S.model, p, cell.x0, cell.x1, t_s - cell.t_anchor_s, hold)
            out[r, col] = C.present(S, p, x0, x1, cell.stuck, t_s - cell.t_pulse_s)


@numba.njit(cache=True)
def replay_records(D, rec):
    """Apply recorded pulse trains and leak intervals (:data:`~xbar.synapses.records.RECORD`),
    in order, to a fresh crossbar."""
    S = load_settings(D.settings[0])
    p0 = load_params(D.params[0])
    mask = np.zeros(S.rows, dtype=np.bool_)
    memo = C.NO_CELL_MEMO
    for k in range(rec.size):
        t = rec[k].time_s
        amp = rec[k].amplitude_V
        width = rec[k].width_s
        r = rec[k].row
        col = rec[k].col
        pol = rec[k].polarity
        if pol == 0:  # an SNO gate leak interval, of one cell or (row -1) a whole column
            if r < 0:
                leak_column(D, col, t, width, amp, mask, True)
            else:
                c = col * S.rows + r
                p = p0 if S.param_stride == 0 else load_params(D.params[c])
                cell = D.cells[c]
                moved, g, _, _, _ = C.leak(
                    S, p, cell, t, t + width, amp, C.NO_HOLD, C.NO_LEAK, C.NO_BASE
                )
                if moved:
                    C.set_conductance(D, r, col, g)
        else:
            memo = C.pulse_cell(D, r, col, t, rec[k].count, pol, amp, width, rec[k].phase, memo)

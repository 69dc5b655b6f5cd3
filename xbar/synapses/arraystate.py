"""A device crossbar's whole state (compiled): set up, derived, brought to a time, replayed.

What derives from the cells -- the programmed weights ``w``, the read noise variances, the
rows' conductance sums -- is kept current by every change (:mod:`xbar.synapses.cellstep`);
these kernels set it up (:func:`initialise`), recompute it (:func:`derive_all`), bring the
stored conductances of relaxing cells to a time (:func:`sync`), read every conductance at a
time (:func:`conductances_at`) and apply a recorded schedule (:func:`replay_records`).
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
def derive_row(D, r):
    """Row ``r``'s weights (true and believed), and for an ideal read its noise variances and
    conductance sum, from the stored conductances."""
    S = load_settings(D.settings[0])
    cols = S.cols
    rows = S.rows
    n = S.n_out
    scale = D.col_scale_S
    sigma2 = C.noise_scale(S)
    differential = S.differential
    cells = D.cells
    for j in range(n):
        g = cells[j * rows + r].g_S
        g_other = cells[C.other_cell(S, r, j)].g_S
        D.w[r, j] = (g - g_other) / scale[j]
    if not S.belief_is_cells:
        B = D.belief
        for j in range(n):
            g = B[j * rows + r].g_S
            D.w_belief[r, j] = (g - B[C.other_cell(S, r, j)].g_S) / scale[j]
    if S.nodal:
        return
    total = 0.0
    for col in range(cols):
        total += cells[col * rows + r].g_S
    D.row_g_S[r] = total
    for j in range(n):
        g = cells[j * rows + r].g_S
        if differential:
            g2 = cells[(j + n) * rows + r].g_S
            D.noise_var[r, j] = sigma2 * (g * g + g2 * g2)
        else:
            D.noise_var[r, j] = sigma2 * g * g
    if not differential:
        for ct in range(S.n_col_tiles):
            g_ref = cells[(n + ct) * rows + r].g_S
            D.ref_var[r, ct] = sigma2 * g_ref * g_ref


@numba.njit(cache=True)
def derive_all(D):
    """:func:`derive_row` of every row."""
    for r in range(D.settings[0].rows):
        derive_row(D, r)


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
                g = C.believed(S, pn, b, t_s, C.NO_HOLD)[2]
                if g != b.g_S:
                    b.g_S = g
                    changed[r] = True
    for r in range(rows):
        if changed[r]:
            derive_row(D, r)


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

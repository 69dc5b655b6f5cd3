"""A decay phase on a device crossbar: the SNO gate's leak regime, or leak pulses (compiled).

A decay phase over ``[t0, t0 + T]`` asks column ``j``'s weights to shrink their distance from
the baseline (the weight of conductance ``g_leak_S``) by ``exp(-lam[j])``.  An SNO card with a
leak regime biases column ``j``'s gate so that its rate is ``lam[j] / T`` -- the bias from the
*nominal* card, through the bias DAC; each cell then leaks at its own rate at that bias.  Other
cards get leak pulses programming ``dw = (w_base - w)(1 - exp(-lam[j]))`` (phase ``decay``).
A leak interval is one record: ``count`` 1, ``polarity`` 0, ``amplitude_V`` the gate bias,
``width_s`` the interval and ``row`` -1 for a whole column.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar.devices import packed as P
from xbar.devices.packed import load_params
from xbar.synapses import cellstep as C
from xbar.synapses.layout import load_settings
from xbar.synapses.programming import program_column
from xbar.synapses.records import PHASE_DECAY


@numba.njit(cache=True)
def dac(value, bits, v_max):
    """``value`` through a ``bits``-bit DAC over ``[0, v_max]`` (``bits`` 0: exact)."""
    if bits <= 0:
        return value
    lsb = v_max / (2.0**bits - 1.0)
    v = np.rint(value / lsb) * lsb
    return 0.0 if v < 0.0 else (v_max if v > v_max else v)


@numba.njit(cache=True, inline="always")
def _leak_cells(D, S, p0, j, t0_s, t_end, bias_V, rows_mask, whole, uniform, clean):
    """The loop of :func:`leak_column` (``uniform``: every cell has the parameters ``p0``;
    ``clean``: no levels, drift or stuck cells)."""
    rows = S.rows
    ideal = not S.nodal
    diff = S.differential
    scale = S.scale_S
    sigma2 = C.noise_scale(S)
    hold = C.NO_HOLD
    keep = C.NO_LEAK
    base = C.leak_target(p0, S.g_leak_S, C.NO_BASE)[1]
    is_cells = S.belief_is_cells
    belief = D.belief
    pn = load_params(D.nominal[0])
    hold_b = C.NO_HOLD
    keep_b = C.NO_LEAK
    base_b = C.NO_BASE
    for r in range(rows):
        if not (whole or rows_mask[r]):
            continue
        c = j * rows + r
        cell = D.cells[c]
        p = p0 if uniform else load_params(D.params[c])
        oc = C.other_cell(S, r, j)
        if not is_cells:  # the controller's belief leaks by the nominal card at the same bias
            b = belief[c]
            moved_b, g_b, hold_b, keep_b, base_b = C.leak(
                S, pn, b, t0_s, t_end, bias_V, hold_b, keep_b, base_b, False, clean
            )
            if moved_b:
                b.g_S = g_b
                D.w_belief[r, j] = (g_b - belief[oc].g_S) / scale
        moved, g_new, hold, keep, base = C.leak(
            S, p, cell, t0_s, t_end, bias_V, hold, keep, base, uniform, clean
        )
        if not moved:
            continue
        g_other = D.cells[oc].g_S
        w, var = C.weight_terms(diff, scale, sigma2, g_new, g_other)
        if ideal:
            D.row_g_S[r] += g_new - cell.g_S
            D.noise_var[r, j] = var
        cell.g_S = g_new
        D.w[r, j] = w


@numba.njit(cache=True)
def leak_column(D, j, t0_s, duration_s, bias_V, rows_mask, whole):
    """The gate leak of weight column ``j``'s cells (on ``rows_mask``, or all when ``whole``)
    over ``[t0, t0 + duration]`` at gate bias ``bias_V``."""
    S = load_settings(D.settings[0])
    p0 = load_params(D.params[0])
    t_end = t0_s + duration_s
    # the common cases compiled apart, so that their loops branch on nothing they share
    clean = (S.levels == 0) & (S.drift_nu <= 0.0) & (not S.any_stuck)
    if S.param_stride == 0:
        if clean:
            _leak_cells(D, S, p0, j, t0_s, t_end, bias_V, rows_mask, whole, True, True)
        else:
            _leak_cells(D, S, p0, j, t0_s, t_end, bias_V, rows_mask, whole, True, False)
    else:
        _leak_cells(D, S, p0, j, t0_s, t_end, bias_V, rows_mask, whole, False, False)


@numba.njit(cache=True)
def decay_cells(D, lam, t0_s, duration_s, rows_mask, whole):
    """The decay phase over ``[t0, t0 + duration]``: weight column ``j``'s distance from the
    baseline shrinks by ``exp(-lam[j])`` (on rows ``rows_mask``, or every row when
    ``whole``), by the SNO leak regime or by leak pulses (see the module notes)."""
    S = load_settings(D.settings[0])
    rows = S.rows
    gate_leak = S.model == P.MODEL_SNO and S.has_leak
    w_base = (S.g_leak_S - S.g_other_S) / S.scale_S
    t_end = t0_s + duration_s
    cnt = D.counters[0]
    w_belief = D.w_belief
    dw = np.zeros(rows)
    changed = False
    for j in range(S.n_out):
        if lam[j] <= 0.0:
            continue
        changed = True
        if gate_leak:
            bias = P.leak_bias(load_params(D.nominal[0]), lam[j] / duration_s)
            bias = dac(bias, S.dac_bits, S.dac_v_max_V)
            leak_column(D, j, t0_s, duration_s, bias, rows_mask, whole)
            if whole:
                D.col_t_s[j] = max(D.col_t_s[j], t_end)
                cnt.pulses_decay += 1
                if S.record:
                    C.record(D.records, cnt, t0_s, bias, duration_s, -1, j, 0, 1, PHASE_DECAY)
            else:
                for r in range(rows):
                    if rows_mask[r]:
                        cnt.pulses_decay += 1
                        if S.record:
                            C.record(
                                D.records, cnt, t0_s, bias, duration_s, r, j, 0, 1, PHASE_DECAY
                            )
        else:
            keep = math.exp(-lam[j])
            for r in range(rows):
                dw[r] = (w_base - w_belief[r, j]) * (1.0 - keep) if (whole or rows_mask[r]) else 0.0
            program_column(D, j, dw, t_end, PHASE_DECAY)
    if changed:
        cnt.updated = True
        cnt.updates += 1

"""A decay phase on a device crossbar: leak-pulse trains, or a commanded exponential (compiled).

A decay phase over ``[t0, t0 + T]`` asks column ``j``'s weights to shrink by ``exp(-lam[j])``
(ASP's Eq. 5, ``tau_leak dw/dt = -alpha w``: the same exponent for every weight of a neuron).

``decay = "pulses"`` (the default, what a chip can do): at ``t0 + T`` the controller applies to
every cell of each physical column of weight column ``j`` one train of pulses toward the
cells' relaxed state, ``w = 0`` (SNO: undoping, the film's air recovery; RRAM, spin:
depression), one train per tile the column crosses (:mod:`xbar.synapses.tiles`).  The count
is the same for every cell of the column in a tile: the pulses a *nominal* cell in their
mean believed state needs for its distance from ``w = 0`` to shrink by
``exp(-lam[j])`` (:func:`xbar.devices.nominal.nominal_count`), the fraction of a pulse carried
to the column's next decay there (``col_carry``); with ``v_half`` the train disturbs the other
columns' cells of its rows and the column's rows outside it, as programming does.  Each cell
answers by its own kinetics: an SNO cell whose slow reservoir holds much dopant (a weight
potentiated many times) loses less of it -- habituation -- so the realised leak is not
``exp(-lam)``; ``benchmarks/decay_fidelity.py`` measures how far it is.

``decay = "commanded"``: the idealisation, each weight made to shrink its distance from the
baseline (the weight of conductance ``g_leak_S``) by exactly ``exp(-lam[j])``: an SNO card with a
gate leak regime biases column ``j``'s gate so that its rate is ``lam[j] / T`` (the bias from
the *nominal* card, through the bias DAC; each cell then leaks at its own rate at that bias);
other cards get pulses counted per cell, ``dw = (w_base - w)(1 - exp(-lam[j]))``.  A gate-leak
interval is one record: ``count`` 1, ``polarity`` 0, ``amplitude_V`` the gate bias, ``width_s``
the interval and ``row`` -1 for a whole column.  Pulses are recorded per cell, phase ``decay``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar.devices import nominal as N
from xbar.devices import packed as P
from xbar.devices.packed import load_params
from xbar.synapses import cellstep as C
from xbar.synapses.layout import load_settings
from xbar.synapses.programming import NO_QN, disturb_line, nominal_factors, program_column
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
    scale = D.col_scale_S[j]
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
def leak_pulse_count(D, col, rt, lam, t_s, rows_mask, whole, bx0, bx1):
    """The leak pulses (count, polarity) physical column ``col`` of row tile ``rt`` takes at
    ``t_s`` for the exponent ``lam`` (module notes): from the mean believed state of its
    cells in the tile, plus its carry (updated); ``(0, 0)`` when they are at ``w = 0``.
    Each cell's believed state at ``t_s`` is left in ``bx0[r], bx1[r]`` for the train."""
    S = load_settings(D.settings[0])
    m = S.model
    rows = S.rows
    pn = load_params(D.nominal[0])
    p0 = load_params(D.params[0])
    own = S.belief_is_cells  # the oracle's belief is the cell, relaxed by its own parameters
    hold = C.NO_HOLD
    s0 = 0.0
    s1 = 0.0
    k = 0
    lo = rt * S.tile_rows
    for r in range(lo, min(rows, lo + S.tile_rows)):
        if not (whole or rows_mask[r]):
            continue
        c = col * rows + r
        b = D.belief[c]
        if not own:
            p = pn
        elif S.param_stride == 0:
            p = p0
        else:
            p = load_params(D.params[c])
        x0, x1, hold = C.relax(m, p, b.x0, b.x1, t_s - b.t_anchor_s, hold)
        bx0[r] = x0
        bx1[r] = x1
        s0 += x0
        s1 += x1
        k += 1
    if k == 0:
        return 0, 0
    x0 = s0 / k
    x1 = s1 / k
    # the distance and the count in one model, the nominal card's, at the mean state; the
    # leak's direction is the card's (toward the relaxed state): a column already there or
    # beyond takes nothing
    g_zero = S.g_other_S
    g_mean = P.conductance(m, S.positions, pn, x0, x1)
    pol = 1 if S.scale_S < 0.0 else -1
    if (g_zero - g_mean) * pol <= 0.0:
        return 0, 0
    dg = (g_zero - g_mean) * min(1.0 - math.exp(-lam), 1.0 - 1e-9)
    amp = S.amplitude_V
    q0, q1, lq0, lq1, _ = nominal_factors(m, pn, pol, amp, S.width_s, NO_QN)
    n_real = N.nominal_count(m, S.positions, pn, x0, x1, pol, amp, q0, q1, lq0, lq1, dg)
    n_real += D.col_carry[rt, col]
    cnt = D.counters[0]
    if not n_real < S.max_pulses:
        cnt.capped += 1
        D.col_carry[rt, col] = 0.0
        return S.max_pulses, pol
    n = int(math.floor(n_real))
    D.col_carry[rt, col] = n_real - n
    return n, pol


@numba.njit(cache=True)
def _train_rows_clean(D, S, p0, pn, col, lo, hi, n, pol, t_s, rows_mask, whole, bx0, bx1):
    """One leak train of ``n`` pulses on physical column ``col``'s rows ``[lo, hi)`` (on
    ``rows_mask``, or all) of a noiseless SNO card of one parameter record with no levels,
    drift or stuck cells: :func:`xbar.synapses.cellstep.pulse_cell` cell by cell, with the
    train's factors computed once for the card and once for the controller's nominal card,
    and the beliefs ``bx0, bx1`` :func:`leak_pulse_count` relaxed (the same numbers)."""
    sno = P.MODEL_SNO
    amp = S.amplitude_V
    width = S.width_s
    rows = S.rows
    n_out = S.n_out
    diff = S.differential
    nodal = S.nodal
    sigma2 = C.noise_scale(S)
    scale = D.col_scale_S
    cells = D.cells
    belief = D.belief
    q0, q1, _ = C.pulse_factors(sno, p0, pol, amp, width, C.NO_Q)
    F = P.sno_train_factors(p0, n, pol, q0, q1)
    model_belief = not S.belief_is_cells
    qn0, qn1, _ = C.pulse_factors(sno, pn, pol, amp, width, C.NO_Q)
    Fn = P.sno_train_factors(pn, n, pol, qn0, qn1)
    j = col if col < n_out else col - n_out  # the weight column (G+ or G- side)
    cnt = D.counters[0]
    hold = C.NO_HOLD
    for r in range(lo, hi):
        if not (whole or rows_mask[r]):
            continue
        c = col * rows + r
        cell = cells[c]
        x0, x1, hold = C.relax(sno, p0, cell.x0, cell.x1, t_s - cell.t_anchor_s, hold)
        y0, y1, e = P.sno_train_apply(p0, x0, x1, amp, width, F)
        C.anchor(cell, y0, y1, t_s, n)
        g = P.conductance(sno, 0, p0, y0, y1)
        if not nodal:
            D.row_g_S[r] += g - cell.g_S
        cell.g_S = g
        if diff:
            w, var = C.weight_terms(
                diff, scale[j], sigma2, cells[j * rows + r].g_S, cells[(j + n_out) * rows + r].g_S
            )
        else:
            w, var = C.weight_terms(diff, scale[j], sigma2, g, cells[C.other_cell(S, r, j)].g_S)
        D.w[r, j] = w
        if not nodal:
            D.noise_var[r, j] = var
        if model_belief:
            b = belief[c]
            by0, by1, _ = P.sno_train_apply(pn, bx0[r], bx1[r], amp, 0.0, Fn)
            C.anchor(b, by0, by1, t_s, n)
            g_b = P.conductance(sno, 0, pn, by0, by1)
            b.g_S = g_b
            if diff:
                D.w_belief[r, j] = (
                    belief[j * rows + r].g_S - belief[(j + n_out) * rows + r].g_S
                ) / scale[j]
            else:
                D.w_belief[r, j] = (g_b - belief[C.other_cell(S, r, j)].g_S) / scale[j]
        C.count_pulses(cnt, PHASE_DECAY, n, e)
        if S.record:
            C.record(D.records, cnt, t_s, amp, width, r, col, pol, n, PHASE_DECAY)


@numba.njit(cache=True)
def leak_pulses(D, j, lam, t_s, rows_mask, whole):
    """Weight column ``j``'s decay by leak pulses at ``t_s`` (module notes): each of its
    physical columns one train in each row tile, of one count for all its cells there on
    ``rows_mask`` (or all); returns whether any pulse was applied."""
    S = load_settings(D.settings[0])
    rows = S.rows
    amp = S.amplitude_V
    width = S.width_s
    n_phys = 2 if S.differential else 1
    pulsed = False
    tr = S.tile_rows
    # a noiseless SNO card of one record, no levels, drift or faults: one train's factors per
    # column (the same numbers as cell by cell)
    clean = (
        S.model == P.MODEL_SNO
        and S.cycle_noise == 0.0
        and S.param_stride == 0
        and S.levels == 0
        and S.drift_nu <= 0.0
        and not S.any_stuck
    )
    p0 = load_params(D.params[0])
    pn = load_params(D.nominal[0])
    bx0 = np.empty(rows)
    bx1 = np.empty(rows)
    for side in range(n_phys):
        col = j + side * S.n_out
        memo = C.NO_CELL_MEMO
        ups = np.zeros(rows, dtype=np.int64)
        downs = np.zeros(rows, dtype=np.int64)
        trained = False
        every_tile = True  # every cell of the column made current at t_s
        for rt in range(S.n_row_tiles):
            n, pol = leak_pulse_count(D, col, rt, lam, t_s, rows_mask, whole, bx0, bx1)
            if n <= 0:
                every_tile = False
                continue
            trained = True
            lo = rt * tr
            hi = min(rows, (rt + 1) * tr)
            if clean:
                _train_rows_clean(
                    D, S, p0, pn, col, lo, hi, n, pol, t_s, rows_mask, whole, bx0, bx1
                )
            else:
                for r in range(lo, hi):
                    if whole or rows_mask[r]:
                        memo = C.pulse_cell(D, r, col, t_s, n, pol, amp, width, PHASE_DECAY, memo)
            if S.v_half:
                for r in range(lo, hi):
                    if whole or rows_mask[r]:
                        if pol > 0:
                            ups[r] = n
                        else:
                            downs[r] = n
        if not trained:
            continue
        pulsed = True
        if S.v_half:  # the trained rows' other cells, and the column's other rows, see V/2
            disturb_line(D, ups, downs, t_s, col, True)
        if whole and every_tile:
            D.col_t_s[col] = max(D.col_t_s[col], t_s)
    return pulsed


@numba.njit(cache=True)
def decay_cells(D, lam, t0_s, duration_s, rows_mask, whole):
    """The decay phase over ``[t0, t0 + duration]`` of exponents ``lam`` (per weight column;
    on rows ``rows_mask``, or every row when ``whole``): leak-pulse trains, or the commanded
    exponential (see the module notes)."""
    S = load_settings(D.settings[0])
    rows = S.rows
    gate_leak = S.model == P.MODEL_SNO and S.has_leak and not S.pulse_decay
    t_end = t0_s + duration_s
    cnt = D.counters[0]
    w_belief = D.w_belief
    dw = np.zeros(rows)
    changed = False
    for j in range(S.n_out):
        if lam[j] <= 0.0:
            continue
        if S.pulse_decay:
            changed |= leak_pulses(D, j, lam[j], t_end, rows_mask, whole)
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
            w_base = (S.g_leak_S - S.g_other_S) / D.col_scale_S[j]
            for r in range(rows):
                dw[r] = (w_base - w_belief[r, j]) * (1.0 - keep) if (whole or rows_mask[r]) else 0.0
            program_column(D, j, dw, t_end, PHASE_DECAY)
    if changed:
        cnt.updated = True
        cnt.updates += 1

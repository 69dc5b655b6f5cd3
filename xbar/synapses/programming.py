r"""Pulse programming of a device crossbar: weight change -> pulses -> device update (compiled).

The rule asks for ``dw``; the target is ``clip(w + dw, 0, w_max)`` and the conductance change
``dG = (w* - w) scale_S`` (:mod:`xbar.synapses.layout` for the mapping).

The *controller* decides from what it knows (:mod:`xbar.synapses.layout`): the model controller
from its believed state of each cell (the nominal card through every pulse it applied), the
oracle from the cell's true state. *Open loop*: the count of pulses is what the nominal card's
response needs from the (believed) state for ``dG``
(:func:`xbar.devices.nominal.nominal_count`), rounded stochastically (floor plus a Bernoulli
remainder, so the expected change is the one asked for and small changes are not lost), at most
``max_pulses``. *Verify*: read (with the card's read noise and, for the model controller, the
ADC) - program - read again, at most ``verify_iterations`` corrections, until the read weight
is within ``verify_tol``; correction pulses are recorded as phase ``verify``. The cell's own
(spread) parameters, cycle-to-cycle noise, levels and stuck faults decide what the pulses do.

**Write disturb** (``v_half``): while pulses program cells of one column (or row), the other
cells of the programmed rows (columns) and the unprogrammed cells of that column (row) see half
the amplitude for the same slots, and change by the card's own voltage response.

Every cell moves through the steps of :mod:`xbar.synapses.cellstep`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar import xoshiro as X
from xbar.devices import nominal as N
from xbar.devices import packed as P
from xbar.devices.packed import load_params
from xbar.synapses import cellstep as C
from xbar.synapses.layout import load_settings
from xbar.synapses.reads import adc
from xbar.synapses.records import PHASE_DECAY, PHASE_DISTURB, PHASE_RECOVERY, PHASE_VERIFY

NO_QN = (np.nan,) * 10


@numba.njit(cache=True, inline="always")
def _clip(x, w_max):
    return 0.0 if x < 0.0 else (w_max if x > w_max else x)


@numba.njit(cache=True, inline="always")
def weight_cap(S, scale_j):
    """The largest weight a column of conductance-per-weight ``scale_j`` can be programmed to:
    ``w_max``, or less where the column's digital gain is below 1 (the cells' window then
    spans less than ``w_max`` of effective weight)."""
    gain = S.scale_S / scale_j
    return S.w_max * gain if gain < 1.0 else S.w_max


@numba.njit(cache=True, inline="always")
def round_count(S, cnt, n_real, u):
    """A real pulse count as an integer: floor plus a Bernoulli remainder with the uniform
    draw ``u``, or (``u < 0``) the nearest count, at least 1; at most ``max_pulses`` (a cut
    count is counted in ``cnt.capped``)."""
    cap = S.max_pulses
    if not n_real < cap:
        cnt.capped += 1
        return cap
    if u >= 0.0:
        n = int(math.floor(n_real))
        if u < n_real - n:
            n += 1
        return n
    return max(1, int(np.rint(n_real)))


@numba.njit(cache=True, inline="always")
def _log(q):
    return math.log(q) if q > 0.0 else -np.inf


@numba.njit(cache=True, inline="always")
def nominal_factors(m, pn, polarity, amplitude_V, width_s, qn):
    """Pulse factors of the nominal card for ``polarity`` and their logarithms, and the memo
    (which holds both polarities')."""
    if not (amplitude_V == qn[0] and width_s == qn[1]):
        u0, u1 = P.pulse_factors(m, pn, 1, amplitude_V, width_s)
        d0, d1 = P.pulse_factors(m, pn, -1, amplitude_V, width_s)
        qn = (amplitude_V, width_s, u0, u1, _log(u0), _log(u1), d0, d1, _log(d0), _log(d1))
    k = 2 if polarity > 0 else 6
    return qn[k], qn[k + 1], qn[k + 2], qn[k + 3], qn


@numba.njit(cache=True, inline="always")
def count_for(S, cnt, pn, x0, x1, dg, amplitude_V, width_s, u, qn):
    """Pulses (and polarity) the nominal card ``pn`` says a cell in state ``(x0, x1)`` needs
    for ``dg`` (:func:`xbar.devices.nominal.nominal_count`), rounded by :func:`round_count`;
    the memo."""
    if dg == 0.0:
        return 0, 0, qn
    pol = 1 if dg > 0.0 else -1
    m = S.model
    q0, q1, lq0, lq1, qn = nominal_factors(m, pn, pol, amplitude_V, width_s, qn)
    n_real = N.nominal_count(m, S.positions, pn, x0, x1, pol, amplitude_V, q0, q1, lq0, lq1, dg)
    return round_count(S, cnt, n_real, u), pol, qn


@numba.njit(cache=True, inline="always")
def _read_back(S, D, b, r, j, w_read, g_b_other, t_s):
    """The model controller takes a verify read (weight ``w_read``) as its belief: the
    believed state moves to present the read conductance
    (:func:`xbar.devices.nominal.state_reading`), unless it already reads so."""
    pn = load_params(D.nominal[0])
    x0, x1, g_b, _ = C.believed(S, pn, b, t_s, C.NO_HOLD)
    scale = D.col_scale_S[j]
    if w_read == (g_b - g_b_other) / scale:
        return
    g = w_read * scale + g_b_other
    y0, y1 = N.state_reading(S.model, S.positions, pn, x0, x1, g)
    b.x0 = y0
    b.x1 = y1
    b.t_anchor_s = t_s
    C.set_believed_conductance(D, r, j, C.present(S, pn, y0, y1, P.STUCK_NONE, t_s - b.t_pulse_s))


@numba.njit(cache=True)
def _verify_weight(D, r, j, dw, t_s, phase):
    """Program weight ``(r, j)`` by ``dw`` at ``t_s`` by read - program - verify: the first
    train, then at most ``verify_iterations`` corrections; returns the pulses applied of each
    polarity ``(n_up, n_down)`` (for the write-disturb bookkeeping).  The model controller
    reads through the card's read noise and the ADC, counts pulses at its believed state and
    takes the last read as its belief; the oracle reads without the ADC and counts at the
    true state."""
    S = load_settings(D.settings[0])
    p0 = load_params(D.params[0])
    c = j * S.rows + r
    cell = D.cells[c]
    b = D.belief[c]
    p = p0 if S.param_stride == 0 else load_params(D.params[c])
    scale = D.col_scale_S[j]
    gain = S.scale_S / scale
    oc = C.other_cell(S, r, j)
    g_other = D.cells[oc].g_S
    g_b_other = D.belief[oc].g_S
    is_cells = S.belief_is_cells
    adc_bits = 0 if is_cells else S.adc_bits
    hold = C.NO_HOLD
    memo = C.NO_CELL_MEMO
    qn = NO_QN
    pn = load_params(D.nominal[0])
    x0, x1, hold = C.relax(S.model, p, cell.x0, cell.x1, t_s - cell.t_anchor_s, hold)
    if is_cells:
        w_now = (C.present(S, p, x0, x1, cell.stuck, t_s - cell.t_pulse_s) - g_other) / scale
    else:
        w_now = (C.believed(S, pn, b, t_s, C.NO_HOLD)[2] - g_b_other) / scale
    w_tgt = _clip(w_now + dw, weight_cap(S, scale))
    tol = S.verify_tol
    sigma = S.read_noise
    amp = S.amplitude_V
    width = S.width_s
    cnt = D.counters[0]
    n_up = 0
    n_down = 0
    corrections = S.verify_iterations
    w_read = 0.0
    for it in range(corrections + 2):
        x0, x1, hold = C.relax(S.model, p, cell.x0, cell.x1, t_s - cell.t_anchor_s, hold)
        g_read = C.present(S, p, x0, x1, cell.stuck, t_s - cell.t_pulse_s)
        if sigma > 0.0:
            g_read = max(g_read * (1.0 + sigma * X.normal(D.rng_read)), 0.0)
        cnt.e_read_J += S.v_read_V**2 * g_read * S.read_width_s
        w_read = (g_read - g_other) / scale
        if adc_bits > 0:  # the ADC digitises the raw output; the digital gain follows it
            w_read = adc(w_read / gain, adc_bits, S.adc_full_scale) * gain
        err = w_tgt - w_read
        if abs(err) <= tol:
            if not is_cells:
                _read_back(S, D, b, r, j, w_read, g_b_other, t_s)
            return n_up, n_down
        if it == corrections + 1:
            break
        if not is_cells:
            x0, x1, _, _ = C.believed(S, pn, b, t_s, C.NO_HOLD)
        n, pol, qn = count_for(S, cnt, pn, x0, x1, err * scale, amp, width, -1.0, qn)
        if n == 0:
            break
        ph = phase if it == 0 else PHASE_VERIFY
        memo = C.pulse_cell(D, r, j, t_s, n, pol, amp, width, ph, memo)
        if pol > 0:
            n_up += n
        else:
            n_down += n
    cnt.verify_failed += 1
    if not is_cells:
        _read_back(S, D, b, r, j, w_read, g_b_other, t_s)
    return n_up, n_down


@numba.njit(cache=True, inline="always")
def _open_loop_cells(D, S, p0, line, along_column, dw, t_s, phase, ups, downs, uniform):
    """The loop of :func:`_open_loop_line` (``uniform``: every cell has the parameters
    ``p0``)."""
    rows = S.rows
    col_scale = D.col_scale_S
    amp = S.amplitude_V
    width = S.width_s
    ideal = not S.nodal
    diff = S.differential
    sigma2 = C.noise_scale(S)
    cnt = D.counters[0]
    pn = load_params(D.nominal[0])
    per_train = not along_column or S.v_half or S.verify
    is_cells = S.belief_is_cells
    belief = D.belief
    w_belief = D.w_belief
    hold = C.NO_HOLD
    hold_b = C.NO_HOLD
    qmemo = C.pulse_factors(S.model, p0, 1, amp, width, C.NO_Q)[2]
    qn = NO_QN
    n_pulses = 0
    energy = 0.0
    for k in range(dw.size):
        d = dw[k]
        if d == 0.0:
            continue
        r, j = (k, line) if along_column else (line, k)
        c = j * rows + r
        cell = D.cells[c]
        b = belief[c]
        p = p0 if uniform else load_params(D.params[c])
        x0, x1, hold = C.relax(S.model, p, cell.x0, cell.x1, t_s - cell.t_anchor_s, hold, uniform)
        stuck = cell.stuck
        oc = C.other_cell(S, r, j)
        g_other = D.cells[oc].g_S
        scale = col_scale[j]
        if is_cells:  # decide at the cell's own state
            bx0 = x0
            bx1 = x1
            g_b = C.present(S, p, x0, x1, stuck, t_s - cell.t_pulse_s)
            g_b_other = g_other
        else:  # decide at the believed state
            bx0, bx1, g_b, hold_b = C.believed(S, pn, b, t_s, hold_b)
            g_b_other = belief[oc].g_S
        w_now = (g_b - g_b_other) / scale
        w_tgt = _clip(w_now + d, weight_cap(S, scale))
        u = X.uniform(D.rng_round)
        n, pol, qn = count_for(S, cnt, pn, bx0, bx1, (w_tgt - w_now) * scale, amp, width, u, qn)
        if n <= 0:
            continue
        if not is_cells:
            q0, q1, _, _, qn = nominal_factors(S.model, pn, pol, amp, width, qn)
            g_b = C.believe(S, pn, b, bx0, bx1, n, pol, amp, q0, q1, t_s)
            w_belief[r, j] = (g_b - g_b_other) / scale
        y0, y1, e, exact, qmemo = C.train(S, p, x0, x1, stuck, n, pol, amp, width, qmemo, uniform)
        if not exact:
            y0, y1, e = C.noisy_train(
                S, p, x0, x1, n, pol, amp, width, qmemo, D.rng_cycle, D.rng_switch
            )
        C.anchor(cell, y0, y1, t_s, n)
        g_new = C.present(S, p, y0, y1, stuck, 0.0)
        w, var = C.weight_terms(diff, scale, sigma2, g_new, g_other)
        if ideal:
            D.row_g_S[r] += g_new - cell.g_S
            D.noise_var[r, j] = var
        cell.g_S = g_new
        D.w[r, j] = w
        if pol > 0:
            ups[k] = n
        else:
            downs[k] = n
        if per_train:
            C.count_pulses(cnt, phase, n, e)
        else:
            n_pulses += n
            energy += e
        if S.record:
            C.record(D.records, cnt, t_s, amp, width, r, j, pol, n, phase)
    if not per_train:
        C.count_pulses(cnt, phase, n_pulses, energy)


@numba.njit(cache=True)
def _open_loop_line(D, line, along_column, dw, t_s, phase, ups, downs):
    """Program a line open loop: weight column ``line`` by ``dw`` ``(rows,)`` when
    ``along_column``, else input row ``line`` by ``dw`` ``(n_out,)`` (zeros are skipped).  Each
    weight's pulses go to ``ups``/``downs`` by polarity (for the write disturb).  A column
    without write disturb counts its pulses and energy once, at its end; otherwise each train
    is counted as it is applied."""
    S = load_settings(D.settings[0])
    p0 = load_params(D.params[0])
    if S.param_stride == 0:
        _open_loop_cells(D, S, p0, line, along_column, dw, t_s, phase, ups, downs, True)
    else:
        _open_loop_cells(D, S, p0, line, along_column, dw, t_s, phase, ups, downs, False)


@numba.njit(cache=True)
def disturb_line(D, ups, downs, t_s, line, along_column):
    """V/2 disturb of programming ``line`` (a physical column, or an input row) with ``ups``
    and ``downs`` pulses per programmed position (rows of the column, or weight columns of
    the row): the pulse slots of each polarity run in parallel along the line within each
    tile, so a half-selected cell takes, at half the amplitude, every slot of its line in
    its tile it is not programmed in.  Cells of other tiles share no wire with the line and
    see nothing."""
    S = load_settings(D.settings[0])
    cols = S.cols
    rows = S.rows
    n = S.n_out
    tr = S.tile_rows
    amp = 0.5 * S.amplitude_V
    width = S.width_s
    memo = C.NO_CELL_MEMO
    ph = PHASE_DISTURB
    if along_column:
        j = line
        ct = C.col_tile(S, j)
        for rt in range(S.n_row_tiles):  # the column's own cells, outside their slots
            lo = rt * tr
            hi = min(rows, lo + tr)
            n_up = 0
            n_down = 0
            for r in range(lo, hi):
                n_up = max(n_up, ups[r])
                n_down = max(n_down, downs[r])
            if n_up == 0 and n_down == 0:
                continue
            for r in range(lo, hi):
                memo = C.pulse_cell(D, r, j, t_s, n_up - ups[r], 1, amp, width, ph, memo)
                memo = C.pulse_cell(D, r, j, t_s, n_down - downs[r], -1, amp, width, ph, memo)
        for r in range(rows):  # the programmed rows' other cells in the tile, in their slots
            if ups[r] == 0 and downs[r] == 0:
                continue
            for col in range(cols):
                if col != j and C.col_tile(S, col) == ct:
                    memo = C.pulse_cell(D, r, col, t_s, ups[r], 1, amp, width, ph, memo)
                    memo = C.pulse_cell(D, r, col, t_s, downs[r], -1, amp, width, ph, memo)
    else:
        r = line
        lo = (r // tr) * tr
        hi = min(rows, lo + tr)
        for ct in range(S.n_col_tiles):  # the row's own cells in each tile, outside their slots
            jlo, jhi = C.tile_cols_span(S, ct)
            n_up = 0
            n_down = 0
            for k in range(jlo, jhi):
                n_up = max(n_up, ups[k])
                n_down = max(n_down, downs[k])
            if n_up == 0 and n_down == 0:
                continue
            for col in range(cols):
                if C.col_tile(S, col) != ct:
                    continue
                up = n_up - (ups[col] if col < n else 0)
                down = n_down - (downs[col] if col < n else 0)
                memo = C.pulse_cell(D, r, col, t_s, up, 1, amp, width, ph, memo)
                memo = C.pulse_cell(D, r, col, t_s, down, -1, amp, width, ph, memo)
        for j in range(n):  # the programmed columns' cells in the other rows of the tile
            if ups[j] == 0 and downs[j] == 0:
                continue
            for other in range(lo, hi):
                if other != r:
                    memo = C.pulse_cell(D, other, j, t_s, ups[j], 1, amp, width, ph, memo)
                    memo = C.pulse_cell(D, other, j, t_s, downs[j], -1, amp, width, ph, memo)


@numba.njit(cache=True)
def _program_line(D, line, along_column, dw, t_s, phase):
    """Program weight column ``line`` by ``dw`` ``(rows,)`` when ``along_column``, else input
    row ``line`` by ``dw`` ``(n_out,)``: open loop or verified, then the line's write
    disturb."""
    S = load_settings(D.settings[0])
    n = dw.size
    ups = np.zeros(n, dtype=np.int64)
    downs = np.zeros(n, dtype=np.int64)
    if (not S.verify) | (phase == PHASE_DECAY):
        _open_loop_line(D, line, along_column, dw, t_s, phase, ups, downs)
    else:
        for k in range(n):
            if dw[k] != 0.0:
                r, j = (k, line) if along_column else (line, k)
                ups[k], downs[k] = _verify_weight(D, r, j, dw[k], t_s, phase)
    if S.v_half:
        disturb_line(D, ups, downs, t_s, line, along_column)
    cnt = D.counters[0]
    cnt.updated = True
    cnt.updates += 1


@numba.njit(cache=True)
def program_column(D, j, dw, t_s, phase):
    """Program weight column ``j`` by ``dw`` (``(rows,)``; zeros are skipped) at ``t_s``."""
    _program_line(D, j, True, dw, t_s, phase)


@numba.njit(cache=True)
def program_row(D, r, dw, t_s, phase):
    """Program input row ``r`` by ``dw`` (``(n_out,)``; zeros are skipped, and a row of zeros
    is no update) at ``t_s``."""
    for j in range(dw.size):
        if dw[j] != 0.0:
            _program_line(D, r, False, dw, t_s, phase)
            return


@numba.njit(cache=True)
def scale_columns(D, factors, t_s):
    """Scale each weight column ``j`` by ``factors[j]`` (of the weights the controller
    believes; programmed as a recovery update; a factor of exactly 1 is skipped)."""
    S = load_settings(D.settings[0])
    rows = S.rows
    w_belief = D.w_belief
    dw = np.empty(rows)
    for j in range(S.n_out):
        f = factors[j] - 1.0
        if f == 0.0:
            continue
        for r in range(rows):
            dw[r] = w_belief[r, j] * f
        program_column(D, j, dw, t_s, PHASE_RECOVERY)

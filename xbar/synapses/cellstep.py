"""The per-cell steps of a device crossbar, written once for every kernel that moves cells.

Programming (a column, a row, a verify loop, the write disturb), the decay phase, a sync to a
time, a replay and a read of the conductances all move cells through these inlined steps:

* :func:`relax` -- a cell's state after a hold interval (the card's hold regime);
* :func:`present` -- the conductance a state presents (levels, drift, faults);
* :func:`train` -- the state after ``count`` pulses, and their energy;
* :func:`leak` -- the state after an SNO gate-leak interval;
* :func:`weight_terms` -- a weight and its read noise variance from its cells' conductances;
* :func:`believed`, :func:`believe` -- the controller's model of a cell (the nominal card
  through the pulses it applied), read and advanced.

They take scalars and records (the settings ``S``, a cell's parameters ``p``, a cell) and
return scalars: a compiled call that passes arrays costs a reference-count update per array,
which in a loop over every cell of an array would cost more than the physics.  The kernels
that loop over cells write the arrays themselves (the cell's conductance, its row's weight,
noise variance and conductance sum).

The exponentials many cells share are kept in small *memos* (tuples the caller carries
through its loop and passes back in): ``hold`` ``(k0, k1, dt, f0, f1)``, ``qmemo`` (a pulse's
per-pulse factors at a cell's parameters), ``leak`` (a leak interval's keep factor), and
:func:`pulse_cell`'s four of a cell and its belief.  A memo starts as :data:`NO_HOLD`,
:data:`NO_Q`, :data:`NO_LEAK` or :data:`NO_CELL_MEMO`; it changes no number, only how
often the same exponential is computed.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar import xoshiro as X
from xbar.devices import nominal as N
from xbar.devices import packed as P
from xbar.devices.packed import load_params
from xbar.synapses.layout import load_settings
from xbar.synapses.records import PHASE_DECAY, PHASE_RECOVERY, PHASE_VERIFY

NAN = np.nan
NO_HOLD = (NAN, NAN, NAN, NAN, NAN)
NO_Q = (NAN,) * 12
NO_LEAK = (NAN, NAN, NAN, NAN, NAN, NAN)
NO_BASE = (NAN, NAN, NAN, NAN)
#: The memos of :func:`pulse_cell`: the cell's hold and pulse factors, and its belief's.
NO_CELL_MEMO = (NO_HOLD, NO_Q, NO_HOLD, NO_Q)


@numba.njit(cache=True, inline="always")
def relax(m, p, x0, x1, dt, hold, fixed=False):
    """State ``(x0, x1)`` after a hold of ``dt`` seconds (none if ``dt <= 0``), and the memo
    (``fixed``: every cell of the caller's loop has the parameters ``p``)."""
    if dt > 0.0:
        k0, k1 = P.hold_rates(m, p)
        if not ((fixed or (k0 == hold[0] and k1 == hold[1])) and dt == hold[2]):
            hold = (k0, k1, dt, math.exp(-k0 * dt), math.exp(-k1 * dt))
        x0, x1 = P.relax(m, p, x0, x1, hold[3], hold[4])
    return x0, x1, hold


@numba.njit(cache=True, inline="always")
def present(S, p, x0, x1, stuck, t_since_pulse_s):
    """The conductance state ``(x0, x1)`` presents ``t_since_pulse_s`` after the cell's last
    pulse (its levels, drift and fault), S.  ``S`` is the settings record."""
    return P.present(
        S.model,
        S.levels,
        S.positions,
        p,
        x0,
        x1,
        stuck,
        t_since_pulse_s,
        S.drift_nu,
        S.drift_t0_s,
    )


@numba.njit(cache=True, inline="always")
def pulse_factors(m, p, polarity, amplitude_V, width_s, qmemo, fixed=False):
    """:func:`xbar.devices.packed.pulse_factors` of a cell for ``polarity``, and the memo,
    which holds both polarities' (keyed on the six parameters the model's factors read, the
    amplitude and the width; ``fixed``: they are those of the memo, which
    :func:`pulse_factors` filled before the caller's loop)."""
    if not fixed:
        if m == P.MODEL_SNO:
            a, b = p.sno_up_k_fast_per_s, p.sno_up_k_slow_per_s
            c, d = p.sno_down_k_fast_per_s, p.sno_down_k_slow_per_s
            e, f = p.sno_v_ref_V, p.sno_v_slope_V
        elif m == P.MODEL_RRAM:
            a, b, c, d, e, f = p.rram_v_ref_V, p.rram_v_slope_V, p.rram_width_ref_s, 0.0, 0.0, 0.0
        else:
            a, b, c, d, e, f = p.spin_tau0_s, p.spin_delta, p.spin_v_c_V, 0.0, 0.0, 0.0
        if not (
            a == qmemo[0]
            and b == qmemo[1]
            and c == qmemo[2]
            and d == qmemo[3]
            and e == qmemo[4]
            and f == qmemo[5]
            and amplitude_V == qmemo[6]
            and width_s == qmemo[7]
        ):
            u0, u1 = P.pulse_factors(m, p, 1, amplitude_V, width_s)
            d0, d1 = P.pulse_factors(m, p, -1, amplitude_V, width_s)
            qmemo = (a, b, c, d, e, f, amplitude_V, width_s, u0, u1, d0, d1)
    if polarity > 0:
        return qmemo[8], qmemo[9], qmemo
    return qmemo[10], qmemo[11], qmemo


@numba.njit(cache=True, inline="always")
def train(S, p, x0, x1, stuck, count, polarity, amplitude_V, width_s, qmemo, fixed=False):
    """State after ``count`` pulses and their energy ``sum V^2 G width`` at the conductance
    before each, J, where it needs no random draw (a stuck cell; a noiseless SNO cell, in
    closed form): ``(x0, x1, energy, True, qmemo)``; otherwise ``(x0, x1, 0, False, qmemo)``
    and the caller steps the cell by :func:`noisy_train`.  ``fixed`` as
    :func:`pulse_factors`."""
    m = S.model
    q0, q1, qmemo = pulse_factors(m, p, polarity, amplitude_V, width_s, qmemo, fixed)
    if stuck != P.STUCK_NONE:
        g_lo, g_hi = P.window(m, p)
        g = g_hi if stuck == P.STUCK_ON else g_lo
        return x0, x1, count * amplitude_V * amplitude_V * g * width_s, True, qmemo
    if S.cycle_noise == 0.0 and m == P.MODEL_SNO:
        x0, x1, e = P.sno_train(p, x0, x1, count, polarity, amplitude_V, width_s, q0, q1)
        return x0, x1, e, True, qmemo
    return x0, x1, 0.0, False, qmemo


@numba.njit(cache=True)
def noisy_train(S, p, x0, x1, count, polarity, amplitude_V, width_s, qmemo, rng_cycle, rng_sw):
    """:func:`train` pulse by pulse: cycle-to-cycle noise (``rng_cycle``) and stochastic
    switching (``rng_sw``) drawn per pulse; ``qmemo`` holds the cell's pulse factors."""
    m = S.model
    q0, q1, _ = pulse_factors(m, p, polarity, amplitude_V, width_s, qmemo, True)
    sigma = S.cycle_noise
    spin = m == P.MODEL_SPIN
    energy = 0.0
    for _ in range(count):
        energy += amplitude_V * amplitude_V * P.conductance(m, S.positions, p, x0, x1) * width_s
        noise = 1.0 + sigma * X.normal(rng_cycle) if sigma > 0.0 else 1.0
        u = X.uniform(rng_sw) if spin else 0.0
        x0, x1 = P.pulse(
            m, S.levels, S.positions, S.abrupt, p, x0, x1, polarity, amplitude_V, q0, q1, noise, u
        )
    return x0, x1, energy


@numba.njit(cache=True, inline="always")
def anchor(cell, x0, x1, t_s, count):
    """The cell took ``count`` pulses at ``t_s`` and is now in state ``(x0, x1)``."""
    cell.x0 = x0
    cell.x1 = x1
    cell.t_anchor_s = t_s
    cell.t_pulse_s = t_s
    cell.pulses += count


@numba.njit(cache=True, inline="always")
def leak_keep(p, bias_V, duration_s, leak, fixed=False):
    """``exp(-rate duration)`` of an SNO cell's leak at gate bias ``bias_V``, and the memo
    (``fixed``: the caller's loop has one cell parameter record and one bias)."""
    same = fixed or (
        p.sno_k_leak_per_s == leak[0]
        and p.sno_v_ref_V == leak[1]
        and p.sno_v_slope_V == leak[2]
        and bias_V == leak[3]
    )
    if not (same and duration_s == leak[4]):
        keep = math.exp(-P.leak_rate(p, bias_V) * duration_s)
        leak = (p.sno_k_leak_per_s, p.sno_v_ref_V, p.sno_v_slope_V, bias_V, duration_s, keep)
    return leak[5], leak


@numba.njit(cache=True, inline="always")
def leak_target(p, g_base_S, base, fixed=False):
    """:func:`xbar.devices.packed.leak_target` of a cell, and the memo (keyed on the cell's
    window; ``g_base_S`` is the store's one baseline; ``fixed``: the memo holds the target of
    the one parameter record of the caller's loop, from a first call without ``fixed``)."""
    if fixed:
        return base[3], base
    if not (p.sno_g0_S == base[0] and p.sno_amp_fast == base[1] and p.sno_amp_slow == base[2]):
        base = (p.sno_g0_S, p.sno_amp_fast, p.sno_amp_slow, P.leak_target(p, g_base_S))
    return base[3], base


@numba.njit(cache=True, inline="always")
def leak(S, p, cell, t0_s, t_end_s, bias_V, hold, leak, base, fixed=False, clean=False):
    """The SNO gate leak of ``cell`` over ``[t0, t_end]`` at gate bias ``bias_V`` (from its
    anchor, if that is later than ``t0``): the cell re-anchored at ``t_end``; returns whether
    it moved, the conductance it then presents, and the memos (``fixed`` as the memos';
    ``clean``: the card has no levels, drift or stuck cells, so a cell presents its
    conductance)."""
    t_from = max(t0_s, cell.t_anchor_s)
    if t_end_s <= t_from:
        return False, 0.0, hold, leak, base
    sno = P.MODEL_SNO  # a gate leak is SNO physics: every model branch below folds
    x0, x1, hold = relax(sno, p, cell.x0, cell.x1, t_from - cell.t_anchor_s, hold, fixed)
    keep, leak = leak_keep(p, bias_V, t_end_s - t_from, leak, fixed)
    x_b, base = leak_target(p, S.g_leak_S, base, fixed)
    x0, x1 = P.leak(x_b, x0, x1, keep)
    cell.x0 = x0
    cell.x1 = x1
    cell.t_anchor_s = t_end_s
    if clean:
        g = P.conductance(sno, 0, p, x0, x1)
    else:
        t_since = t_end_s - cell.t_pulse_s
        g = P.present(sno, S.levels, 0, p, x0, x1, cell.stuck, t_since, S.drift_nu, S.drift_t0_s)
    return True, g, hold, leak, base


@numba.njit(cache=True, inline="always")
def noise_scale(S):
    """The read noise variance per S² of a cell's conductance, in raw weight units²
    (``scale_S``, before any digital gain)."""
    return S.read_noise**2 / (S.scale_S * S.scale_S)


@numba.njit(cache=True, inline="always")
def weight_terms(differential, scale_S, sigma2, g, g_other):
    """A weight of cell conductance ``g`` read against ``g_other`` (its ``G-`` or reference)
    at its column's ``scale_S``, and its read noise variance (raw weight units²; ``sigma2``
    from :func:`noise_scale`)."""
    if differential:
        return (g - g_other) / scale_S, sigma2 * (g * g + g_other * g_other)
    return (g - g_other) / scale_S, sigma2 * g * g


@numba.njit(cache=True)
def other_col(S, j):
    """The physical column weight column ``j`` is read against: its ``G-`` column, or its
    tile's reference column (:mod:`xbar.synapses.tiles`)."""
    return j + S.n_out if S.differential else S.n_out + j // S.tile_cols


@numba.njit(cache=True)
def other_cell(S, r, j):
    """The index of the cell a weight ``(r, j)`` is read against: its ``G-`` or its row's
    reference cell in its tile."""
    return other_col(S, j) * S.rows + r


@numba.njit(cache=True)
def col_tile(S, col):
    """The column tile of physical column ``col``."""
    n = S.n_out
    if col < n:
        return col // S.tile_cols
    return (col - n) // S.tile_cols if S.differential else col - n


@numba.njit(cache=True)
def tile_cols_span(S, ct):
    """The weight columns ``[lo, hi)`` of column tile ``ct``."""
    lo = ct * S.tile_cols
    return lo, min(S.n_out, lo + S.tile_cols)


@numba.njit(cache=True)
def record(records, cnt, t_s, amplitude_V, width_s, r, col, polarity, count, phase):
    """Append a record to the buffer ``records`` (the counters ``cnt`` hold its fill and the
    image); the caller checks that the settings record pulses."""
    k = cnt.n_records
    if k >= records.size:
        raise RuntimeError("pulse record buffer full (the caller must flush it)")
    rec = records[k]
    rec.time_s = t_s
    rec.image = cnt.image
    rec.row = r
    rec.col = col
    rec.polarity = polarity
    rec.count = count
    rec.amplitude_V = amplitude_V
    rec.width_s = width_s
    rec.phase = phase
    cnt.n_records = k + 1


@numba.njit(cache=True, inline="always")
def count_pulses(cnt, phase, count, energy):
    """Add a train's (or a column's) pulses and energy to the counters ``cnt`` (record)."""
    cnt.e_program_J += energy
    if phase == PHASE_RECOVERY:
        cnt.pulses_program += count
    elif phase == PHASE_VERIFY:
        cnt.pulses_verify += count
    elif phase == PHASE_DECAY:
        cnt.pulses_decay += count
    else:
        cnt.pulses_disturb += count


@numba.njit(cache=True, inline="always")
def believed(S, pn, b, t_s, hold):
    """The controller's belief ``b`` (a cell record) of a cell at ``t_s``: its state relaxed
    by the nominal card ``pn`` and the conductance that state presents (no fault: the
    controller does not know of one); ``(x0, x1, g, hold)``."""
    x0, x1, hold = relax(S.model, pn, b.x0, b.x1, t_s - b.t_anchor_s, hold)
    return x0, x1, present(S, pn, x0, x1, P.STUCK_NONE, t_s - b.t_pulse_s), hold


@numba.njit(cache=True, inline="always")
def believe(S, pn, b, x0, x1, count, polarity, amplitude_V, q0, q1, t_s):
    """The controller applied ``count`` pulses at ``t_s`` to a cell it believed in state
    ``(x0, x1)``: its belief ``b`` becomes the nominal card's answer
    (:func:`xbar.devices.nominal.nominal_train`, factors ``q0, q1`` at ``pn``), anchored at
    ``t_s``; returns the believed conductance, S."""
    m = S.model
    y0, y1 = N.nominal_train(
        m, S.levels, S.positions, S.abrupt, pn, x0, x1, count, polarity, amplitude_V, q0, q1
    )
    anchor(b, y0, y1, t_s, count)
    g = present(S, pn, y0, y1, P.STUCK_NONE, 0.0)
    b.g_S = g
    return g


@numba.njit(cache=True)
def set_believed_conductance(D, r, col, g_new):
    """Store the controller's believed conductance of cell ``(r, col)`` and the believed
    weights that derive from it (the model controller's; the oracle's belief is the cell)."""
    S = load_settings(D.settings[0])
    n = S.n_out
    rows = S.rows
    B = D.belief
    B[col * rows + r].g_S = g_new
    scale = D.col_scale_S
    if S.differential:
        j = col if col < n else col - n
        D.w_belief[r, j] = (B[j * rows + r].g_S - B[(j + n) * rows + r].g_S) / scale[j]
    elif col < n:
        D.w_belief[r, col] = (g_new - B[other_cell(S, r, col)].g_S) / scale[col]
    else:  # a reference cell: every weight of its row in its tile
        lo, hi = tile_cols_span(S, col - n)
        for j in range(lo, hi):
            D.w_belief[r, j] = (B[j * rows + r].g_S - g_new) / scale[j]


@numba.njit(cache=True)
def set_conductance(D, r, col, g_new):
    """Store cell ``(r, col)``'s presented conductance (of any physical column) and refresh
    what derives from it: the row's weights, noise variances and conductance sum."""
    S = load_settings(D.settings[0])
    n = S.n_out
    rows = S.rows
    cells = D.cells
    c = col * rows + r
    if not S.nodal:
        D.row_g_S[r] += g_new - cells[c].g_S
    cells[c].g_S = g_new
    diff = S.differential
    scale = D.col_scale_S
    sigma2 = noise_scale(S)
    if diff:
        j = col if col < n else col - n
        gp = cells[j * rows + r].g_S
        w, var = weight_terms(diff, scale[j], sigma2, gp, cells[(j + n) * rows + r].g_S)
        D.w[r, j] = w
        if not S.nodal:
            D.noise_var[r, j] = var
    elif col < n:
        w, var = weight_terms(diff, scale[col], sigma2, g_new, cells[other_cell(S, r, col)].g_S)
        D.w[r, col] = w
        if not S.nodal:
            D.noise_var[r, col] = var
    else:  # the reference cell of row r in its tile moved: every weight of the row there
        ct = col - n
        lo, hi = tile_cols_span(S, ct)
        for j in range(lo, hi):
            D.w[r, j] = weight_terms(diff, scale[j], sigma2, cells[j * rows + r].g_S, g_new)[0]
        if not S.nodal:
            D.ref_var[r, ct] = sigma2 * g_new * g_new


@numba.njit(cache=True)
def pulse_cell(D, r, col, t_s, count, polarity, amplitude_V, width_s, phase, memo):
    """Apply ``count`` pulses to cell ``(r, col)`` at ``t_s``: relax it to ``t_s``, pulse,
    make that its new anchor, refresh, count and record the train; ``memo`` (from
    :data:`NO_CELL_MEMO`) carries the exponentials a caller's loop shares, and is returned."""
    if count <= 0:
        return memo
    hold, qmemo, hold_b, qmemo_b = memo
    S = load_settings(D.settings[0])
    p0 = load_params(D.params[0])
    c = col * S.rows + r
    cell = D.cells[c]
    p = p0 if S.param_stride == 0 else load_params(D.params[c])
    x0, x1, hold = relax(S.model, p, cell.x0, cell.x1, t_s - cell.t_anchor_s, hold)
    stuck = cell.stuck
    y0, y1, e, exact, qmemo = train(
        S, p, x0, x1, stuck, count, polarity, amplitude_V, width_s, qmemo
    )
    if not exact:
        y0, y1, e = noisy_train(
            S, p, x0, x1, count, polarity, amplitude_V, width_s, qmemo, D.rng_cycle, D.rng_switch
        )
    anchor(cell, y0, y1, t_s, count)
    set_conductance(D, r, col, present(S, p, y0, y1, stuck, 0.0))
    if not S.belief_is_cells:
        pn = load_params(D.nominal[0])
        b = D.belief[c]
        bx0, bx1, hold_b = relax(S.model, pn, b.x0, b.x1, t_s - b.t_anchor_s, hold_b)
        q0, q1, qmemo_b = pulse_factors(S.model, pn, polarity, amplitude_V, width_s, qmemo_b)
        g_b = believe(S, pn, b, bx0, bx1, count, polarity, amplitude_V, q0, q1, t_s)
        set_believed_conductance(D, r, col, g_b)
    cnt = D.counters[0]
    count_pulses(cnt, phase, count, e)
    if S.record:
        record(D.records, cnt, t_s, amplitude_V, width_s, r, col, polarity, count, phase)
    return hold, qmemo, hold_b, qmemo_b

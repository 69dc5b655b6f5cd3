"""The per-cell steps of a device crossbar, written once for every kernel that moves cells.

Programming (a column, a row, a verify loop, the write disturb), the decay phase, a sync to a
time, a replay and a read of the conductances all move cells through these inlined steps on a
:class:`~xbar.synapses.layout.DeviceState` ``D``:

* :func:`relax` -- a cell's state after a hold interval (the card's hold regime);
* :func:`present` -- the conductance a state presents (levels, drift, faults);
* :func:`train` -- the state after ``count`` pulses, and their energy;
* :func:`set_conductance` -- store a cell's new conductance and refresh what derives from it
  (the weight of its row, the read noise variance, the row's conductance sum);
* :func:`pulse_cell` -- relax, pulse, re-anchor, count and record one train.

The exponentials many cells share are kept in small *memos* (tuples the caller carries
through its loop and passes back in): ``hold`` ``(k0, k1, dt, f0, f1)``, ``qmemo`` (a pulse's
per-pulse factors at a cell's parameters), ``leak`` (a leak interval's keep factor).  A memo
starts as :data:`NO_HOLD`, :data:`NO_Q` or :data:`NO_LEAK`; it changes no number, only how
often the same exponential is computed.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar import xoshiro as X
from xbar.devices import packed as P
from xbar.synapses.records import PHASE_DECAY, PHASE_RECOVERY, PHASE_VERIFY

NAN = np.nan
NO_HOLD = (NAN, NAN, NAN, NAN, NAN)
NO_Q = (NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN)
NO_LEAK = (NAN, NAN, NAN, NAN, NAN, NAN)


@numba.njit(cache=True, inline="always")
def param(D, c):
    """Cell ``c``'s parameter record."""
    return D.params[c * D.settings[0].param_stride]


@numba.njit(cache=True, inline="always")
def relax(m, p, x0, x1, dt, hold):
    """State ``(x0, x1)`` after a hold of ``dt`` seconds (none if ``dt <= 0``), and the memo."""
    if dt > 0.0:
        k0, k1 = P.hold_rates(m, p)
        if not (k0 == hold[0] and k1 == hold[1] and dt == hold[2]):
            hold = (k0, k1, dt, math.exp(-k0 * dt), math.exp(-k1 * dt))
        x0, x1 = P.relax(m, p, x0, x1, hold[3], hold[4])
    return x0, x1, hold


@numba.njit(cache=True, inline="always")
def now(D, c, p, t_s, hold):
    """Cell ``c``'s state at ``t_s``, relaxed from its anchor, and the memo."""
    cell = D.cells[c]
    return relax(D.settings[0].model, p, cell.x0, cell.x1, t_s - cell.t_anchor_s, hold)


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
def pulse_factors(m, p, amplitude_V, width_s, qmemo):
    """:func:`xbar.devices.packed.pulse_factors` of a cell, and the memo (keyed on the four
    parameters the model's factors read, the amplitude and the width)."""
    if m == P.MODEL_SNO:
        a, b, c, d = p.sno_k0_fast_per_s, p.sno_k0_slow_per_s, p.sno_v_ref_V, p.sno_v_slope_V
    elif m == P.MODEL_RRAM:
        a, b, c, d = p.rram_v_ref_V, p.rram_v_slope_V, p.rram_width_ref_s, 0.0
    else:
        a, b, c, d = p.spin_tau0_s, p.spin_delta, p.spin_v_c_V, 0.0
    if not (
        a == qmemo[0]
        and b == qmemo[1]
        and c == qmemo[2]
        and d == qmemo[3]
        and amplitude_V == qmemo[4]
        and width_s == qmemo[5]
    ):
        q0, q1 = P.pulse_factors(m, p, amplitude_V, width_s)
        qmemo = (a, b, c, d, amplitude_V, width_s, q0, q1)
    return qmemo[6], qmemo[7], qmemo


@numba.njit(cache=True, inline="always")
def train(D, S, p, x0, x1, stuck, count, polarity, amplitude_V, width_s, qmemo):
    """State after ``count`` pulses (cycle noise and switching drawn per pulse; a noiseless
    SNO cell in closed form), the energy ``sum V^2 G width`` at the conductance before each,
    J, and the memo."""
    m = S.model
    q0, q1, qmemo = pulse_factors(m, p, amplitude_V, width_s, qmemo)
    sigma = S.cycle_noise
    if stuck != P.STUCK_NONE:
        g_lo, g_hi = P.window(m, p)
        g = g_hi if stuck == P.STUCK_ON else g_lo
        return x0, x1, count * amplitude_V * amplitude_V * g * width_s, qmemo
    if sigma == 0.0 and m == P.MODEL_SNO:
        x0, x1, e = P.sno_train(p, x0, x1, count, polarity, amplitude_V, width_s, q0, q1)
        return x0, x1, e, qmemo
    levels = S.levels
    positions = S.positions
    abrupt = S.abrupt
    spin = m == P.MODEL_SPIN
    energy = 0.0
    for _ in range(count):
        energy += amplitude_V * amplitude_V * P.conductance(m, positions, p, x0, x1) * width_s
        noise = 1.0 + sigma * X.normal(D.rng_cycle) if sigma > 0.0 else 1.0
        u = X.uniform(D.rng_switch) if spin else 0.0
        x0, x1 = P.pulse(
            m, levels, positions, abrupt, p, x0, x1, polarity, amplitude_V, q0, q1, noise, u
        )
    return x0, x1, energy, qmemo


@numba.njit(cache=True, inline="always")
def other_cell(S, r, j):
    """The cell a weight ``(r, j)`` is read against: its ``G-`` or its row's reference."""
    other = j + S.n_out if S.differential else S.n_out
    return other * S.rows + r


@numba.njit(cache=True)
def refresh_weight(D, r, col):
    """Row ``r``'s weights (and, for an ideal read, noise variances) after cell ``(r, col)``'s
    presented conductance changed."""
    S = D.settings[0]
    n = S.n_out
    rows = S.rows
    scale = S.scale_S
    ideal = not S.nodal
    sigma2 = S.read_noise**2 / (scale * scale)
    cells = D.cells
    if S.differential:
        j = col if col < n else col - n
        gp = cells[j * rows + r].g_S
        gm = cells[(j + n) * rows + r].g_S
        D.w[r, j] = (gp - gm) / scale
        if ideal:
            D.noise_var[r, j] = sigma2 * (gp * gp + gm * gm)
    elif col < n:
        g = cells[col * rows + r].g_S
        D.w[r, col] = (g - cells[n * rows + r].g_S) / scale
        if ideal:
            D.noise_var[r, col] = sigma2 * g * g
    else:  # the reference cell of row r moved: every weight of the row
        g_ref = cells[n * rows + r].g_S
        for j in range(n):
            D.w[r, j] = (cells[j * rows + r].g_S - g_ref) / scale
        if ideal:
            D.ref_var[r] = sigma2 * g_ref * g_ref


@numba.njit(cache=True, inline="always")
def set_conductance(D, S, r, col, g_new):
    """Store cell ``(r, col)``'s presented conductance and refresh what derives from it."""
    c = col * S.rows + r
    if not S.nodal:
        D.row_g_S[r] += g_new - D.cells[c].g_S
    D.cells[c].g_S = g_new
    refresh_weight(D, r, col)


@numba.njit(cache=True, inline="always")
def anchor(D, c, x0, x1, t_s, count):
    """Cell ``c`` took ``count`` pulses at ``t_s`` and is now in state ``(x0, x1)``."""
    cell = D.cells[c]
    cell.x0 = x0
    cell.x1 = x1
    cell.t_anchor_s = t_s
    cell.t_pulse_s = t_s
    cell.pulses += count


@numba.njit(cache=True)
def record(D, t_s, amplitude_V, width_s, r, col, polarity, count, phase):
    """Append a record to the buffer (when the settings record pulses)."""
    if not D.settings[0].record:
        return
    cnt = D.counters[0]
    k = cnt.n_records
    if k >= D.records.size:
        raise RuntimeError("pulse record buffer full (the caller must flush it)")
    rec = D.records[k]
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
def count_pulses(D, phase, count, energy):
    """Add a train's (or a column's) pulses and energy to the counters of its phase."""
    cnt = D.counters[0]
    cnt.e_program_J += energy
    if phase == PHASE_RECOVERY:
        cnt.pulses_program += count
    elif phase == PHASE_VERIFY:
        cnt.pulses_verify += count
    elif phase == PHASE_DECAY:
        cnt.pulses_decay += count
    else:
        cnt.pulses_disturb += count


@numba.njit(cache=True)
def pulse_cell(D, r, col, t_s, count, polarity, amplitude_V, width_s, phase, hold, qmemo):
    """Apply ``count`` pulses to cell ``(r, col)`` at ``t_s``: relax it to ``t_s``, pulse,
    make that its new anchor, refresh, count and record the train; returns the memos."""
    if count <= 0:
        return hold, qmemo
    S = D.settings[0]
    c = col * S.rows + r
    p = param(D, c)
    x0, x1, hold = now(D, c, p, t_s, hold)
    stuck = D.cells[c].stuck
    x0, x1, e, qmemo = train(D, S, p, x0, x1, stuck, count, polarity, amplitude_V, width_s, qmemo)
    anchor(D, c, x0, x1, t_s, count)
    set_conductance(D, S, r, col, present(S, p, x0, x1, stuck, 0.0))
    count_pulses(D, phase, count, e)
    record(D, t_s, amplitude_V, width_s, r, col, polarity, count, phase)
    return hold, qmemo


@numba.njit(cache=True, inline="always")
def leak_keep(p, bias_V, duration_s, leak):
    """``exp(-rate duration)`` of an SNO cell's leak at gate bias ``bias_V``, and the memo."""
    if not (
        p.sno_k_leak_per_s == leak[0]
        and p.sno_v_ref_V == leak[1]
        and p.sno_v_slope_V == leak[2]
        and bias_V == leak[3]
        and duration_s == leak[4]
    ):
        keep = math.exp(-P.leak_rate(p, bias_V) * duration_s)
        leak = (p.sno_k_leak_per_s, p.sno_v_ref_V, p.sno_v_slope_V, bias_V, duration_s, keep)
    return leak[5], leak


@numba.njit(cache=True, inline="always")
def leak_cell(D, S, c, r, col, t0_s, t_end_s, bias_V, hold, leak):
    """SNO gate leak of cell ``c`` = ``(r, col)`` over ``[t0, t_end]`` at gate bias ``bias_V``
    (from its anchor, if that is later than ``t0``); returns the memos."""
    cell = D.cells[c]
    t_from = max(t0_s, cell.t_anchor_s)
    if t_end_s <= t_from:
        return hold, leak
    p = param(D, c)
    x0, x1, hold = relax(S.model, p, cell.x0, cell.x1, t_from - cell.t_anchor_s, hold)
    keep, leak = leak_keep(p, bias_V, t_end_s - t_from, leak)
    x0, x1 = P.leak(p, x0, x1, S.g_leak_S, keep)
    cell.x0 = x0
    cell.x1 = x1
    cell.t_anchor_s = t_end_s
    set_conductance(D, S, r, col, present(S, p, x0, x1, cell.stuck, t_end_s - cell.t_pulse_s))
    return hold, leak

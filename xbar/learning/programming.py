r"""Pulse programming of a synapse crossbar: weight change -> pulses -> device update (compiled).

The network's weights ``W[i, j]`` (input ``i`` -> neuron ``j``, in ``[0, w_max]``)
live in the conductances of a crossbar of device cells (the packed arrays of
:mod:`xbar.devices.packed`).  A *mapping* ties them together: ``differential``
(cell ``(i, j)`` is ``G+``, cell ``(i, j + n)`` is ``G-``, held at ``g_min``)
or ``reference`` (cell ``(i, j)`` against the reference cell ``(i, n)`` at
``g_min``); either way ``w = (G - G_other) / scale``, ``scale = (g_max - g_min) / w_max``.

Everything the compiled time-step loop of :mod:`xbar.snn.kernels` needs is one
tuple, the *synapse state* (``SYN_*`` positions, built by
:class:`xbar.synapses.DeviceSynapses`); its integer and float settings sit at the
``SI_*`` / ``SF_*`` indices, its counters at ``A_*``.

**Programming a weight** (:func:`program_weight`).  The rule asks for ``dw``; the
target is ``clip(w + dw, 0, w_max)`` and the conductance change ``dG = (w* - w) scale``.
*Open loop*: the count of pulses is ``dG`` over the nominal card's one-pulse step at
the cell's present state (:func:`xbar.devices.packed.cell_nominal_step`), rounded
stochastically (floor plus a Bernoulli remainder, so the expected change is the
one asked for and small changes are not lost), at most ``SI_MAX_PULSES``.
*Verify*: read (with the card's read noise) - program - read again, at most
``SI_VERIFY_ITER`` corrections, until the read weight is within ``SF_VERIFY_TOL``;
correction pulses are recorded as phase ``verify``.  The cell's own (spread)
parameters, cycle-to-cycle noise, levels and stuck faults decide what the pulses
really do.

**Time.** Each cell keeps an *anchor*: its state just after its last change and
that time.  Between changes it relaxes under the card's hold regime; its state at
time ``t`` is always computed from the anchor in one closed-form step, so reading
does not change it and a replay of the recorded pulses reproduces every
conductance bit for bit (:func:`replay_records`).

**Write disturb** (``SI_SCHEME = 1``, V/2): while pulses program cells of one
column (or row), the other cells of the programmed rows (columns) and the
unprogrammed cells of that column (row) see half the amplitude for the same
slots, and change by the card's own voltage response.

**Decay** (:func:`decay_cells`).  ASP's leak over an interval with integrated rate
``lam_j`` per column: an SNO card with a leak regime biases column ``j``'s gate so
that its rate is ``lam_j / T`` (the bias from the nominal card; each cell leaks at
its own rate at that bias); other cards get leak pulses programming
``dw = (w_base - w)(1 - exp(-lam_j))``.

**Records.** Every applied pulse train goes to the record buffers
(``time_s, amplitude_V, width_s`` and ``image, row, col, polarity, count, phase``)
when ``SI_RECORD`` is set; an SNO leak interval is one record with ``count`` 1,
``polarity`` 0, ``amplitude_V`` the gate bias, ``width_s`` the interval and ``row``
-1 for a whole column.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar.devices import packed as D

# --------------------------------------------------------------------------- layout

#: positions in the synapse-state tuple
(SYN_SI, SYN_SF, SYN_CI, SYN_CF, SYN_P, SYN_PN, SYN_S, SYN_STUCK, SYN_T_ANCHOR, SYN_T_PULSE,
 SYN_G, SYN_W_DEV, SYN_W_VAR, SYN_REF_VAR, SYN_ROWSUM, SYN_REC_F, SYN_REC_I, SYN_ACC,
 SYN_RNG_ROUND, SYN_RNG_CYCLE, SYN_RNG_SWITCH, SYN_RNG_READ) = range(22)

# integer settings
SI_MAPPING, SI_N_OUT, SI_COLS, SI_PROGRAMMING, SI_SCHEME, SI_VERIFY_ITER = 0, 1, 2, 3, 4, 5
SI_RECORD, SI_READ, SI_ADC_BITS, SI_NOISY_READ, SI_STOP_ON_UPDATE, SI_IMAGE = 6, 7, 8, 9, 10, 11
SI_MAX_PULSES, SI_DAC_BITS, SI_UPDATED, SI_ROWS, SI_STEP_ROOM = 12, 13, 14, 15, 16
N_SI = 17
MAPPING_DIFFERENTIAL, MAPPING_REFERENCE = 0, 1
PROGRAM_OPEN_LOOP, PROGRAM_VERIFY = 0, 1
SCHEME_NONE, SCHEME_V_HALF = 0, 1
READ_IDEAL, READ_NODAL = 0, 1

# float settings
SF_SCALE, SF_W_MAX, SF_AMPLITUDE, SF_WIDTH, SF_V_READ, SF_READ_WIDTH = 0, 1, 2, 3, 4, 5
SF_VERIFY_TOL, SF_ADC_FULL_SCALE, SF_G_OTHER, SF_DAC_V_MAX, SF_G_LEAK = 6, 7, 8, 9, 10
N_SF = 11

# counters
A_N_REC, A_PULSES_PROGRAM, A_PULSES_DECAY, A_PULSES_VERIFY, A_PULSES_DISTURB = 0, 1, 2, 3, 4
A_E_PROGRAM, A_E_READ, A_CAPPED, A_VERIFY_FAILED, A_UPDATES = 5, 6, 7, 8, 9
N_ACC = 10

# record phases
PHASE_RECOVERY, PHASE_DECAY, PHASE_VERIFY, PHASE_DISTURB = 0, 1, 2, 3
PHASES = ("recovery", "decay", "verify", "disturb")

# record columns
REC_TIME, REC_AMPLITUDE, REC_WIDTH = 0, 1, 2
REC_IMAGE, REC_ROW, REC_COL, REC_POLARITY, REC_COUNT, REC_PHASE = 0, 1, 2, 3, 4, 5


def dummy_state():
    """A minimal synapse state of the right types (for stores that are not devices)."""
    z1 = np.zeros(1)
    z2 = np.zeros((1, 1))
    si = np.zeros(N_SI, dtype=np.int64)
    rng = np.random.default_rng(0)
    return (si, np.zeros(N_SF), np.zeros(D.N_CI, dtype=np.int64), np.zeros(D.N_CF),
            np.zeros((1, D.N_PARAMS)), np.zeros(D.N_PARAMS), np.zeros((1, D.N_STATE)),
            np.zeros(1, dtype=np.int8), z1.copy(), z1.copy(), z2.copy(), z2.copy(), z2.copy(),
            z1.copy(), z1.copy(), np.zeros((1, 3)), np.zeros((1, 6), dtype=np.int64),
            np.zeros(N_ACC), rng, rng, rng, rng)


# --------------------------------------------------------------------------- cells


@numba.njit(cache=True)
def _other_col(si, j):
    """The physical column holding the other conductance of weight column ``j``."""
    if si[SI_MAPPING] == MAPPING_DIFFERENTIAL:
        return j + si[SI_N_OUT]
    return si[SI_N_OUT]


@numba.njit(cache=True)
def cell_now(syn, c, t_s, out):
    """The state of cell ``c`` at ``t_s`` (relaxed from its anchor) into ``out``."""
    out[:] = syn[SYN_S][c]
    dt = t_s - syn[SYN_T_ANCHOR][c]
    if dt > 0.0:
        D.cell_relax(syn[SYN_CI], syn[SYN_P][c], out, dt)


@numba.njit(cache=True)
def presented(syn, c, s, t_s):
    """Conductance cell ``c`` in state ``s`` presents at ``t_s``, S."""
    return D.cell_present(syn[SYN_CI], syn[SYN_CF], syn[SYN_P][c], s, syn[SYN_STUCK][c],
                          t_s - syn[SYN_T_PULSE][c])


@numba.njit(cache=True)
def _refresh_cell(syn, r, col, g_new):
    """Store cell ``(r, col)``'s new conductance and update what the reads derive from it."""
    si = syn[SYN_SI]
    sf = syn[SYN_SF]
    G = syn[SYN_G]
    g_old = G[r, col]
    G[r, col] = g_new
    if si[SI_READ] != READ_IDEAL:
        return
    syn[SYN_ROWSUM][r] += g_new - g_old
    n = si[SI_N_OUT]
    scale = sf[SF_SCALE]
    sigma2 = syn[SYN_CF][D.CF_READ_NOISE] ** 2 / (scale * scale)
    w = syn[SYN_W_DEV]
    wv = syn[SYN_W_VAR]
    if si[SI_MAPPING] == MAPPING_DIFFERENTIAL:
        j = col if col < n else col - n
        w[r, j] = (G[r, j] - G[r, j + n]) / scale
        wv[r, j] = sigma2 * (G[r, j] ** 2 + G[r, j + n] ** 2)
    elif col < n:
        w[r, col] = (G[r, col] - G[r, n]) / scale
        wv[r, col] = sigma2 * G[r, col] ** 2
    else:  # the reference cell of row r moved: every weight of the row
        for j in range(n):
            w[r, j] = (G[r, j] - G[r, n]) / scale
        syn[SYN_REF_VAR][r] = sigma2 * G[r, n] ** 2


@numba.njit(cache=True)
def _record(syn, t_s, amplitude_V, width_s, r, col, polarity, count, phase):
    si = syn[SYN_SI]
    if si[SI_RECORD] == 0:
        return
    acc = syn[SYN_ACC]
    k = int(acc[A_N_REC])
    rf = syn[SYN_REC_F]
    ri = syn[SYN_REC_I]
    if k >= rf.shape[0]:
        raise RuntimeError("pulse record buffer full (the caller must flush it)")
    rf[k, REC_TIME] = t_s
    rf[k, REC_AMPLITUDE] = amplitude_V
    rf[k, REC_WIDTH] = width_s
    ri[k, REC_IMAGE] = si[SI_IMAGE]
    ri[k, REC_ROW] = r
    ri[k, REC_COL] = col
    ri[k, REC_POLARITY] = polarity
    ri[k, REC_COUNT] = count
    ri[k, REC_PHASE] = phase
    acc[A_N_REC] = k + 1


@numba.njit(cache=True)
def apply_train(syn, r, col, t_s, count, polarity, amplitude_V, width_s, phase, s):
    """Apply ``count`` pulses to cell ``(r, col)`` at ``t_s``: relax it to ``t_s``, pulse,
    make that its new anchor, record and count the train.  ``s`` is scratch state."""
    if count <= 0:
        return
    c = r * syn[SYN_SI][SI_COLS] + col
    cell_now(syn, c, t_s, s)
    e = D.cell_pulses(syn[SYN_CI], syn[SYN_CF], syn[SYN_P][c], s, syn[SYN_STUCK][c], count,
                      polarity, amplitude_V, width_s, syn[SYN_RNG_CYCLE], syn[SYN_RNG_SWITCH])
    syn[SYN_S][c] = s
    syn[SYN_T_ANCHOR][c] = t_s
    syn[SYN_T_PULSE][c] = t_s
    _refresh_cell(syn, r, col, presented(syn, c, s, t_s))
    acc = syn[SYN_ACC]
    acc[A_E_PROGRAM] += e
    if phase == PHASE_RECOVERY:
        acc[A_PULSES_PROGRAM] += count
    elif phase == PHASE_VERIFY:
        acc[A_PULSES_VERIFY] += count
    elif phase == PHASE_DECAY:
        acc[A_PULSES_DECAY] += count
    else:
        acc[A_PULSES_DISTURB] += count
    _record(syn, t_s, amplitude_V, width_s, r, col, polarity, count, phase)


@numba.njit(cache=True)
def _count_for(syn, c, s, dg, amplitude_V, width_s, stochastic):
    """Pulses (and polarity) that the nominal response at state ``s`` needs for ``dg``."""
    if dg == 0.0:
        return 0, 0
    pol = 1 if dg > 0.0 else -1
    step = D.cell_nominal_step(syn[SYN_CI], syn[SYN_PN], s, pol, amplitude_V, width_s)
    if step * pol <= 0.0:
        return 0, pol
    n_real = dg / step
    cap = syn[SYN_SI][SI_MAX_PULSES]
    if n_real >= cap:
        syn[SYN_ACC][A_CAPPED] += 1
        return cap, pol
    if stochastic:
        n = int(math.floor(n_real))
        if syn[SYN_RNG_ROUND].random() < n_real - n:
            n += 1
    else:
        n = max(1, int(np.rint(n_real)))
    return n, pol


@numba.njit(cache=True)
def weight_of(syn, r, j):
    """Weight ``(r, j)`` from the stored conductances."""
    G = syn[SYN_G]
    return (G[r, j] - G[r, _other_col(syn[SYN_SI], j)]) / syn[SYN_SF][SF_SCALE]


@numba.njit(cache=True)
def program_weight(syn, r, j, dw, t_s, phase, s):
    """Program weight ``(r, j)`` by ``dw`` at ``t_s`` (open loop or verify, see the module
    notes); returns ``(count, polarity)`` of the first train (for the write-disturb
    bookkeeping), corrections included in the count."""
    si = syn[SYN_SI]
    sf = syn[SYN_SF]
    cols = si[SI_COLS]
    c = r * cols + j
    scale = sf[SF_SCALE]
    w_max = sf[SF_W_MAX]
    amp = sf[SF_AMPLITUDE]
    width = sf[SF_WIDTH]
    g_other = syn[SYN_G][r, _other_col(si, j)]
    cell_now(syn, c, t_s, s)
    w_now = (presented(syn, c, s, t_s) - g_other) / scale
    w_tgt = w_now + dw
    w_tgt = 0.0 if w_tgt < 0.0 else (w_max if w_tgt > w_max else w_tgt)
    if si[SI_PROGRAMMING] == PROGRAM_OPEN_LOOP or phase == PHASE_DECAY:
        n, pol = _count_for(syn, c, s, (w_tgt - w_now) * scale, amp, width, True)
        apply_train(syn, r, j, t_s, n, pol, amp, width, phase, s)
        return n, pol
    # read - program - verify
    tol = sf[SF_VERIFY_TOL]
    sigma = syn[SYN_CF][D.CF_READ_NOISE]
    total = 0
    first_pol = 0
    for it in range(si[SI_VERIFY_ITER] + 1):
        cell_now(syn, c, t_s, s)
        g_read = presented(syn, c, s, t_s)
        if sigma > 0.0:
            g_read = max(g_read * (1.0 + sigma * syn[SYN_RNG_READ].standard_normal()), 0.0)
        syn[SYN_ACC][A_E_READ] += sf[SF_V_READ] ** 2 * g_read * sf[SF_READ_WIDTH]
        err = w_tgt - (g_read - g_other) / scale
        if abs(err) <= tol:
            return total, first_pol
        if it == si[SI_VERIFY_ITER]:
            break
        n, pol = _count_for(syn, c, s, err * scale, amp, width, False)
        if n == 0:
            break
        apply_train(syn, r, j, t_s, n, pol, amp, width, phase if it == 0 else PHASE_VERIFY, s)
        if it == 0:
            first_pol = pol
        total += n
    syn[SYN_ACC][A_VERIFY_FAILED] += 1
    return total, first_pol


@numba.njit(cache=True)
def _disturb(syn, r, col, t_s, n, pol, s):
    if n > 0:
        amp = 0.5 * syn[SYN_SF][SF_AMPLITUDE]
        apply_train(syn, r, col, t_s, n, pol, amp, syn[SYN_SF][SF_WIDTH], PHASE_DISTURB, s)


@numba.njit(cache=True)
def _disturb_line(syn, counts, pols, t_s, line, along_column, s):
    """V/2 disturb of programming ``line`` (a weight column, or an input row) with ``counts``
    and ``pols`` per programmed position (rows of the column, or columns of the row)."""
    si = syn[SYN_SI]
    cols = si[SI_COLS]
    rows = si[SI_ROWS]
    n_up = 0
    n_down = 0
    for k in range(counts.size):
        if pols[k] > 0:
            n_up = max(n_up, counts[k])
        elif pols[k] < 0:
            n_down = max(n_down, counts[k])
    if along_column:
        j = line
        for r in range(rows):  # the column's own cells, outside their slots
            up = n_up - (counts[r] if pols[r] > 0 else 0)
            down = n_down - (counts[r] if pols[r] < 0 else 0)
            _disturb(syn, r, j, t_s, up, 1, s)
            _disturb(syn, r, j, t_s, down, -1, s)
        for r in range(rows):  # the programmed rows' other cells
            if counts[r] > 0:
                for col in range(cols):
                    if col != j:
                        _disturb(syn, r, col, t_s, counts[r], pols[r], s)
    else:
        r = line
        n = si[SI_N_OUT]
        for j in range(n):
            up = n_up - (counts[j] if pols[j] > 0 else 0)
            down = n_down - (counts[j] if pols[j] < 0 else 0)
            _disturb(syn, r, j, t_s, up, 1, s)
            _disturb(syn, r, j, t_s, down, -1, s)
        for col in range(cols):
            if col >= n:
                _disturb(syn, r, col, t_s, n_up, 1, s)
                _disturb(syn, r, col, t_s, n_down, -1, s)
        for j in range(n):
            if counts[j] > 0:
                for q in range(rows):
                    if q != r:
                        _disturb(syn, q, j, t_s, counts[j], pols[j], s)


@numba.njit(cache=True)
def program_column(syn, j, dw, t_s, phase):
    """Program weight column ``j`` by ``dw`` (``(rows,)``; zeros are skipped) at ``t_s``."""
    si = syn[SYN_SI]
    rows = si[SI_ROWS]
    s = np.empty(D.N_STATE)
    v_half = si[SI_SCHEME] == SCHEME_V_HALF
    counts = np.zeros(rows, dtype=np.int64)
    pols = np.zeros(rows, dtype=np.int64)
    for r in range(rows):
        if dw[r] != 0.0:
            n, pol = program_weight(syn, r, j, dw[r], t_s, phase, s)
            counts[r] = n
            pols[r] = pol
    if v_half:
        _disturb_line(syn, counts, pols, t_s, j, True, s)
    si[SI_UPDATED] = 1
    syn[SYN_ACC][A_UPDATES] += 1


@numba.njit(cache=True)
def program_row(syn, r, dw, t_s, phase):
    """Program input row ``r`` by ``dw`` (``(n_out,)``; zeros are skipped) at ``t_s``."""
    si = syn[SYN_SI]
    n = si[SI_N_OUT]
    s = np.empty(D.N_STATE)
    counts = np.zeros(n, dtype=np.int64)
    pols = np.zeros(n, dtype=np.int64)
    any_dw = False
    for j in range(n):
        if dw[j] != 0.0:
            any_dw = True
            c, p = program_weight(syn, r, j, dw[j], t_s, phase, s)
            counts[j] = c
            pols[j] = p
    if not any_dw:
        return
    if si[SI_SCHEME] == SCHEME_V_HALF:
        _disturb_line(syn, counts, pols, t_s, r, False, s)
    si[SI_UPDATED] = 1
    syn[SYN_ACC][A_UPDATES] += 1


@numba.njit(cache=True)
def scale_columns(syn, factors, t_s):
    """Scale each weight column ``j`` by ``factors[j]`` (programmed as a recovery update)."""
    si = syn[SYN_SI]
    rows = si[SI_ROWS]
    dw = np.empty(rows)
    for j in range(si[SI_N_OUT]):
        f = factors[j] - 1.0
        if f == 0.0:
            continue
        for r in range(rows):
            dw[r] = weight_of(syn, r, j) * f
        program_column(syn, j, dw, t_s, PHASE_RECOVERY)


@numba.njit(cache=True)
def _dac(value, bits, v_max):
    if bits <= 0:
        return value
    lsb = v_max / (2.0**bits - 1.0)
    v = np.rint(value / lsb) * lsb
    return 0.0 if v < 0.0 else (v_max if v > v_max else v)


@numba.njit(cache=True)
def _leak_cell(syn, r, col, t0_s, duration_s, bias_V, g_base, s):
    """SNO leak of cell ``(r, col)`` over ``[t0, t0 + duration]`` at gate bias ``bias_V``."""
    c = r * syn[SYN_SI][SI_COLS] + col
    t_end = t0_s + duration_s
    t_from = max(t0_s, syn[SYN_T_ANCHOR][c])
    if t_end <= t_from:
        return
    cell_now(syn, c, t_from, s)
    rate = D.leak_rate(syn[SYN_CI], syn[SYN_P][c], bias_V)
    D.cell_leak(syn[SYN_CI], syn[SYN_P][c], s, g_base, rate, t_end - t_from)
    syn[SYN_S][c] = s
    syn[SYN_T_ANCHOR][c] = t_end
    _refresh_cell(syn, r, col, presented(syn, c, s, t_end))


@numba.njit(cache=True)
def leak_column(syn, j, t0_s, duration_s, bias_V, rows_mask, whole):
    """Apply an SNO gate leak record to weight column ``j`` (every row when ``whole``)."""
    si = syn[SYN_SI]
    sf = syn[SYN_SF]
    s = np.empty(D.N_STATE)
    g_base = sf[SF_G_LEAK]
    for r in range(si[SI_ROWS]):
        if whole or rows_mask[r]:
            _leak_cell(syn, r, j, t0_s, duration_s, bias_V, g_base, s)


@numba.njit(cache=True)
def decay_cells(syn, lam, t0_s, duration_s, rows_mask, whole):
    """ASP's decay phase over ``[t0, t0 + duration]``: weight column ``j``'s distance from
    the baseline (the weight of conductance ``SF_G_LEAK``) shrinks by ``exp(-lam[j])`` (on
    rows ``rows_mask``, or every row when ``whole``) -- by the SNO leak regime or by leak
    pulses (see the module notes)."""
    si = syn[SYN_SI]
    sf = syn[SYN_SF]
    ci = syn[SYN_CI]
    rows = si[SI_ROWS]
    gate_leak = ci[D.CI_MODEL] == D.MODEL_SNO and ci[D.CI_HAS_LEAK] != 0
    s = np.empty(D.N_STATE)
    dw = np.zeros(rows)
    w_base = (sf[SF_G_LEAK] - sf[SF_G_OTHER]) / sf[SF_SCALE]
    for j in range(si[SI_N_OUT]):
        if lam[j] <= 0.0:
            continue
        if gate_leak:
            bias = D.leak_bias(ci, syn[SYN_PN], lam[j] / duration_s)
            bias = _dac(bias, si[SI_DAC_BITS], sf[SF_DAC_V_MAX])
            leak_column(syn, j, t0_s, duration_s, bias, rows_mask, whole)
            syn[SYN_ACC][A_PULSES_DECAY] += 1
            if whole:
                _record(syn, t0_s, bias, duration_s, -1, j, 0, 1, PHASE_DECAY)
            else:
                for r in range(rows):
                    if rows_mask[r]:
                        _record(syn, t0_s, bias, duration_s, r, j, 0, 1, PHASE_DECAY)
        else:
            keep = math.exp(-lam[j])
            for r in range(rows):
                if whole or rows_mask[r]:
                    w_now = weight_of(syn, r, j)
                    dw[r] = (w_base - w_now) * (1.0 - keep)
                else:
                    dw[r] = 0.0
            t_end = t0_s + duration_s
            for r in range(rows):
                if dw[r] != 0.0:
                    program_weight(syn, r, j, dw[r], t_end, PHASE_DECAY, s)


@numba.njit(cache=True)
def sync(syn, t_s):
    """Bring the stored conductances (and what reads derive from them) up to ``t_s``."""
    si = syn[SYN_SI]
    rows = si[SI_ROWS]
    cols = si[SI_COLS]
    s = np.empty(D.N_STATE)
    for r in range(rows):
        for col in range(cols):
            c = r * cols + col
            cell_now(syn, c, t_s, s)
            g = presented(syn, c, s, t_s)
            if g != syn[SYN_G][r, col]:
                _refresh_cell(syn, r, col, g)


@numba.njit(cache=True)
def initialise(syn, w0, t_s):
    """Put every weight cell at the conductance of ``w0`` (and the other cells at ``g_min``),
    at equilibrium (:func:`xbar.devices.packed.cell_set`); not part of the pulse schedule."""
    si = syn[SYN_SI]
    sf = syn[SYN_SF]
    ci = syn[SYN_CI]
    rows = si[SI_ROWS]
    cols = si[SI_COLS]
    n = si[SI_N_OUT]
    g_other = sf[SF_G_OTHER]
    s = np.empty(D.N_STATE)
    for r in range(rows):
        for col in range(cols):
            c = r * cols + col
            target = g_other + w0[r, col] * sf[SF_SCALE] if col < n else g_other
            s[:] = syn[SYN_S][c]
            D.cell_set(ci, syn[SYN_P][c], s, target)
            syn[SYN_S][c] = s
            syn[SYN_T_ANCHOR][c] = t_s
            syn[SYN_T_PULSE][c] = t_s
            syn[SYN_G][r, col] = presented(syn, c, s, t_s)


@numba.njit(cache=True)
def conductances_at(syn, t_s, out):
    """Every cell's presented conductance at ``t_s`` into ``out`` ``(rows, cols)``, S."""
    cols = syn[SYN_SI][SI_COLS]
    s = np.empty(D.N_STATE)
    for r in range(out.shape[0]):
        for col in range(cols):
            c = r * cols + col
            cell_now(syn, c, t_s, s)
            out[r, col] = presented(syn, c, s, t_s)


@numba.njit(cache=True)
def replay_records(syn, rec_f, rec_i):
    """Apply recorded pulse trains and leak intervals, in order, to a fresh synapse state."""
    s = np.empty(D.N_STATE)
    si = syn[SYN_SI]
    rows = si[SI_ROWS]
    mask = np.zeros(rows, dtype=np.bool_)
    for k in range(rec_f.shape[0]):
        t = rec_f[k, REC_TIME]
        amp = rec_f[k, REC_AMPLITUDE]
        width = rec_f[k, REC_WIDTH]
        r = rec_i[k, REC_ROW]
        col = rec_i[k, REC_COL]
        if rec_i[k, REC_POLARITY] == 0:  # an SNO gate leak interval
            if r < 0:
                leak_column(syn, col, t, width, amp, mask, True)
            else:
                _leak_cell(syn, r, col, t, width, amp, syn[SYN_SF][SF_G_LEAK], s)
        else:
            apply_train(syn, r, col, t, rec_i[k, REC_COUNT], rec_i[k, REC_POLARITY], amp,
                        width, rec_i[k, REC_PHASE], s)

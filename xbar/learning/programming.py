r"""Pulse programming of a synapse crossbar: weight change -> pulses -> device update (compiled).

The network's weights ``W[i, j]`` (input ``i`` -> neuron ``j``, in ``[0, w_max]``)
live in the conductances of a crossbar of device cells.  A *mapping* ties them
together: ``differential`` (cell ``(i, j)`` is ``G+``, cell ``(i, j + n)`` is
``G-``, held at ``g_min``) or ``reference`` (cell ``(i, j)`` against the reference
cell ``(i, n)`` at ``g_min``); either way ``w = (G - G_other) / scale`` with
``scale = (g_max - g_min) / w_max``.

Everything the compiled time-step loop of :mod:`xbar.snn.kernels` needs is one
tuple, the *synapse state* (``SYN_*`` positions, built by
:class:`xbar.synapses.DeviceSynapses`):

* ``IS`` -- int64 settings: the synapse's (``SI_*``) and, from ``CI0``, the card's
  (:mod:`xbar.devices.packed` ``CI_*``);
* ``F`` -- float64 settings (``SF_*``), the card's floats from ``CF0``, the nominal
  card's parameters from ``PN0``, counters from ``A0`` (``A_*``) and a cache of
  shared exponentials from ``EC0``;
* ``CELL`` -- ``(rows * cols, N_CELL)`` float64, one row per cell, column by column
  (cell ``(r, col)`` is row ``col * rows + r``, so a column's cells are contiguous): its
  state (``CELL_X0``, ``CELL_X1``), anchor and last-pulse times, stuck flag, presented
  conductance (``CELL_G``) and the pulses it has taken (``CELL_PULSES``);
* ``PAR`` -- the cells' parameters (:mod:`xbar.devices.packed` order): one row per cell
  when a device-to-device spread makes them differ (``SI_PSTRIDE`` 1), else one row;
* ``W`` -- ``(rows, n)`` the programmed weights (what the rules see, and what an ideal
  read reads); ``WV`` -- their read-noise variances; ``RR`` -- ``(rows, 2)`` the
  reference cells' variance and each row's conductance sum (read energy);
* ``REC`` -- ``(capacity, N_REC)`` the pulse records;
* ``RNG`` -- four random streams (:mod:`xbar.xoshiro` states): stochastic
  rounding, cycle noise, stochastic switching, reads;
* ``COLT`` -- per physical column, the latest time at which every cell of it was current
  (a whole-column leak, a sync), so a sync can pass over it.

**Programming a weight.**  The rule asks for ``dw``; the target is
``clip(w + dw, 0, w_max)`` and the conductance change ``dG = (w* - w) scale``.
*Open loop*: the count of pulses is ``dG`` over the nominal card's one-pulse step at
the cell's present state (:func:`xbar.devices.packed.nominal_step`), rounded
stochastically (floor plus a Bernoulli remainder, so the expected change is the one
asked for and small changes are not lost), at most ``SI_MAX_PULSES``.  *Verify*:
read (with the card's read noise) - program - read again, at most
``SI_VERIFY_ITER`` corrections, until the read weight is within ``SF_VERIFY_TOL``;
correction pulses are recorded as phase ``verify``.  The cell's own (spread)
parameters, cycle-to-cycle noise, levels and stuck faults decide what the pulses do.

**Time.**  Each cell keeps an *anchor*: its state just after its last change and that
time.  Between changes it relaxes under the card's hold regime; its state at time
``t`` is computed from the anchor in one closed-form step, so reading does not change
it and a replay of the recorded pulses reproduces every conductance bit for bit
(:func:`replay_records`).

**Write disturb** (``SI_SCHEME = 1``, V/2): while pulses program cells of one column
(or row), the other cells of the programmed rows (columns) and the unprogrammed cells
of that column (row) see half the amplitude for the same slots, and change by the
card's own voltage response.

**Decay** (:func:`decay_cells`).  ASP's leak over an interval with integrated rate
``lam_j`` per column: an SNO card with a leak regime biases column ``j``'s gate so
that its rate is ``lam_j / T`` (the bias from the nominal card; each cell leaks at its
own rate at that bias); other cards get leak pulses programming
``dw = (w_base - w)(1 - exp(-lam_j))``.

**Records.**  Every applied pulse train goes to ``REC`` (``time_s, amplitude_V,
width_s, image, row, col, polarity, count, phase``) when ``SI_RECORD`` is set; an SNO
leak interval is one record with ``count`` 1, ``polarity`` 0, ``amplitude_V`` the gate
bias, ``width_s`` the interval and ``row`` -1 for a whole column.

(Implementation note: the per-cell helpers take few arrays and return scalars --
each array argument of a compiled call that is not inlined costs a reference-count
update, which would dominate loops over every cell.)
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar import xoshiro as X
from xbar.devices import packed as D

# --------------------------------------------------------------------------- layout

#: positions in the synapse-state tuple
SYN_I, SYN_F, SYN_CELL, SYN_PAR, SYN_W, SYN_WV, SYN_RR, SYN_REC, SYN_RNG, SYN_COLT = range(10)
#: random streams (rows of the ``SYN_RNG`` xoshiro256** states)
ST_ROUND, ST_CYCLE, ST_SWITCH, ST_READ = 0, 1, 2, 3

# integer settings (the card's follow at CI0)
SI_MAPPING, SI_N_OUT, SI_COLS, SI_PROGRAMMING, SI_SCHEME, SI_VERIFY_ITER = 0, 1, 2, 3, 4, 5
SI_RECORD, SI_READ, SI_ADC_BITS, SI_NOISY_READ, SI_STOP_ON_UPDATE, SI_IMAGE = 6, 7, 8, 9, 10, 11
SI_MAX_PULSES, SI_DAC_BITS, SI_UPDATED, SI_ROWS, SI_STEP_ROOM = 12, 13, 14, 15, 16
SI_PSTRIDE, SI_ANY_STUCK = 17, 18
CI0 = 19
N_I = CI0 + D.N_CI
MAPPING_DIFFERENTIAL, MAPPING_REFERENCE = 0, 1
PROGRAM_OPEN_LOOP, PROGRAM_VERIFY = 0, 1
SCHEME_NONE, SCHEME_V_HALF = 0, 1
READ_IDEAL, READ_NODAL = 0, 1

# float settings; the card's floats, the nominal parameters, counters and cache follow
SF_SCALE, SF_W_MAX, SF_AMPLITUDE, SF_WIDTH, SF_V_READ, SF_READ_WIDTH = 0, 1, 2, 3, 4, 5
SF_VERIFY_TOL, SF_ADC_FULL_SCALE, SF_G_OTHER, SF_DAC_V_MAX, SF_G_LEAK = 6, 7, 8, 9, 10
CF0 = 11
PN0 = CF0 + D.N_CF
A0 = PN0 + D.N_PARAMS
(
    A_N_REC,
    A_PULSES_PROGRAM,
    A_PULSES_DECAY,
    A_PULSES_VERIFY,
    A_PULSES_DISTURB,
    A_E_PROGRAM,
    A_E_READ,
    A_CAPPED,
    A_VERIFY_FAILED,
    A_UPDATES,
) = range(A0, A0 + 10)
EC0 = A0 + 10
# cache slots: hold interval (k0, k1, dt -> f0, f1), a cell's pulse factors (key 4 params,
# V, w -> q0, q1), the nominal pulse factors (V, w -> q0, q1), the leak (k, bias, T -> keep)
EC_HOLD, EC_Q, EC_QN, EC_LEAK = EC0, EC0 + 5, EC0 + 13, EC0 + 19
N_F = EC0 + 25

# per-cell columns
CELL_X0, CELL_X1, CELL_TA, CELL_TP, CELL_STUCK, CELL_G, CELL_PULSES = range(7)
N_CELL = 7

# record phases and columns
PHASE_RECOVERY, PHASE_DECAY, PHASE_VERIFY, PHASE_DISTURB = 0, 1, 2, 3
PHASES = ("recovery", "decay", "verify", "disturb")
(
    REC_TIME,
    REC_AMPLITUDE,
    REC_WIDTH,
    REC_IMAGE,
    REC_ROW,
    REC_COL,
    REC_POLARITY,
    REC_COUNT,
    REC_PHASE,
) = range(9)
N_REC = 9


def new_floats() -> np.ndarray:
    """A zeroed ``F`` array with an empty (NaN-keyed) cache."""
    f = np.zeros(N_F)
    f[EC0:] = np.nan
    return f


def dummy_state():
    """A minimal synapse state of the right types (for stores that are not devices)."""
    return (
        np.zeros(N_I, dtype=np.int64),
        new_floats(),
        np.zeros((1, N_CELL)),
        np.zeros((1, D.N_PARAMS)),
        np.zeros((1, 1)),
        np.zeros((1, 1)),
        np.zeros((1, 2)),
        np.zeros((1, N_REC)),
        np.ones((4, 4), dtype=np.uint64),
        np.zeros(1),
    )


# --------------------------------------------------------------------------- cells


@numba.njit(cache=True, inline="always")
def _prow(PAR, k):
    """Parameter row ``k`` as a tuple."""
    return (
        PAR[k, 0],
        PAR[k, 1],
        PAR[k, 2],
        PAR[k, 3],
        PAR[k, 4],
        PAR[k, 5],
        PAR[k, 6],
        PAR[k, 7],
        PAR[k, 8],
        PAR[k, 9],
        PAR[k, 10],
        PAR[k, 11],
    )


@numba.njit(cache=True, inline="always")
def _pn(F):
    """The nominal card's parameters as a tuple."""
    return (
        F[PN0],
        F[PN0 + 1],
        F[PN0 + 2],
        F[PN0 + 3],
        F[PN0 + 4],
        F[PN0 + 5],
        F[PN0 + 6],
        F[PN0 + 7],
        F[PN0 + 8],
        F[PN0 + 9],
        F[PN0 + 10],
        F[PN0 + 11],
    )


@numba.njit(cache=True)
def _hold_factors(F, m, p, dt):
    """``exp(-k dt)`` of the hold regime's rates (cached: cells mostly share them)."""
    k0, k1 = D.hold_rates(m, p)
    e = EC_HOLD
    if not (k0 == F[e] and k1 == F[e + 1] and dt == F[e + 2]):
        F[e] = k0
        F[e + 1] = k1
        F[e + 2] = dt
        F[e + 3] = math.exp(-k0 * dt)
        F[e + 4] = math.exp(-k1 * dt)
    return F[e + 3], F[e + 4]


@numba.njit(cache=True)
def _pulse_factors(F, m, p, amplitude_V, width_s):
    """:func:`xbar.devices.packed.pulse_factors` of a cell (cached)."""
    if m == D.MODEL_SNO:
        a, b, c, d = p[D.SNO_K0_FAST], p[D.SNO_K0_SLOW], p[D.SNO_V_REF], p[D.SNO_V_SLOPE]
    elif m == D.MODEL_RRAM:
        a, b, c, d = p[D.RRAM_V_REF], p[D.RRAM_V_SLOPE], p[D.RRAM_WIDTH_REF], 0.0
    else:
        a, b, c, d = p[D.SPIN_TAU0], p[D.SPIN_DELTA], p[D.SPIN_V_C], 0.0
    e = EC_Q
    if not (
        a == F[e]
        and b == F[e + 1]
        and c == F[e + 2]
        and d == F[e + 3]
        and amplitude_V == F[e + 4]
        and width_s == F[e + 5]
    ):
        F[e] = a
        F[e + 1] = b
        F[e + 2] = c
        F[e + 3] = d
        F[e + 4] = amplitude_V
        F[e + 5] = width_s
        q0, q1 = D.pulse_factors(m, p, amplitude_V, width_s)
        F[e + 6] = q0
        F[e + 7] = q1
    return F[e + 6], F[e + 7]


@numba.njit(cache=True)
def _nominal_factors(F, m, amplitude_V, width_s):
    """Pulse factors of the nominal card and their logarithms (cached)."""
    e = EC_QN
    if not (amplitude_V == F[e] and width_s == F[e + 1]):
        F[e] = amplitude_V
        F[e + 1] = width_s
        q0, q1 = D.pulse_factors(m, _pn(F), amplitude_V, width_s)
        F[e + 2] = q0
        F[e + 3] = q1
        F[e + 4] = math.log(q0) if q0 > 0.0 else -np.inf
        F[e + 5] = math.log(q1) if q1 > 0.0 else -np.inf
    return F[e + 2], F[e + 3], F[e + 4], F[e + 5]


@numba.njit(cache=True)
def _leak_keep(F, p, bias_V, duration_s):
    """``exp(-rate T)`` of a cell's leak at gate bias ``bias_V`` (cached)."""
    k = p[D.SNO_K_LEAK]
    e = EC_LEAK
    if not (
        k == F[e]
        and p[D.SNO_V_REF] == F[e + 1]
        and p[D.SNO_V_SLOPE] == F[e + 2]
        and bias_V == F[e + 3]
        and duration_s == F[e + 4]
    ):
        F[e] = k
        F[e + 1] = p[D.SNO_V_REF]
        F[e + 2] = p[D.SNO_V_SLOPE]
        F[e + 3] = bias_V
        F[e + 4] = duration_s
        F[e + 5] = math.exp(-D.leak_rate(p, bias_V) * duration_s)
    return F[e + 5]


@numba.njit(cache=True, inline="always")
def _now(F, CELL, c, m, p, t_s):
    """State of cell ``c`` at ``t_s``, relaxed from its anchor."""
    x0 = CELL[c, CELL_X0]
    x1 = CELL[c, CELL_X1]
    dt = t_s - CELL[c, CELL_TA]
    if dt > 0.0:
        f0, f1 = _hold_factors(F, m, p, dt)
        return D.relax(m, p, x0, x1, f0, f1)
    return x0, x1


@numba.njit(cache=True, inline="always")
def _present(IS, F, CELL, c, m, p, x0, x1, t_s):
    """Conductance cell ``c`` in state ``(x0, x1)`` presents at ``t_s``, S."""
    return D.present(
        m,
        IS[CI0 + D.CI_LEVELS],
        IS[CI0 + D.CI_POSITIONS],
        p,
        x0,
        x1,
        int(CELL[c, CELL_STUCK]),
        t_s - CELL[c, CELL_TP],
        F[CF0 + D.CF_DRIFT_NU],
        F[CF0 + D.CF_DRIFT_T0],
    )


@numba.njit(cache=True)
def _pulses(IS, F, m, p, x0, x1, stuck, count, polarity, amplitude_V, width_s, RNG):
    """State after ``count`` pulses (cycle noise and switching drawn per pulse; noiseless SNO
    in closed form) and the energy ``sum V^2 G width`` at the conductance before each."""
    q0, q1 = _pulse_factors(F, m, p, amplitude_V, width_s)
    sigma = F[CF0 + D.CF_CYCLE_NOISE]
    if stuck != D.STUCK_NONE:
        g_lo, g_hi = D.window(m, p)
        g = g_hi if stuck == D.STUCK_ON else g_lo
        return x0, x1, count * amplitude_V * amplitude_V * g * width_s
    if sigma == 0.0 and m == D.MODEL_SNO:
        return D.sno_train(p, x0, x1, count, polarity, amplitude_V, width_s, q0, q1)
    levels = IS[CI0 + D.CI_LEVELS]
    positions = IS[CI0 + D.CI_POSITIONS]
    abrupt = IS[CI0 + D.CI_ABRUPT] != 0
    spin = m == D.MODEL_SPIN
    energy = 0.0
    for _ in range(count):
        energy += amplitude_V * amplitude_V * D.conductance(m, positions, p, x0, x1) * width_s
        noise = 1.0 + sigma * X.normal(RNG, ST_CYCLE) if sigma > 0.0 else 1.0
        u = X.uniform(RNG, ST_SWITCH) if spin else 0.0
        x0, x1 = D.pulse(
            m, levels, positions, abrupt, p, x0, x1, polarity, amplitude_V, q0, q1, noise, u
        )
    return x0, x1, energy


@numba.njit(cache=True)
def _refresh(IS, F, CELL, PAR, W, WV, RR, r, col):
    """Weights (and, for an ideal read, noise variances) of row ``r`` after cell ``(r, col)``'s
    presented conductance ``CELL_G`` changed."""
    n = IS[SI_N_OUT]
    rows = IS[SI_ROWS]
    scale = F[SF_SCALE]
    ideal = IS[SI_READ] == READ_IDEAL
    sigma2 = F[CF0 + D.CF_READ_NOISE] ** 2 / (scale * scale)
    if IS[SI_MAPPING] == MAPPING_DIFFERENTIAL:
        j = col if col < n else col - n
        gp = CELL[j * rows + r, CELL_G]
        gm = CELL[(j + n) * rows + r, CELL_G]
        W[r, j] = (gp - gm) / scale
        if ideal:
            WV[r, j] = sigma2 * (gp * gp + gm * gm)
    elif col < n:
        g = CELL[col * rows + r, CELL_G]
        W[r, col] = (g - CELL[n * rows + r, CELL_G]) / scale
        if ideal:
            WV[r, col] = sigma2 * g * g
    else:  # the reference cell of row r moved: every weight of the row
        g_ref = CELL[n * rows + r, CELL_G]
        for j in range(n):
            W[r, j] = (CELL[j * rows + r, CELL_G] - g_ref) / scale
        if ideal:
            RR[r, 0] = sigma2 * g_ref * g_ref


@numba.njit(cache=True, inline="always")
def _set_g(IS, F, CELL, PAR, W, WV, RR, r, col, g_new):
    """Store cell ``(r, col)``'s presented conductance and refresh what derives from it."""
    c = col * IS[SI_ROWS] + r
    if IS[SI_READ] == READ_IDEAL:
        RR[r, 1] += g_new - CELL[c, CELL_G]
    CELL[c, CELL_G] = g_new
    _refresh(IS, F, CELL, PAR, W, WV, RR, r, col)


@numba.njit(cache=True)
def _record(IS, F, REC, t_s, amplitude_V, width_s, r, col, polarity, count, phase):
    if IS[SI_RECORD] == 0:
        return
    k = int(F[A_N_REC])
    if k >= REC.shape[0]:
        raise RuntimeError("pulse record buffer full (the caller must flush it)")
    REC[k, REC_TIME] = t_s
    REC[k, REC_AMPLITUDE] = amplitude_V
    REC[k, REC_WIDTH] = width_s
    REC[k, REC_IMAGE] = IS[SI_IMAGE]
    REC[k, REC_ROW] = r
    REC[k, REC_COL] = col
    REC[k, REC_POLARITY] = polarity
    REC[k, REC_COUNT] = count
    REC[k, REC_PHASE] = phase
    F[A_N_REC] = k + 1


@numba.njit(cache=True)
def _count_pulses(F, phase, count, energy):
    F[A_E_PROGRAM] += energy
    if phase == PHASE_RECOVERY:
        F[A_PULSES_PROGRAM] += count
    elif phase == PHASE_VERIFY:
        F[A_PULSES_VERIFY] += count
    elif phase == PHASE_DECAY:
        F[A_PULSES_DECAY] += count
    else:
        F[A_PULSES_DISTURB] += count


@numba.njit(cache=True)
def _train(
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, r, col, t_s, count, polarity, amplitude_V, width_s, phase
):
    """Apply ``count`` pulses to cell ``(r, col)`` at ``t_s``: relax it to ``t_s``, pulse,
    make that its new anchor, refresh, count and record the train."""
    if count <= 0:
        return
    m = IS[CI0 + D.CI_MODEL]
    c = col * IS[SI_ROWS] + r
    p = _prow(PAR, c * IS[SI_PSTRIDE])
    x0, x1 = _now(F, CELL, c, m, p, t_s)
    x0, x1, e = _pulses(
        IS, F, m, p, x0, x1, int(CELL[c, CELL_STUCK]), count, polarity, amplitude_V, width_s, RNG
    )
    CELL[c, CELL_X0] = x0
    CELL[c, CELL_X1] = x1
    CELL[c, CELL_TA] = t_s
    CELL[c, CELL_TP] = t_s
    CELL[c, CELL_PULSES] += count
    _set_g(IS, F, CELL, PAR, W, WV, RR, r, col, _present(IS, F, CELL, c, m, p, x0, x1, t_s))
    _count_pulses(F, phase, count, e)
    _record(IS, F, REC, t_s, amplitude_V, width_s, r, col, polarity, count, phase)


@numba.njit(cache=True)
def _weight_of(IS, F, CELL, r, j):
    """Weight ``(r, j)`` from the stored conductances."""
    rows = IS[SI_ROWS]
    other = j + IS[SI_N_OUT] if IS[SI_MAPPING] == MAPPING_DIFFERENTIAL else IS[SI_N_OUT]
    return (CELL[j * rows + r, CELL_G] - CELL[other * rows + r, CELL_G]) / F[SF_SCALE]


@numba.njit(cache=True)
def _round_count(IS, F, n_real, u):
    """A real pulse count as an integer: floor plus a Bernoulli remainder with the uniform
    draw ``u``, or (``u < 0``) the nearest count, at least 1; at most ``SI_MAX_PULSES``."""
    cap = IS[SI_MAX_PULSES]
    if not n_real < cap:
        F[A_CAPPED] += 1
        return cap
    if u >= 0.0:
        n = int(math.floor(n_real))
        if u < n_real - n:
            n += 1
        return n
    return max(1, int(np.rint(n_real)))


@numba.njit(cache=True)
def _count_for(IS, F, m, x0, x1, dg, amplitude_V, width_s, u):
    """Pulses (and polarity) the nominal response from ``(x0, x1)`` needs for ``dg``
    (:func:`xbar.devices.packed.nominal_count`), rounded by :func:`_round_count`."""
    if dg == 0.0:
        return 0, 0
    pol = 1 if dg > 0.0 else -1
    q0, q1, lq0, lq1 = _nominal_factors(F, m, amplitude_V, width_s)
    n_real = D.nominal_count(
        m, IS[CI0 + D.CI_POSITIONS], _pn(F), x0, x1, pol, amplitude_V, q0, q1, lq0, lq1, dg
    )
    return _round_count(IS, F, n_real, u), pol


@numba.njit(cache=True)
def _program_weight(IS, F, CELL, PAR, W, WV, RR, REC, RNG, r, j, dw, t_s, phase):
    """Program weight ``(r, j)`` by ``dw`` at ``t_s`` (open loop or verify, see the module
    notes); returns the pulses applied of each polarity, ``(n_up, n_down)`` (corrections
    included), for the write-disturb bookkeeping."""
    m = IS[CI0 + D.CI_MODEL]
    rows = IS[SI_ROWS]
    c = j * rows + r
    scale = F[SF_SCALE]
    w_max = F[SF_W_MAX]
    amp = F[SF_AMPLITUDE]
    width = F[SF_WIDTH]
    other = j + IS[SI_N_OUT] if IS[SI_MAPPING] == MAPPING_DIFFERENTIAL else IS[SI_N_OUT]
    g_other = CELL[other * rows + r, CELL_G]
    p = _prow(PAR, c * IS[SI_PSTRIDE])
    x0, x1 = _now(F, CELL, c, m, p, t_s)
    w_now = (_present(IS, F, CELL, c, m, p, x0, x1, t_s) - g_other) / scale
    w_tgt = w_now + dw
    w_tgt = 0.0 if w_tgt < 0.0 else (w_max if w_tgt > w_max else w_tgt)
    if IS[SI_PROGRAMMING] == PROGRAM_OPEN_LOOP or phase == PHASE_DECAY:
        n, pol = _count_for(
            IS, F, m, x0, x1, (w_tgt - w_now) * scale, amp, width, X.uniform(RNG, ST_ROUND)
        )
        _train(IS, F, CELL, PAR, W, WV, RR, REC, RNG, r, j, t_s, n, pol, amp, width, phase)
        return (n, 0) if pol > 0 else (0, n)
    # read - program - verify: the first train, then at most SI_VERIFY_ITER corrections
    tol = F[SF_VERIFY_TOL]
    sigma = F[CF0 + D.CF_READ_NOISE]
    n_up = 0
    n_down = 0
    corrections = IS[SI_VERIFY_ITER]
    for it in range(corrections + 2):
        x0, x1 = _now(F, CELL, c, m, p, t_s)
        g_read = _present(IS, F, CELL, c, m, p, x0, x1, t_s)
        if sigma > 0.0:
            g_read = max(g_read * (1.0 + sigma * X.normal(RNG, ST_READ)), 0.0)
        F[A_E_READ] += F[SF_V_READ] ** 2 * g_read * F[SF_READ_WIDTH]
        err = w_tgt - (g_read - g_other) / scale
        if abs(err) <= tol:
            return n_up, n_down
        if it == corrections + 1:
            break
        n, pol = _count_for(IS, F, m, x0, x1, err * scale, amp, width, -1.0)
        if n == 0:
            break
        ph = phase if it == 0 else PHASE_VERIFY
        _train(IS, F, CELL, PAR, W, WV, RR, REC, RNG, r, j, t_s, n, pol, amp, width, ph)
        if pol > 0:
            n_up += n
        else:
            n_down += n
    F[A_VERIFY_FAILED] += 1
    return n_up, n_down


@numba.njit(cache=True, inline="always")
def _half_select(S, r, col, t_s, n_up, n_down, amp, width):
    """A half-selected cell ``(r, col)``: ``n_up`` potentiating then ``n_down`` depressing
    pulses at the half amplitude ``amp``, recorded as phase ``disturb``.  ``S`` is the
    tuple ``(IS, F, CELL, PAR, W, WV, RR, REC, RNG)``."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG = S
    _train(IS, F, CELL, PAR, W, WV, RR, REC, RNG, r, col, t_s, n_up, 1, amp, width, PHASE_DISTURB)
    _train(
        IS, F, CELL, PAR, W, WV, RR, REC, RNG, r, col, t_s, n_down, -1, amp, width, PHASE_DISTURB
    )


@numba.njit(cache=True)
def _disturb_line(IS, F, CELL, PAR, W, WV, RR, REC, RNG, ups, downs, t_s, line, along_column):
    """V/2 disturb of programming ``line`` (a weight column, or an input row) with ``ups`` and
    ``downs`` pulses per programmed position (rows of the column, or weight columns of the
    row): the pulse slots of each polarity run in parallel along the line, so a half-selected
    cell takes, at half the amplitude, every slot of its line it is not programmed in."""
    cols = IS[SI_COLS]
    rows = IS[SI_ROWS]
    n = IS[SI_N_OUT]
    amp = 0.5 * F[SF_AMPLITUDE]
    width = F[SF_WIDTH]
    n_up = 0
    n_down = 0
    for k in range(ups.size):
        n_up = max(n_up, ups[k])
        n_down = max(n_down, downs[k])
    S = (IS, F, CELL, PAR, W, WV, RR, REC, RNG)
    if along_column:
        j = line
        for r in range(rows):  # the column's own cells, outside their slots
            _half_select(S, r, j, t_s, n_up - ups[r], n_down - downs[r], amp, width)
        for r in range(rows):  # the programmed rows' other cells, in those rows' slots
            for col in range(cols):
                if col != j:
                    _half_select(S, r, col, t_s, ups[r], downs[r], amp, width)
    else:
        r = line
        for col in range(cols):  # the row's own cells, outside their slots
            up = n_up - (ups[col] if col < n else 0)
            down = n_down - (downs[col] if col < n else 0)
            _half_select(S, r, col, t_s, up, down, amp, width)
        for j in range(n):  # the programmed columns' cells in the other rows
            for q in range(rows):
                if q != r:
                    _half_select(S, q, j, t_s, ups[j], downs[j], amp, width)


@numba.njit(cache=True)
def _leak_cell(IS, F, CELL, PAR, W, WV, RR, r, col, t0_s, duration_s, bias_V):
    """SNO leak of cell ``(r, col)`` over ``[t0, t0 + duration]`` at gate bias ``bias_V``
    (from its anchor, if that is later than ``t0``)."""
    m = IS[CI0 + D.CI_MODEL]
    c = col * IS[SI_ROWS] + r
    t_end = t0_s + duration_s
    t_from = max(t0_s, CELL[c, CELL_TA])
    if t_end <= t_from:
        return
    p = _prow(PAR, c * IS[SI_PSTRIDE])
    x0, x1 = _now(F, CELL, c, m, p, t_from)
    x0, x1 = D.leak(p, x0, x1, F[SF_G_LEAK], _leak_keep(F, p, bias_V, t_end - t_from))
    CELL[c, CELL_X0] = x0
    CELL[c, CELL_X1] = x1
    CELL[c, CELL_TA] = t_end
    _set_g(IS, F, CELL, PAR, W, WV, RR, r, col, _present(IS, F, CELL, c, m, p, x0, x1, t_end))


@numba.njit(cache=True)
def _leak_column(IS, F, CELL, PAR, W, WV, RR, j, t0_s, duration_s, bias_V, rows_mask, whole):
    """:func:`_leak_cell` on weight column ``j``'s rows (all when ``whole``), written out with
    the shared exponentials kept in locals (the same arithmetic)."""
    m = IS[CI0 + D.CI_MODEL]
    levels = IS[CI0 + D.CI_LEVELS]
    positions = IS[CI0 + D.CI_POSITIONS]
    rows = IS[SI_ROWS]
    n_out = IS[SI_N_OUT]
    other = j + n_out if IS[SI_MAPPING] == MAPPING_DIFFERENTIAL else n_out
    differential = IS[SI_MAPPING] == MAPPING_DIFFERENTIAL
    ideal = IS[SI_READ] == READ_IDEAL
    scale = F[SF_SCALE]
    g_leak = F[SF_G_LEAK]
    nu = F[CF0 + D.CF_DRIFT_NU]
    t0d = F[CF0 + D.CF_DRIFT_T0]
    sigma2 = F[CF0 + D.CF_READ_NOISE] ** 2 / (scale * scale)
    t_end = t0_s + duration_s
    hk0 = hk1 = hdt = hf0 = hf1 = np.nan
    lk = lr = ls = ld = keep = np.nan
    if (
        IS[SI_PSTRIDE] == 0
        and m == D.MODEL_SNO
        and levels == 0
        and nu <= 0.0
        and IS[SI_ANY_STUCK] == 0
    ):
        _leak_column_uniform(
            IS, F, CELL, PAR, W, WV, RR, j, t0_s, duration_s, bias_V, rows_mask, whole
        )
        return
    for r in range(rows):
        if not (whole or rows_mask[r]):
            continue
        c = j * rows + r
        t_from = max(t0_s, CELL[c, CELL_TA])
        if t_end <= t_from:
            continue
        p = _prow(PAR, c * IS[SI_PSTRIDE])
        x0 = CELL[c, CELL_X0]
        x1 = CELL[c, CELL_X1]
        dt = t_from - CELL[c, CELL_TA]
        if dt > 0.0:
            k0, k1 = D.hold_rates(m, p)
            if not (k0 == hk0 and k1 == hk1 and dt == hdt):
                hk0, hk1, hdt = k0, k1, dt
                hf0 = math.exp(-k0 * dt)
                hf1 = math.exp(-k1 * dt)
            x0, x1 = D.relax(m, p, x0, x1, hf0, hf1)
        dur = t_end - t_from
        if not (
            p[D.SNO_K_LEAK] == lk and p[D.SNO_V_REF] == lr and p[D.SNO_V_SLOPE] == ls and dur == ld
        ):
            lk, lr, ls, ld = p[D.SNO_K_LEAK], p[D.SNO_V_REF], p[D.SNO_V_SLOPE], dur
            keep = math.exp(-D.leak_rate(p, bias_V) * dur)
        x0, x1 = D.leak(p, x0, x1, g_leak, keep)
        CELL[c, CELL_X0] = x0
        CELL[c, CELL_X1] = x1
        CELL[c, CELL_TA] = t_end
        g_new = D.present(
            m,
            levels,
            positions,
            p,
            x0,
            x1,
            int(CELL[c, CELL_STUCK]),
            t_end - CELL[c, CELL_TP],
            nu,
            t0d,
        )
        g_other = CELL[other * rows + r, CELL_G]
        if ideal:
            RR[r, 1] += g_new - CELL[c, CELL_G]
            if differential:
                WV[r, j] = sigma2 * (g_new * g_new + g_other * g_other)
            else:
                WV[r, j] = sigma2 * g_new * g_new
        CELL[c, CELL_G] = g_new
        W[r, j] = (g_new - g_other) / scale


@numba.njit(cache=True)
def _leak_column_uniform(
    IS, F, CELL, PAR, W, WV, RR, j, t0_s, duration_s, bias_V, rows_mask, whole
):
    """:func:`_leak_column` for SNO cells that share one parameter row and have no levels,
    drift or faults: the same arithmetic, with every per-column constant hoisted."""
    rows = IS[SI_ROWS]
    n_out = IS[SI_N_OUT]
    other = j + n_out if IS[SI_MAPPING] == MAPPING_DIFFERENTIAL else n_out
    differential = IS[SI_MAPPING] == MAPPING_DIFFERENTIAL
    ideal = IS[SI_READ] == READ_IDEAL
    scale = F[SF_SCALE]
    sigma2 = F[CF0 + D.CF_READ_NOISE] ** 2 / (scale * scale)
    noisy = sigma2 > 0.0
    p = _prow(PAR, 0)
    g0, af, a_s = p[D.SNO_G0], p[D.SNO_AMP_FAST], p[D.SNO_AMP_SLOW]
    tf, ts = p[D.SNO_HOLD_T_FAST], p[D.SNO_HOLD_T_SLOW]
    k0, k1 = D.hold_rates(D.MODEL_SNO, p)
    x_b = (1.0 - F[SF_G_LEAK] / g0) / (af + a_s)
    x_b = min(max(x_b, 0.0), 1.0)
    rate = D.leak_rate(p, bias_V)
    t_end = t0_s + duration_s
    dur_full = t_end - t0_s  # (t0 + d) - t0 need not be d in floating point
    keep_full = math.exp(-rate * dur_full)
    hdt = hf0 = hf1 = np.nan
    base = j * rows
    obase = other * rows
    for r in range(rows):
        if not (whole or rows_mask[r]):
            continue
        c = base + r
        ta = CELL[c, CELL_TA]
        t_from = max(t0_s, ta)
        if t_end <= t_from:
            continue
        x0 = CELL[c, CELL_X0]
        x1 = CELL[c, CELL_X1]
        dt = t_from - ta
        if dt > 0.0:
            if dt != hdt:
                hdt = dt
                hf0 = math.exp(-k0 * dt)
                hf1 = math.exp(-k1 * dt)
            x0 = tf + (x0 - tf) * hf0
            x1 = ts + (x1 - ts) * hf1
        dur = t_end - t_from
        kp = keep_full if dur == dur_full else math.exp(-rate * dur)
        x0 = x_b + (x0 - x_b) * kp
        x1 = x_b + (x1 - x_b) * kp
        CELL[c, CELL_X0] = x0
        CELL[c, CELL_X1] = x1
        CELL[c, CELL_TA] = t_end
        g_new = g0 * (1.0 - af * x0 - a_s * x1)
        g_other = CELL[obase + r, CELL_G]
        if ideal:
            RR[r, 1] += g_new - CELL[c, CELL_G]
            if noisy:
                if differential:
                    WV[r, j] = sigma2 * (g_new * g_new + g_other * g_other)
                else:
                    WV[r, j] = sigma2 * g_new * g_new
        CELL[c, CELL_G] = g_new
        W[r, j] = (g_new - g_other) / scale


@numba.njit(cache=True)
def _dac(value, bits, v_max):
    if bits <= 0:
        return value
    lsb = v_max / (2.0**bits - 1.0)
    v = np.rint(value / lsb) * lsb
    return 0.0 if v < 0.0 else (v_max if v > v_max else v)


# --------------------------------------------------------------------------- entry points


@numba.njit(cache=True)
def program_column(syn, j, dw, t_s, phase):
    """Program weight column ``j`` by ``dw`` (``(rows,)``; zeros are skipped) at ``t_s``."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    rows = IS[SI_ROWS]
    if IS[SI_PROGRAMMING] == PROGRAM_OPEN_LOOP and IS[SI_SCHEME] == SCHEME_NONE:
        _open_loop_column(IS, F, CELL, PAR, W, WV, RR, REC, RNG, j, dw, t_s, phase)
    else:
        ups = np.zeros(rows, dtype=np.int64)
        downs = np.zeros(rows, dtype=np.int64)
        for r in range(rows):
            if dw[r] != 0.0:
                ups[r], downs[r] = _program_weight(
                    IS, F, CELL, PAR, W, WV, RR, REC, RNG, r, j, dw[r], t_s, phase
                )
        if IS[SI_SCHEME] == SCHEME_V_HALF:
            _disturb_line(IS, F, CELL, PAR, W, WV, RR, REC, RNG, ups, downs, t_s, j, True)
    IS[SI_UPDATED] = 1
    F[A_UPDATES] += 1


@numba.njit(cache=True)
def _open_loop_column(IS, F, CELL, PAR, W, WV, RR, REC, RNG, j, dw, t_s, phase):
    """:func:`program_column` for open-loop programming without write disturb, with the
    per-cell work written out and the shared exponentials kept in locals (the same
    arithmetic as :func:`_program_weight` and :func:`_train`, which a replay uses)."""
    m = IS[CI0 + D.CI_MODEL]
    levels = IS[CI0 + D.CI_LEVELS]
    positions = IS[CI0 + D.CI_POSITIONS]
    rows = IS[SI_ROWS]
    n_out = IS[SI_N_OUT]
    record = IS[SI_RECORD] != 0
    other = j + n_out if IS[SI_MAPPING] == MAPPING_DIFFERENTIAL else n_out
    differential = IS[SI_MAPPING] == MAPPING_DIFFERENTIAL
    ideal = IS[SI_READ] == READ_IDEAL
    scale = F[SF_SCALE]
    w_max = F[SF_W_MAX]
    amp = F[SF_AMPLITUDE]
    width = F[SF_WIDTH]
    nu = F[CF0 + D.CF_DRIFT_NU]
    t0d = F[CF0 + D.CF_DRIFT_T0]
    noiseless_sno = m == D.MODEL_SNO and F[CF0 + D.CF_CYCLE_NOISE] == 0.0
    sigma2 = F[CF0 + D.CF_READ_NOISE] ** 2 / (scale * scale)
    pn = _pn(F)
    qn0, qn1, lqn0, lqn1 = _nominal_factors(F, m, amp, width)
    uniform = IS[SI_PSTRIDE] == 0
    p0 = _prow(PAR, 0)
    hk0 = hk1 = hdt = hf0 = hf1 = np.nan
    qa = qb = qc = qd = q0 = q1 = np.nan
    n_pulses = 0
    energy = 0.0
    k_rec = int(F[A_N_REC])
    for r in range(rows):
        d = dw[r]
        if d == 0.0:
            continue
        c = j * rows + r
        p = p0 if uniform else _prow(PAR, c)
        x0 = CELL[c, CELL_X0]
        x1 = CELL[c, CELL_X1]
        dt = t_s - CELL[c, CELL_TA]
        if dt > 0.0:
            k0, k1 = D.hold_rates(m, p)
            if not (k0 == hk0 and k1 == hk1 and dt == hdt):
                hk0, hk1, hdt = k0, k1, dt
                hf0 = math.exp(-k0 * dt)
                hf1 = math.exp(-k1 * dt)
            x0, x1 = D.relax(m, p, x0, x1, hf0, hf1)
        stuck = int(CELL[c, CELL_STUCK])
        g = D.present(m, levels, positions, p, x0, x1, stuck, t_s - CELL[c, CELL_TP], nu, t0d)
        g_other = CELL[other * rows + r, CELL_G]
        w_now = (g - g_other) / scale
        w_tgt = w_now + d
        w_tgt = 0.0 if w_tgt < 0.0 else (w_max if w_tgt > w_max else w_tgt)
        dg = (w_tgt - w_now) * scale
        u = X.uniform(RNG, ST_ROUND)
        if dg == 0.0:
            continue
        pol = 1 if dg > 0.0 else -1
        n_real = D.nominal_count(m, positions, pn, x0, x1, pol, amp, qn0, qn1, lqn0, lqn1, dg)
        n = _round_count(IS, F, n_real, u)
        if n <= 0:
            continue
        if noiseless_sno and stuck == D.STUCK_NONE:
            a, b, cc, dd = p[D.SNO_K0_FAST], p[D.SNO_K0_SLOW], p[D.SNO_V_REF], p[D.SNO_V_SLOPE]
            if not (a == qa and b == qb and cc == qc and dd == qd):
                qa, qb, qc, qd = a, b, cc, dd
                q0, q1 = D.pulse_factors(m, p, amp, width)
            x0, x1, e = D.sno_train(p, x0, x1, n, pol, amp, width, q0, q1)
        else:
            x0, x1, e = _pulses(IS, F, m, p, x0, x1, stuck, n, pol, amp, width, RNG)
        CELL[c, CELL_X0] = x0
        CELL[c, CELL_X1] = x1
        CELL[c, CELL_TA] = t_s
        CELL[c, CELL_TP] = t_s
        CELL[c, CELL_PULSES] += n
        g_new = D.present(m, levels, positions, p, x0, x1, stuck, 0.0, nu, t0d)
        if ideal:
            RR[r, 1] += g_new - CELL[c, CELL_G]
            if differential:
                WV[r, j] = sigma2 * (g_new * g_new + g_other * g_other)
            else:
                WV[r, j] = sigma2 * g_new * g_new
        CELL[c, CELL_G] = g_new
        W[r, j] = (g_new - g_other) / scale
        n_pulses += n
        energy += e
        if record:
            if k_rec >= REC.shape[0]:
                raise RuntimeError("pulse record buffer full (the caller must flush it)")
            REC[k_rec, REC_TIME] = t_s
            REC[k_rec, REC_AMPLITUDE] = amp
            REC[k_rec, REC_WIDTH] = width
            REC[k_rec, REC_IMAGE] = IS[SI_IMAGE]
            REC[k_rec, REC_ROW] = r
            REC[k_rec, REC_COL] = j
            REC[k_rec, REC_POLARITY] = pol
            REC[k_rec, REC_COUNT] = n
            REC[k_rec, REC_PHASE] = phase
            k_rec += 1
    F[A_N_REC] = k_rec
    _count_pulses(F, phase, n_pulses, energy)


@numba.njit(cache=True)
def program_row(syn, r, dw, t_s, phase):
    """Program input row ``r`` by ``dw`` (``(n_out,)``; zeros are skipped) at ``t_s``."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    n = IS[SI_N_OUT]
    any_dw = False
    for j in range(n):
        if dw[j] != 0.0:
            any_dw = True
            break
    if not any_dw:
        return
    ups = np.zeros(n, dtype=np.int64)
    downs = np.zeros(n, dtype=np.int64)
    for j in range(n):
        if dw[j] != 0.0:
            ups[j], downs[j] = _program_weight(
                IS, F, CELL, PAR, W, WV, RR, REC, RNG, r, j, dw[j], t_s, phase
            )
    if IS[SI_SCHEME] == SCHEME_V_HALF:
        _disturb_line(IS, F, CELL, PAR, W, WV, RR, REC, RNG, ups, downs, t_s, r, False)
    IS[SI_UPDATED] = 1
    F[A_UPDATES] += 1


@numba.njit(cache=True)
def scale_columns(syn, factors, t_s):
    """Scale each weight column ``j`` by ``factors[j]`` (programmed as a recovery update;
    a factor of exactly 1 is skipped)."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    rows = IS[SI_ROWS]
    dw = np.empty(rows)
    for j in range(IS[SI_N_OUT]):
        f = factors[j] - 1.0
        if f == 0.0:
            continue
        for r in range(rows):
            dw[r] = W[r, j] * f
        program_column(syn, j, dw, t_s, PHASE_RECOVERY)


@numba.njit(cache=True)
def decay_cells(syn, lam, t0_s, duration_s, rows_mask, whole):
    """ASP's decay phase over ``[t0, t0 + duration]``: weight column ``j``'s distance from
    the baseline (the weight of conductance ``SF_G_LEAK``) shrinks by ``exp(-lam[j])`` (on
    rows ``rows_mask``, or every row when ``whole``) -- by the SNO leak regime or by leak
    pulses (see the module notes)."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    rows = IS[SI_ROWS]
    m = IS[CI0 + D.CI_MODEL]
    gate_leak = m == D.MODEL_SNO and IS[CI0 + D.CI_HAS_LEAK] != 0
    w_base = (F[SF_G_LEAK] - F[SF_G_OTHER]) / F[SF_SCALE]
    t_end = t0_s + duration_s
    dw = np.zeros(rows)
    changed = False
    for j in range(IS[SI_N_OUT]):
        if lam[j] <= 0.0:
            continue
        changed = True
        if gate_leak:
            bias = D.leak_bias(_pn(F), lam[j] / duration_s)
            bias = _dac(bias, IS[SI_DAC_BITS], F[SF_DAC_V_MAX])
            _leak_column(IS, F, CELL, PAR, W, WV, RR, j, t0_s, duration_s, bias, rows_mask, whole)
            if whole:
                COLT[j] = max(COLT[j], t_end)
                F[A_PULSES_DECAY] += 1
                _record(IS, F, REC, t0_s, bias, duration_s, -1, j, 0, 1, PHASE_DECAY)
            else:
                for r in range(rows):
                    if rows_mask[r]:
                        F[A_PULSES_DECAY] += 1
                        _record(IS, F, REC, t0_s, bias, duration_s, r, j, 0, 1, PHASE_DECAY)
        else:
            keep = math.exp(-lam[j])
            for r in range(rows):
                dw[r] = (w_base - W[r, j]) * (1.0 - keep) if (whole or rows_mask[r]) else 0.0
            program_column(syn, j, dw, t_end, PHASE_DECAY)
    if changed:
        IS[SI_UPDATED] = 1
        F[A_UPDATES] += 1


@numba.njit(cache=True)
def sync(syn, t_s):
    """Bring the stored conductances (and what reads derive from them) up to ``t_s``."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    m = IS[CI0 + D.CI_MODEL]
    levels = IS[CI0 + D.CI_LEVELS]
    positions = IS[CI0 + D.CI_POSITIONS]
    nu = F[CF0 + D.CF_DRIFT_NU]
    t0d = F[CF0 + D.CF_DRIFT_T0]
    rows = IS[SI_ROWS]
    cols = IS[SI_COLS]
    changed = np.zeros(rows, dtype=np.bool_)
    for col in range(cols):
        if nu <= 0.0 and COLT[col] >= t_s - 1e-9:
            continue  # every cell of the column was made current at t_s
        COLT[col] = t_s
        for r in range(rows):
            c = col * rows + r
            if nu <= 0.0 and CELL[c, CELL_TA] >= t_s - 1e-9:
                continue  # changed at t_s (within 1 ns): its stored conductance is current
            p = _prow(PAR, c * IS[SI_PSTRIDE])
            x0, x1 = _now(F, CELL, c, m, p, t_s)
            g = D.present(
                m,
                levels,
                positions,
                p,
                x0,
                x1,
                int(CELL[c, CELL_STUCK]),
                t_s - CELL[c, CELL_TP],
                nu,
                t0d,
            )
            if g != CELL[c, CELL_G]:
                CELL[c, CELL_G] = g
                changed[r] = True
    for r in range(rows):
        if changed[r]:
            _derive_row(IS, F, CELL, PAR, W, WV, RR, r)


@numba.njit(cache=True)
def _derive_row(IS, F, CELL, PAR, W, WV, RR, r):
    """Row ``r``'s weights, and for an ideal read its noise variances and conductance sum,
    from the stored conductances."""
    cols = IS[SI_COLS]
    rows = IS[SI_ROWS]
    n = IS[SI_N_OUT]
    scale = F[SF_SCALE]
    sigma2 = F[CF0 + D.CF_READ_NOISE] ** 2 / (scale * scale)
    differential = IS[SI_MAPPING] == MAPPING_DIFFERENTIAL
    for j in range(n):
        g = CELL[j * rows + r, CELL_G]
        g_other = CELL[(j + n if differential else n) * rows + r, CELL_G]
        W[r, j] = (g - g_other) / scale
    if IS[SI_READ] != READ_IDEAL:
        return
    total = 0.0
    for col in range(cols):
        total += CELL[col * rows + r, CELL_G]
    RR[r, 1] = total
    for j in range(n):
        g = CELL[j * rows + r, CELL_G]
        if differential:
            g2 = CELL[(j + n) * rows + r, CELL_G]
            WV[r, j] = sigma2 * (g * g + g2 * g2)
        else:
            WV[r, j] = sigma2 * g * g
    if not differential:
        g_ref = CELL[n * rows + r, CELL_G]
        RR[r, 0] = sigma2 * g_ref * g_ref


@numba.njit(cache=True)
def derive_all(syn):
    """Recompute every weight, and for an ideal read the noise variances and row sums,
    from the stored conductances."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    for r in range(IS[SI_ROWS]):
        _derive_row(IS, F, CELL, PAR, W, WV, RR, r)


@numba.njit(cache=True)
def initialise(syn, w0, t_s):
    """Put every weight cell at the conductance of ``w0`` (and the other cells at ``g_min``),
    at equilibrium (:func:`xbar.devices.packed.set_state`); not part of the pulse schedule."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    m = IS[CI0 + D.CI_MODEL]
    rows = IS[SI_ROWS]
    cols = IS[SI_COLS]
    n = IS[SI_N_OUT]
    g_other = F[SF_G_OTHER]
    for r in range(rows):
        for col in range(cols):
            c = col * rows + r
            p = _prow(PAR, c * IS[SI_PSTRIDE])
            target = g_other + w0[r, col] * F[SF_SCALE] if col < n else g_other
            x0, x1 = D.set_state(m, IS[CI0 + D.CI_LEVELS], IS[CI0 + D.CI_POSITIONS], p, target)
            CELL[c, CELL_X0] = x0
            CELL[c, CELL_X1] = x1
            CELL[c, CELL_TA] = t_s
            CELL[c, CELL_TP] = t_s
            CELL[c, CELL_G] = _present(IS, F, CELL, c, m, p, x0, x1, t_s)
    derive_all(syn)


@numba.njit(cache=True)
def conductances_at(syn, t_s, out):
    """Every cell's presented conductance at ``t_s`` into ``out`` ``(rows, cols)``, S."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    m = IS[CI0 + D.CI_MODEL]
    cols = IS[SI_COLS]
    rows = IS[SI_ROWS]
    for r in range(out.shape[0]):
        for col in range(cols):
            c = col * rows + r
            p = _prow(PAR, c * IS[SI_PSTRIDE])
            x0, x1 = _now(F, CELL, c, m, p, t_s)
            out[r, col] = _present(IS, F, CELL, c, m, p, x0, x1, t_s)


@numba.njit(cache=True)
def replay_records(syn, rec):
    """Apply recorded pulse trains and leak intervals (``(k, N_REC)``), in order, to a fresh
    synapse state."""
    IS, F, CELL, PAR, W, WV, RR, REC, RNG, COLT = syn[:10]
    mask = np.zeros(IS[SI_ROWS], dtype=np.bool_)
    for k in range(rec.shape[0]):
        t = rec[k, REC_TIME]
        amp = rec[k, REC_AMPLITUDE]
        width = rec[k, REC_WIDTH]
        r = int(rec[k, REC_ROW])
        col = int(rec[k, REC_COL])
        pol = int(rec[k, REC_POLARITY])
        if pol == 0:  # an SNO gate leak interval, of one cell or (row -1) a whole column
            if r < 0:
                _leak_column(IS, F, CELL, PAR, W, WV, RR, col, t, width, amp, mask, True)
            else:
                _leak_cell(IS, F, CELL, PAR, W, WV, RR, r, col, t, width, amp)
        else:
            _train(
                IS,
                F,
                CELL,
                PAR,
                W,
                WV,
                RR,
                REC,
                RNG,
                r,
                col,
                t,
                int(rec[k, REC_COUNT]),
                pol,
                amp,
                width,
                int(rec[k, REC_PHASE]),
            )


@numba.njit(cache=True, inline="always")
def _adc(x, bits, full_scale):
    """A column output (weight units) through a ``bits``-bit ADC over ``[0, full_scale]``."""
    lsb = full_scale / (2.0**bits - 1.0)
    k = np.rint(x / lsb)
    k = 0.0 if k < 0.0 else (2.0**bits - 1.0 if k > 2.0**bits - 1.0 else k)
    return k * lsb


@numba.njit(cache=True)
def _device_read(si, sf, wv, rr, rng_states, ev_inp, lo, hi, out):
    """One read of the crossbar: the spiking rows' outputs ``out`` (weight units, summed by the
    caller) plus the card's read noise, through the ADC."""
    n_exc = out.size
    if si[SI_NOISY_READ] != 0:
        ref = 0.0
        if si[SI_MAPPING] == MAPPING_REFERENCE:
            var_ref = 0.0
            for q in range(lo, hi):
                var_ref += rr[ev_inp[q], 0]
            ref = math.sqrt(var_ref) * X.normal(rng_states, ST_READ)
        for j in range(n_exc):
            var = 0.0
            for q in range(lo, hi):
                var += wv[ev_inp[q], j]
            out[j] += math.sqrt(var) * X.normal(rng_states, ST_READ) - ref
    if si[SI_ADC_BITS] > 0:
        for j in range(n_exc):
            out[j] = _adc(out[j], si[SI_ADC_BITS], sf[SF_ADC_FULL_SCALE])

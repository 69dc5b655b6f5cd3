"""A cell array laid out as plain arrays, and per-cell operations that compiled code can call.

:class:`xbar.devices.CellArray` keeps a card's parameters by dotted path (scalars,
or per-cell arrays where a device-to-device spread applies) and advances whole
arrays at once.  Compiled callers (the synapse kernels that program one column of
a crossbar at a network's post spike) need the same physics one cell at a time,
without Python in the loop.  :func:`pack` lays a cell array out for them:

* ``params`` -- ``(n_cells, N_PARAMS)`` float64, each cell's own parameters in the
  per-model order of the ``SNO_*``, ``RRAM_*`` and ``SPIN_*`` index constants
  (spread parameters differ per cell, the others repeat the nominal value);
* ``nominal`` -- ``(N_PARAMS,)`` the card's nominal values (what a controller
  that knows only the card assumes, e.g. to invert the pulse response);
* ``state`` -- ``(n_cells, N_STATE)`` float64 (SNO: ``x_fast, x_slow``; RRAM:
  ``g``; spin: ``pos``);
* ``stuck`` -- ``(n_cells,)`` int8: 0 free, 1 stuck at the highest conductance,
  2 at the lowest;
* ``card_ints`` / ``card_floats`` -- card-wide values by the ``CI_*`` / ``CF_*``
  index constants (model, levels, positions, abrupt set; cycle and read noise,
  drift).

The ``cell_*`` functions are numba-compiled and call the scalar physics of
:mod:`xbar.devices.sno`, ``rram`` and ``spin`` -- the same functions the
vectorised kernels use -- so a packed cell and a :class:`CellArray` cell follow
one physics.  Random draws come from the :class:`numpy.random.Generator` objects
the caller passes (numba draws from them in place).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from xbar.devices import rram, sno, spin
from xbar.devices.cells import CellArray
from xbar.errors import CardError

MODEL_SNO, MODEL_RRAM, MODEL_SPIN = 0, 1, 2
MODEL_CODES = {"sno": MODEL_SNO, "rram": MODEL_RRAM, "spin": MODEL_SPIN}

# per-cell parameters of an SNO cell (the hold regime is the card's rest condition)
SNO_G0, SNO_AMP_FAST, SNO_AMP_SLOW = 0, 1, 2
SNO_HOLD_K_FAST, SNO_HOLD_K_SLOW, SNO_HOLD_T_FAST, SNO_HOLD_T_SLOW = 3, 4, 5, 6
SNO_K0_FAST, SNO_K0_SLOW, SNO_V_REF, SNO_V_SLOPE, SNO_K_LEAK = 7, 8, 9, 10, 11
# ... of an RRAM cell
RRAM_G_MIN, RRAM_G_MAX, RRAM_DG_POT, RRAM_DG_DEP, RRAM_NL_POT, RRAM_NL_DEP = 0, 1, 2, 3, 4, 5
RRAM_V_REF, RRAM_V_SLOPE, RRAM_WIDTH_REF, RRAM_V_SET, RRAM_RETENTION = 6, 7, 8, 9, 10
# ... of a spin cell
SPIN_G_P, SPIN_G_AP, SPIN_TAU0, SPIN_DELTA, SPIN_V_C = 0, 1, 2, 3, 4
N_PARAMS = 12

# state
SNO_X_FAST, SNO_X_SLOW = 0, 1
RRAM_G = 0
SPIN_POS = 0
N_STATE = 2

# card-wide integers and floats
CI_MODEL, CI_LEVELS, CI_POSITIONS, CI_ABRUPT, CI_VOLATILE, CI_HAS_LEAK = 0, 1, 2, 3, 4, 5
N_CI = 6
CF_CYCLE_NOISE, CF_READ_NOISE, CF_DRIFT_NU, CF_DRIFT_T0 = 0, 1, 2, 3
N_CF = 4

STUCK_NONE, STUCK_ON, STUCK_OFF = 0, 1, 2


def _param_paths(cells: CellArray) -> list[str]:
    card = cells.card
    if card.model == "sno":
        hold = card.sno.rest_condition
        if not hold:
            raise CardError(
                "names no rest condition: a synapse cell needs the regime it relaxes under "
                "between pulses (set sno.rest_condition, e.g. 'hold')",
                source=card.source or card.name,
                field="sno.rest_condition",
            )
        c = f"sno.conditions.{hold}."
        paths = [
            "sno.g_pristine_S",
            "sno.amp_fast",
            "sno.amp_slow",
            c + "k_fast_per_s",
            c + "k_slow_per_s",
            c + "target_fast",
            c + "target_slow",
            "sno.gate.k0_fast_per_s",
            "sno.gate.k0_slow_per_s",
            "sno.gate.v_ref_V",
            "sno.gate.v_slope_V",
            "sno.gate.k_leak_per_s",
        ]
    elif card.model == "rram":
        paths = [
            "rram.g_min_S",
            "rram.g_max_S",
            "rram.dg_pot_S",
            "rram.dg_dep_S",
            "rram.nl_pot",
            "rram.nl_dep",
            "rram.v_ref_V",
            "rram.v_slope_V",
            "rram.width_ref_s",
            "rram.v_set_V",
            "rram.retention_tau_s",
        ]
    else:
        paths = ["spin.g_p_S", "spin.g_ap_S", "spin.tau0_s", "spin.delta", "spin.v_c_V"]
    return paths


@dataclass(frozen=True)
class PackedCells:
    """A cell array as plain arrays (see the module notes); the arrays are mutable."""

    model: str
    params: np.ndarray
    nominal: np.ndarray
    state: np.ndarray
    stuck: np.ndarray
    card_ints: np.ndarray
    card_floats: np.ndarray

    @property
    def size(self) -> int:
        """Number of cells."""
        return int(self.params.shape[0])


def pack(cells: CellArray) -> PackedCells:
    """Lay ``cells`` out as plain arrays (flattened in C order; parameters copied).

    Raises
    ------
    CardError
        If the card has no pulse-driven operation, or (SNO) no rest condition.
    """
    cells.require_pulses()
    card = cells.card
    n = cells.size
    paths = _param_paths(cells)
    from xbar.devices.cards import parameter_table

    nominal_table = parameter_table(card)
    params = np.zeros((n, N_PARAMS))
    nominal = np.zeros(N_PARAMS)
    for k, path in enumerate(paths):
        params[:, k] = np.broadcast_to(np.asarray(cells.params[path], float), cells.shape).ravel()
        nominal[k] = nominal_table[path]
    state = np.zeros((n, N_STATE))
    if card.model == "sno":
        state[:, SNO_X_FAST] = cells.state["x_fast"].ravel()
        state[:, SNO_X_SLOW] = cells.state["x_slow"].ravel()
    elif card.model == "rram":
        state[:, RRAM_G] = cells.state["g"].ravel()
    else:
        state[:, SPIN_POS] = cells.state["pos"].ravel()
    stuck = np.zeros(n, dtype=np.int8)
    stuck[cells.stuck_on.ravel()] = STUCK_ON
    stuck[cells.stuck_off.ravel()] = STUCK_OFF
    v = card.variability
    ints = np.zeros(N_CI, dtype=np.int64)
    ints[CI_MODEL] = MODEL_CODES[card.model]
    ints[CI_LEVELS] = v.levels
    ints[CI_POSITIONS] = card.spin.positions if card.model == "spin" else 0
    ints[CI_ABRUPT] = int(card.model == "rram" and card.rram.abrupt_set)
    if card.model == "sno":
        volatile = True
        ints[CI_HAS_LEAK] = int(card.sno.gate.k_leak_per_s > 0)
    elif card.model == "rram":
        volatile = math.isfinite(card.rram.retention_tau_s)
    else:
        volatile = False
    ints[CI_VOLATILE] = int(volatile or v.drift_nu > 0)
    floats = np.zeros(N_CF)
    floats[CF_CYCLE_NOISE] = v.cycle_noise
    floats[CF_READ_NOISE] = v.read_noise
    floats[CF_DRIFT_NU] = v.drift_nu
    floats[CF_DRIFT_T0] = v.drift_t0_s
    return PackedCells(card.model, params, nominal, state, stuck, ints, floats)


# --------------------------------------------------------------------------- per-cell physics
#
# One cell is described by scalars: its model code ``m``, the card-wide integers it needs
# (``levels``, ``positions``, ``abrupt``), its parameter row ``p`` as a tuple of N_PARAMS
# floats, and its state ``x0, x1`` (SNO: x_fast, x_slow; RRAM: g; spin: pos).  These
# functions take and return scalars only (numba inlines them into the compiled callers at
# no cost); the exponentials that many cells share -- a hold interval, a pulse's per-pulse
# factor -- are computed by the caller (:func:`hold_rates`, :func:`pulse_factors`), which
# can compute each once.


@numba.njit(cache=True, inline="always")
def window(m, p):
    """``(g_min_S, g_max_S)`` of a cell."""
    if m == MODEL_SNO:
        g0 = p[SNO_G0]
        return g0 * (1.0 - p[SNO_AMP_FAST] - p[SNO_AMP_SLOW]), g0
    if m == MODEL_RRAM:
        return p[RRAM_G_MIN], p[RRAM_G_MAX]
    return p[SPIN_G_AP], p[SPIN_G_P]


@numba.njit(cache=True, inline="always")
def conductance(m, positions, p, x0, x1):
    """The conductance of state ``(x0, x1)`` (before levels, drift and faults), S."""
    if m == MODEL_SNO:
        return sno.conductance_cell(p[SNO_G0], p[SNO_AMP_FAST], p[SNO_AMP_SLOW], x0, x1)
    if m == MODEL_RRAM:
        return x0
    return spin.conductance_cell(p[SPIN_G_AP], p[SPIN_G_P], x0, positions)


@numba.njit(cache=True, inline="always")
def present(m, levels, positions, p, x0, x1, stuck, t_since_pulse_s, drift_nu, drift_t0_s):
    """The conductance a cell presents: levels, drift (kept in the window), faults (as
    :func:`xbar.devices.variability.present`), S."""
    if stuck == STUCK_NONE and levels == 0 and drift_nu <= 0.0:
        return conductance(m, positions, p, x0, x1)
    g_lo, g_hi = window(m, p)
    if stuck == STUCK_ON:
        return g_hi
    if stuck == STUCK_OFF:
        return g_lo
    g = rram.quantize_cell(conductance(m, positions, p, x0, x1), g_lo, g_hi, levels)
    if drift_nu > 0.0:
        g = max(g * (1.0 + t_since_pulse_s / drift_t0_s) ** (-drift_nu), g_lo)
    return g


@numba.njit(cache=True, inline="always")
def hold_rates(m, p):
    """The rates of the hold regime (between pulses): SNO the two reservoirs' rates under
    the card's rest condition, RRAM ``1/retention`` (0 when infinite), spin none."""
    if m == MODEL_SNO:
        return p[SNO_HOLD_K_FAST], p[SNO_HOLD_K_SLOW]
    if m == MODEL_RRAM:
        tau = p[RRAM_RETENTION]
        return (1.0 / tau if math.isfinite(tau) else 0.0), 0.0
    return 0.0, 0.0


@numba.njit(cache=True, inline="always")
def relax(m, p, x0, x1, f0, f1):
    """State after a hold interval whose decay factors are ``f0, f1 = exp(-k dt)`` of
    :func:`hold_rates`."""
    if m == MODEL_SNO:
        tf = p[SNO_HOLD_T_FAST]
        ts = p[SNO_HOLD_T_SLOW]
        return tf + (x0 - tf) * f0, ts + (x1 - ts) * f1
    if m == MODEL_RRAM:
        g_min = p[RRAM_G_MIN]
        return g_min + (x0 - g_min) * f0, x1
    return x0, x1


@numba.njit(cache=True, inline="always")
def pulse_factors(m, p, amplitude_V, width_s):
    """What one pulse of this amplitude and width does, per cell: SNO the two reservoirs'
    per-pulse factors ``q = exp(-k w)``; RRAM the pulse strength
    ``(w / w_ref) exp((|V| - v_ref) / v_slope)``; spin the switching probability."""
    if m == MODEL_SNO:
        f = sno.gate_field(amplitude_V, p[SNO_V_REF], p[SNO_V_SLOPE])
        return math.exp(-p[SNO_K0_FAST] * f * width_s), math.exp(-p[SNO_K0_SLOW] * f * width_s)
    if m == MODEL_RRAM:
        return rram.strength_cell(
            amplitude_V, width_s, p[RRAM_V_REF], p[RRAM_V_SLOPE], p[RRAM_WIDTH_REF]
        ), 0.0
    return spin.switching_probability_cell(
        amplitude_V, width_s, p[SPIN_TAU0], p[SPIN_DELTA], p[SPIN_V_C]
    ), 0.0


@numba.njit(cache=True, inline="always")
def pulse(m, levels, positions, abrupt, p, x0, x1, polarity, amplitude_V, q0, q1, noise, u):
    """State after one programming pulse with the factors ``q0, q1`` of
    :func:`pulse_factors` (``noise``: cycle-to-cycle factor; ``u``: a uniform draw for
    stochastic spin switching)."""
    if m == MODEL_SNO:
        return (
            sno.pulse_step_cell(x0, polarity, q0, noise),
            sno.pulse_step_cell(x1, polarity, q1, noise),
        )
    if m == MODEL_RRAM:
        return rram.pulse_strength_cell(
            x0,
            polarity,
            amplitude_V,
            q0,
            noise,
            p[RRAM_G_MIN],
            p[RRAM_G_MAX],
            p[RRAM_DG_POT],
            p[RRAM_DG_DEP],
            p[RRAM_NL_POT],
            p[RRAM_NL_DEP],
            p[RRAM_V_SET],
            abrupt,
            levels,
        ), x1
    prob = min(max(q0 * noise, 0.0), 1.0)
    return spin.pulse_cell(x0, polarity, prob, u, positions), x1


@numba.njit(cache=True, inline="always")
def sno_train(p, x0, x1, count, polarity, amplitude_V, width_s, q0, q1):
    """``count`` noiseless SNO gate pulses in closed form: each maps ``x -> t + (x - t) q``,
    so ``x_n = t + (x - t) q^n``; returns the state and the energy, which sums the
    geometric series of the conductances before each pulse, J."""
    target = 0.0 if polarity > 0 else 1.0
    sum_g = float(count)
    out0 = x0
    out1 = x1
    for k in range(2):
        q = q0 if k == 0 else q1
        x = x0 if k == 0 else x1
        amp = p[SNO_AMP_FAST] if k == 0 else p[SNO_AMP_SLOW]
        qn = q**count
        d = x - target
        one_minus_q = 1.0 - q
        geo = (1.0 - qn) / one_minus_q if one_minus_q > 1e-300 else float(count)
        sum_g -= amp * (count * target + d * geo)
        if k == 0:
            out0 = target + d * qn
        else:
            out1 = target + d * qn
    return out0, out1, amplitude_V * amplitude_V * width_s * p[SNO_G0] * sum_g


@numba.njit(cache=True, inline="always")
def nominal_step(m, positions, pn, x0, x1, polarity, amplitude_V, q0, q1):
    """Expected conductance change of one noiseless pulse of a *nominal* cell (parameters
    ``pn``, factors ``q0, q1`` of :func:`pulse_factors` at ``pn``) in state ``(x0, x1)``:
    what a controller that knows only the card predicts, S; 0 at the bound."""
    if m == MODEL_SPIN:
        last = positions - 1.0
        if (polarity > 0 and x0 >= last) or (polarity < 0 and x0 <= 0.0):
            return 0.0
        dg = (pn[SPIN_G_P] - pn[SPIN_G_AP]) / last
        return q0 * dg if polarity > 0 else -q0 * dg
    if m == MODEL_SNO:
        target = 0.0 if polarity > 0 else 1.0
        dxf = (target - x0) * (1.0 - q0)
        dxs = (target - x1) * (1.0 - q1)
        return -pn[SNO_G0] * (pn[SNO_AMP_FAST] * dxf + pn[SNO_AMP_SLOW] * dxs)
    g1 = rram.pulse_strength_cell(
        x0,
        polarity,
        amplitude_V,
        q0,
        1.0,
        pn[RRAM_G_MIN],
        pn[RRAM_G_MAX],
        pn[RRAM_DG_POT],
        pn[RRAM_DG_DEP],
        pn[RRAM_NL_POT],
        pn[RRAM_NL_DEP],
        pn[RRAM_V_SET],
        False,
        0,
    )
    return g1 - x0


@numba.njit(cache=True, inline="always")
def set_state(m, levels, positions, p, g_S):
    """The state whose conductance is nearest ``g_S`` (clipped to the window): SNO at
    equilibrium doping (both reservoirs alike), RRAM ``g_S``, spin the nearest position."""
    g_lo, g_hi = window(m, p)
    g = min(max(g_S, g_lo), g_hi)
    if m == MODEL_SNO:
        x = (1.0 - g / p[SNO_G0]) / (p[SNO_AMP_FAST] + p[SNO_AMP_SLOW])
        x = min(max(x, 0.0), 1.0)
        return x, x
    if m == MODEL_RRAM:
        return rram.quantize_cell(g, g_lo, g_hi, levels), 0.0
    last = positions - 1.0
    return min(max(np.rint((g - g_lo) / (g_hi - g_lo) * last), 0.0), last), 0.0


@numba.njit(cache=True, inline="always")
def leak_rate(p, bias_V):
    """Leak-regime rate of an SNO cell at gate bias ``bias_V``, 1/s."""
    return sno.leak_rate_per_s(bias_V, p[SNO_K_LEAK], p[SNO_V_REF], p[SNO_V_SLOPE])


@numba.njit(cache=True, inline="always")
def leak_bias(pn, rate_per_s):
    """The gate bias a controller sets for the leak rate ``rate_per_s`` (nominal card), V."""
    return sno.leak_bias_V(rate_per_s, pn[SNO_K_LEAK], pn[SNO_V_REF], pn[SNO_V_SLOPE])


@numba.njit(cache=True, inline="always")
def leak(p, x0, x1, g_base_S, keep):
    """SNO leak regime: both reservoirs relax toward the doping whose conductance is
    ``g_base_S`` (equilibrium, both alike) by the factor ``keep = exp(-rate * duration)``,
    so the conductance's distance from ``g_base_S`` shrinks by exactly ``keep``."""
    x_b = (1.0 - g_base_S / p[SNO_G0]) / (p[SNO_AMP_FAST] + p[SNO_AMP_SLOW])
    x_b = min(max(x_b, 0.0), 1.0)
    return x_b + (x0 - x_b) * keep, x_b + (x1 - x_b) * keep


@numba.njit(cache=True, inline="always")
def nominal_count(m, positions, pn, x0, x1, polarity, amplitude_V, q0, q1, lq0, lq1, dg_S):
    """Pulses of one polarity a *nominal* cell in state ``(x0, x1)`` needs for the conductance
    change ``dg_S`` (same sign as ``polarity``): the nominal pulse response inverted over the
    whole train, as a real number (``inf`` beyond what the train can reach).  ``q0, q1`` are
    the nominal :func:`pulse_factors`, ``lq0, lq1`` their logarithms (SNO).

    SNO: ``n`` pulses give ``dG(n) = A_f (1 - q_f^n) + A_s (1 - q_s^n)`` exactly, solved for
    ``n`` by Newton's method from below.  RRAM: the step's state dependence integrated as a
    continuum, ``n = (e^{nl x1} - e^{nl x0}) / (nl c)``.  Spin: the expected step is
    constant, ``n = dG / (P dG_position)``.
    """
    if dg_S == 0.0:
        return 0.0
    if m == MODEL_SPIN:
        step = nominal_step(m, positions, pn, x0, x1, polarity, amplitude_V, q0, q1)
        return dg_S / step if step * polarity > 0.0 else np.inf
    if m == MODEL_SNO:
        target = 0.0 if polarity > 0 else 1.0
        a_f = -pn[SNO_G0] * pn[SNO_AMP_FAST] * (target - x0)
        a_s = -pn[SNO_G0] * pn[SNO_AMP_SLOW] * (target - x1)
        reach = a_f + a_s
        if reach * polarity <= 0.0 or abs(dg_S) >= abs(reach) * (1.0 - 1e-12):
            return np.inf
        lf = lq0
        ls = lq1
        step1 = a_f * (1.0 - q0) + a_s * (1.0 - q1)
        n = dg_S / step1  # first-order guess: steps shrink, so it undershoots
        if n * max(-lf, -ls) < 1e-3:
            return n  # a small fraction of a saturation length: linear to 5e-4 (relative)
        for _ in range(30):
            ef = math.exp(n * lf)
            es = math.exp(n * ls)
            h = a_f * (1.0 - ef) + a_s * (1.0 - es) - dg_S
            dh = -a_f * lf * ef - a_s * ls * es
            if dh == 0.0:
                break
            dn = h / dh
            n -= dn
            if abs(dn) <= 1e-4 * max(1.0, n):
                break
        return max(n, 0.0)
    # RRAM: x = (g - g_min) / window; pot dx/dn = c e^{-nl x}, dep d(1-x)/dn = c e^{-nl (1-x)}
    w = pn[RRAM_G_MAX] - pn[RRAM_G_MIN]
    x = (x0 - pn[RRAM_G_MIN]) / w
    x_end = x + dg_S / w
    at_bound = x_end <= 0.0 or x_end >= 1.0
    x_end = min(max(x_end, 0.0), 1.0)
    if polarity > 0:
        c = q0 * pn[RRAM_DG_POT] / w
        nl = pn[RRAM_NL_POT]
        y0, y1 = x, x_end
    else:
        c = q0 * pn[RRAM_DG_DEP] / w
        nl = pn[RRAM_NL_DEP]
        y0, y1 = 1.0 - x, 1.0 - x_end
    if c <= 0.0:
        return np.inf
    if nl == 0.0:
        n = (y1 - y0) / c
    else:
        n = (math.exp(nl * y1) - math.exp(nl * y0)) / (nl * c)
    # a target on the window's bound within one step: one pulse, clipped there, reaches it
    return max(n, 1.0) if at_bound else n

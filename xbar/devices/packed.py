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
        paths = ["sno.g_pristine_S", "sno.amp_fast", "sno.amp_slow", c + "k_fast_per_s",
                 c + "k_slow_per_s", c + "target_fast", c + "target_slow",
                 "sno.gate.k0_fast_per_s", "sno.gate.k0_slow_per_s", "sno.gate.v_ref_V",
                 "sno.gate.v_slope_V", "sno.gate.k_leak_per_s"]
    elif card.model == "rram":
        paths = ["rram.g_min_S", "rram.g_max_S", "rram.dg_pot_S", "rram.dg_dep_S",
                 "rram.nl_pot", "rram.nl_dep", "rram.v_ref_V", "rram.v_slope_V",
                 "rram.width_ref_s", "rram.v_set_V", "rram.retention_tau_s"]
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


@numba.njit(cache=True)
def cell_window(ci, p):
    """``(g_min_S, g_max_S)`` of a cell with parameters ``p`` (one row of ``params``)."""
    m = ci[CI_MODEL]
    if m == MODEL_SNO:
        g0 = p[SNO_G0]
        return g0 * (1.0 - p[SNO_AMP_FAST] - p[SNO_AMP_SLOW]), g0
    if m == MODEL_RRAM:
        return p[RRAM_G_MIN], p[RRAM_G_MAX]
    return p[SPIN_G_AP], p[SPIN_G_P]


@numba.njit(cache=True)
def cell_conductance(ci, p, s):
    """The conductance of the cell's state ``s`` (before levels, drift and faults), S."""
    m = ci[CI_MODEL]
    if m == MODEL_SNO:
        return sno.conductance_cell(p[SNO_G0], p[SNO_AMP_FAST], p[SNO_AMP_SLOW],
                                    s[SNO_X_FAST], s[SNO_X_SLOW])
    if m == MODEL_RRAM:
        return s[RRAM_G]
    return spin.conductance_cell(p[SPIN_G_AP], p[SPIN_G_P], s[SPIN_POS], ci[CI_POSITIONS])


@numba.njit(cache=True)
def cell_present(ci, cf, p, s, stuck, t_since_pulse_s):
    """The conductance a cell presents: levels, drift (kept in the window), faults (as
    :func:`xbar.devices.variability.present`), S."""
    g_lo, g_hi = cell_window(ci, p)
    if stuck == STUCK_ON:
        return g_hi
    if stuck == STUCK_OFF:
        return g_lo
    g = rram.quantize_cell(cell_conductance(ci, p, s), g_lo, g_hi, ci[CI_LEVELS])
    if cf[CF_DRIFT_NU] > 0.0:
        g = max(g * (1.0 + t_since_pulse_s / cf[CF_DRIFT_T0]) ** (-cf[CF_DRIFT_NU]), g_lo)
    return g


@numba.njit(cache=True)
def cell_relax(ci, p, s, dt_s):
    """Relax the state ``s`` in place for ``dt_s`` under the hold regime (the card's rest)."""
    if dt_s <= 0.0:
        return
    m = ci[CI_MODEL]
    if m == MODEL_SNO:
        s[SNO_X_FAST] = sno.relax_cell(s[SNO_X_FAST], p[SNO_HOLD_T_FAST], p[SNO_HOLD_K_FAST], dt_s)
        s[SNO_X_SLOW] = sno.relax_cell(s[SNO_X_SLOW], p[SNO_HOLD_T_SLOW], p[SNO_HOLD_K_SLOW], dt_s)
    elif m == MODEL_RRAM:
        if math.isfinite(p[RRAM_RETENTION]):
            s[RRAM_G] = rram.relax_cell(s[RRAM_G], p[RRAM_G_MIN], p[RRAM_RETENTION], dt_s)


@numba.njit(cache=True)
def cell_pulse(ci, p, s, polarity, amplitude_V, width_s, noise, u):
    """One programming pulse on the state ``s`` in place (``noise``: cycle-to-cycle factor;
    ``u``: a uniform draw, used by stochastic spin switching)."""
    m = ci[CI_MODEL]
    if m == MODEL_SNO:
        f = sno.gate_field(amplitude_V, p[SNO_V_REF], p[SNO_V_SLOPE])
        s[SNO_X_FAST] = sno.pulse_cell(s[SNO_X_FAST], polarity, p[SNO_K0_FAST] * f, width_s, noise)
        s[SNO_X_SLOW] = sno.pulse_cell(s[SNO_X_SLOW], polarity, p[SNO_K0_SLOW] * f, width_s, noise)
    elif m == MODEL_RRAM:
        s[RRAM_G] = rram.pulse_cell(
            s[RRAM_G], polarity, amplitude_V, width_s, noise, p[RRAM_G_MIN], p[RRAM_G_MAX],
            p[RRAM_DG_POT], p[RRAM_DG_DEP], p[RRAM_NL_POT], p[RRAM_NL_DEP], p[RRAM_V_REF],
            p[RRAM_V_SLOPE], p[RRAM_WIDTH_REF], p[RRAM_V_SET], ci[CI_ABRUPT] != 0, ci[CI_LEVELS])
    else:
        prob = spin.switching_probability_cell(amplitude_V, width_s, p[SPIN_TAU0], p[SPIN_DELTA],
                                               p[SPIN_V_C])
        prob = min(max(prob * noise, 0.0), 1.0)
        s[SPIN_POS] = spin.pulse_cell(s[SPIN_POS], polarity, prob, u, ci[CI_POSITIONS])


@numba.njit(cache=True)
def cell_nominal_step(ci, nominal, s, polarity, amplitude_V, width_s):
    """Expected conductance change of one noiseless pulse of a *nominal* cell in state ``s``
    (what a controller that knows only the card predicts), S; 0 at the bound."""
    m = ci[CI_MODEL]
    if m == MODEL_SPIN:
        last = ci[CI_POSITIONS] - 1.0
        if (polarity > 0 and s[SPIN_POS] >= last) or (polarity < 0 and s[SPIN_POS] <= 0.0):
            return 0.0
        prob = spin.switching_probability_cell(amplitude_V, width_s, nominal[SPIN_TAU0],
                                               nominal[SPIN_DELTA], nominal[SPIN_V_C])
        dg = (nominal[SPIN_G_P] - nominal[SPIN_G_AP]) / last
        return prob * dg if polarity > 0 else -prob * dg
    tmp = np.empty(N_STATE)
    tmp[:] = s
    before = cell_conductance(ci, nominal, tmp)
    if m == MODEL_RRAM:
        tmp[RRAM_G] = rram.pulse_cell(
            tmp[RRAM_G], polarity, amplitude_V, width_s, 1.0, nominal[RRAM_G_MIN],
            nominal[RRAM_G_MAX], nominal[RRAM_DG_POT], nominal[RRAM_DG_DEP], nominal[RRAM_NL_POT],
            nominal[RRAM_NL_DEP], nominal[RRAM_V_REF], nominal[RRAM_V_SLOPE],
            nominal[RRAM_WIDTH_REF], nominal[RRAM_V_SET], ci[CI_ABRUPT] != 0, 0)
    else:
        cell_pulse(ci, nominal, tmp, polarity, amplitude_V, width_s, 1.0, 0.0)
    return cell_conductance(ci, nominal, tmp) - before


@numba.njit(cache=True)
def cell_set(ci, p, s, g_S):
    """Put the cell in the state whose conductance is nearest ``g_S`` (clipped to its window):
    SNO at equilibrium doping (both reservoirs alike), RRAM at ``g_S``, spin at the nearest
    wall position."""
    g_lo, g_hi = cell_window(ci, p)
    g = min(max(g_S, g_lo), g_hi)
    m = ci[CI_MODEL]
    if m == MODEL_SNO:
        x = (1.0 - g / p[SNO_G0]) / (p[SNO_AMP_FAST] + p[SNO_AMP_SLOW])
        x = min(max(x, 0.0), 1.0)
        s[SNO_X_FAST] = x
        s[SNO_X_SLOW] = x
    elif m == MODEL_RRAM:
        s[RRAM_G] = rram.quantize_cell(g, g_lo, g_hi, ci[CI_LEVELS])
    else:
        last = ci[CI_POSITIONS] - 1.0
        s[SPIN_POS] = min(max(np.rint((g - g_lo) / (g_hi - g_lo) * last), 0.0), last)


@numba.njit(cache=True)
def cell_leak(ci, p, s, g_base_S, rate_per_s, duration_s):
    """SNO leak regime: both reservoirs relax toward the doping whose conductance is
    ``g_base_S`` (equilibrium, both alike) at ``rate_per_s`` for ``duration_s``; the
    conductance's distance from ``g_base_S`` shrinks by ``exp(-rate * duration)`` exactly."""
    x_b = (1.0 - g_base_S / p[SNO_G0]) / (p[SNO_AMP_FAST] + p[SNO_AMP_SLOW])
    x_b = min(max(x_b, 0.0), 1.0)
    s[SNO_X_FAST] = sno.relax_cell(s[SNO_X_FAST], x_b, rate_per_s, duration_s)
    s[SNO_X_SLOW] = sno.relax_cell(s[SNO_X_SLOW], x_b, rate_per_s, duration_s)


@numba.njit(cache=True)
def leak_rate(ci, p, bias_V):
    """Leak-regime rate of an SNO cell at gate bias ``bias_V``, 1/s."""
    return sno.leak_rate_per_s(bias_V, p[SNO_K_LEAK], p[SNO_V_REF], p[SNO_V_SLOPE])


@numba.njit(cache=True)
def leak_bias(ci, nominal, rate_per_s):
    """The gate bias a controller sets for the leak rate ``rate_per_s`` (nominal card), V."""
    return sno.leak_bias_V(rate_per_s, nominal[SNO_K_LEAK], nominal[SNO_V_REF],
                           nominal[SNO_V_SLOPE])


@numba.njit(cache=True)
def cell_pulses(ci, cf, p, s, stuck, count, polarity, amplitude_V, width_s, rng_cycle,
                rng_switch):
    """Apply ``count`` pulses one by one (cycle noise and switching drawn per pulse); a stuck
    cell takes them without changing.  Returns the energy they dissipate in the cell,
    ``sum V^2 G width`` at the conductance before each pulse, J."""
    sigma = cf[CF_CYCLE_NOISE]
    spin_cell = ci[CI_MODEL] == MODEL_SPIN
    g_lo, g_hi = cell_window(ci, p)
    energy = 0.0
    for _ in range(count):
        if stuck == STUCK_ON:
            g = g_hi
        elif stuck == STUCK_OFF:
            g = g_lo
        else:
            g = cell_conductance(ci, p, s)
        energy += amplitude_V * amplitude_V * g * width_s
        noise = 1.0 + sigma * rng_cycle.standard_normal() if sigma > 0.0 else 1.0
        u = rng_switch.random() if spin_cell else 0.0
        if stuck == STUCK_NONE:
            cell_pulse(ci, p, s, polarity, amplitude_V, width_s, noise, u)
    return energy

"""A cell array laid out as plain arrays, and the per-cell physics compiled code calls.

:class:`xbar.devices.CellArray` keeps a card's parameters by dotted path (scalars,
or per-cell arrays where a device-to-device spread applies) and advances whole
arrays at once.  Compiled callers (the synapse kernels that program one column of
a crossbar at a network's post spike) need the same physics one cell at a time,
without Python in the loop.  :func:`pack` lays a cell array out for them
(:class:`PackedCells`):

* ``params`` -- each cell's own parameters, a record of :data:`PARAMS` (the fields each
  model takes are listed, with their card paths, in :data:`PARAM_PATHS`; spread parameters
  differ per cell, the others repeat the nominal value);
* ``nominal`` -- the card's nominal values, one :data:`PARAMS` record (what a controller
  that knows only the card assumes, e.g. to invert the pulse response);
* ``x0``, ``x1`` -- each cell's state (SNO: ``x_fast, x_slow``; RRAM: ``g``; spin: ``pos``);
* ``stuck`` -- 0 free, 1 stuck at the highest conductance, 2 at the lowest;
* ``card`` -- what the card says of every cell, one :data:`CARD` record (model, levels,
  positions, abrupt set; cycle and read noise, drift).

The per-cell functions below are numba-compiled and call the scalar physics of
:mod:`xbar.devices.sno`, ``rram`` and ``spin`` -- the same functions the vectorised
kernels use -- so a packed cell and a :class:`CellArray` cell follow one physics.  A cell
is described by scalars and its parameter record ``p``; adding a model is its fields in
:data:`PARAM_PATHS` and one branch in each function below.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from xbar.compiled import record_loader
from xbar.devices import rram, sno, spin
from xbar.devices.cells import CellArray
from xbar.errors import CardError

MODEL_SNO, MODEL_RRAM, MODEL_SPIN = 0, 1, 2
MODEL_CODES = {"sno": MODEL_SNO, "rram": MODEL_RRAM, "spin": MODEL_SPIN}

#: Each model's per-cell parameters: (field of :data:`PARAMS`, path in the card).  An SNO
#: cell's hold regime is the card's rest condition (``sno.conditions.<rest>.*``); its pulse
#: law per polarity (``up`` +1, ``down`` -1) is :func:`xbar.devices.sno.gate_law`'s, a card path
#: or a constant target.
PARAM_PATHS: dict[str, tuple[tuple[str, str], ...]] = {
    "sno": (
        ("sno_g0_S", "sno.g_pristine_S"),
        ("sno_amp_fast", "sno.amp_fast"),
        ("sno_amp_slow", "sno.amp_slow"),
        ("sno_hold_k_fast_per_s", "sno.conditions.{rest}.k_fast_per_s"),
        ("sno_hold_k_slow_per_s", "sno.conditions.{rest}.k_slow_per_s"),
        ("sno_hold_target_fast", "sno.conditions.{rest}.target_fast"),
        ("sno_hold_target_slow", "sno.conditions.{rest}.target_slow"),
        ("sno_up_k_fast_per_s", "{up.k_fast}"),
        ("sno_up_k_slow_per_s", "{up.k_slow}"),
        ("sno_up_target_fast", "{up.target_fast}"),
        ("sno_up_target_slow", "{up.target_slow}"),
        ("sno_down_k_fast_per_s", "{down.k_fast}"),
        ("sno_down_k_slow_per_s", "{down.k_slow}"),
        ("sno_down_target_fast", "{down.target_fast}"),
        ("sno_down_target_slow", "{down.target_slow}"),
        ("sno_v_ref_V", "sno.gate.v_ref_V"),
        ("sno_v_slope_V", "sno.gate.v_slope_V"),
        ("sno_k_leak_per_s", "sno.gate.k_leak_per_s"),
    ),
    "rram": (
        ("rram_g_min_S", "rram.g_min_S"),
        ("rram_g_max_S", "rram.g_max_S"),
        ("rram_dg_pot_S", "rram.dg_pot_S"),
        ("rram_dg_dep_S", "rram.dg_dep_S"),
        ("rram_nl_pot", "rram.nl_pot"),
        ("rram_nl_dep", "rram.nl_dep"),
        ("rram_v_ref_V", "rram.v_ref_V"),
        ("rram_v_slope_V", "rram.v_slope_V"),
        ("rram_width_ref_s", "rram.width_ref_s"),
        ("rram_v_set_V", "rram.v_set_V"),
        ("rram_retention_tau_s", "rram.retention_tau_s"),
    ),
    "spin": (
        ("spin_g_p_S", "spin.g_p_S"),
        ("spin_g_ap_S", "spin.g_ap_S"),
        ("spin_tau0_s", "spin.tau0_s"),
        ("spin_delta", "spin.delta"),
        ("spin_v_c_V", "spin.v_c_V"),
    ),
}

#: One cell's parameters: every model's fields (a cell uses its model's; the rest are 0).
PARAMS = np.dtype(
    [(name, np.float64) for paths in PARAM_PATHS.values() for name, _ in paths], align=True
)

#: One cell's parameters as plain values in compiled code, and their loader from a record.
CellParams, load_params = record_loader(PARAMS, "CellParams")

#: What a card says of all its cells: the model and its discrete options (levels, wall
#: positions, abrupt set), whether a cell relaxes between pulses (``volatile``) and has an SNO
#: leak regime, and the variability that acts per pulse or per read.
CARD = np.dtype(
    [
        ("model", np.int64),
        ("levels", np.int64),
        ("positions", np.int64),
        ("abrupt", np.bool_),
        ("volatile", np.bool_),
        ("has_leak", np.bool_),
        ("cycle_noise", np.float64),
        ("read_noise", np.float64),
        ("drift_nu", np.float64),
        ("drift_t0_s", np.float64),
    ],
    align=True,
)

STUCK_NONE, STUCK_ON, STUCK_OFF = 0, 1, 2


def _param_paths(cells: CellArray) -> tuple[tuple[str, str], ...]:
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
        law = sno.gate_law(card)
        out = []
        for f, path in PARAM_PATHS["sno"]:
            if path.startswith("{") and path != "{rest}":
                way, key = path[1:-1].split(".")
                out.append((f, law[way][key]))
            else:
                out.append((f, path.format(rest=hold)))
        return tuple(out)
    return PARAM_PATHS[card.model]


@dataclass(frozen=True)
class PackedCells:
    """A cell array as plain arrays (see the module notes); the arrays are mutable.

    Attributes
    ----------
    model
        The card's model name.
    params
        ``(n_cells,)`` :data:`PARAMS`: each cell's own parameters.
    nominal
        ``(1,)`` :data:`PARAMS`: the card's nominal values.
    x0, x1
        ``(n_cells,)`` state (SNO: ``x_fast``, ``x_slow``; RRAM: ``g`` and 0; spin: ``pos``
        and 0).
    stuck
        ``(n_cells,)`` int8: ``STUCK_NONE``, ``STUCK_ON`` or ``STUCK_OFF``.
    card
        ``(1,)`` :data:`CARD`.
    """

    model: str
    params: np.ndarray
    nominal: np.ndarray
    x0: np.ndarray
    x1: np.ndarray
    stuck: np.ndarray
    card: np.ndarray

    @property
    def size(self) -> int:
        """Number of cells."""
        return int(self.params.shape[0])


def pack(cells: CellArray) -> PackedCells:
    """Lay ``cells`` out as plain arrays (flattened in C order; parameters copied).

    Parameters
    ----------
    cells
        The cell array (its card must describe pulse-driven operation).

    Returns
    -------
    PackedCells

    Raises
    ------
    CardError
        If the card has no pulse-driven operation, or (SNO) no rest condition.
    """
    cells.require_pulses()
    card = cells.card
    n = cells.size
    from xbar.devices.cards import parameter_table

    nominal_table = parameter_table(card)
    params = np.zeros(n, dtype=PARAMS)
    nominal = np.zeros(1, dtype=PARAMS)
    for name, path in _param_paths(cells):
        if isinstance(path, str):
            value = cells.params[path]
            nominal[name] = nominal_table[path]
        else:  # a constant of the card's law (an SNO k0 gate's targets)
            value = nominal[name] = path
        params[name] = np.broadcast_to(np.asarray(value, float), cells.shape).ravel()
    x0 = np.zeros(n)
    x1 = np.zeros(n)
    if card.model == "sno":
        x0[:] = cells.state["x_fast"].ravel()
        x1[:] = cells.state["x_slow"].ravel()
    elif card.model == "rram":
        x0[:] = cells.state["g"].ravel()
    else:
        x0[:] = cells.state["pos"].ravel()
    stuck = np.zeros(n, dtype=np.int8)
    stuck[cells.stuck_on.ravel()] = STUCK_ON
    stuck[cells.stuck_off.ravel()] = STUCK_OFF
    v = card.variability
    if card.model == "sno":
        volatile = True
    elif card.model == "rram":
        volatile = math.isfinite(card.rram.retention_tau_s)
    else:
        volatile = False
    c = np.zeros(1, dtype=CARD)
    c["model"] = MODEL_CODES[card.model]
    c["levels"] = v.levels
    c["positions"] = card.spin.positions if card.model == "spin" else 0
    c["abrupt"] = card.model == "rram" and card.rram.abrupt_set
    c["volatile"] = volatile or v.drift_nu > 0
    c["has_leak"] = card.model == "sno" and card.sno.gate.k_leak_per_s > 0
    c["cycle_noise"] = v.cycle_noise
    c["read_noise"] = v.read_noise
    c["drift_nu"] = v.drift_nu
    c["drift_t0_s"] = v.drift_t0_s
    return PackedCells(card.model, params, nominal, x0, x1, stuck, c)


# --------------------------------------------------------------------------- per-cell physics
#
# One cell is described by scalars: its model code ``m``, the card-wide integers it needs
# (``levels``, ``positions``, ``abrupt``), its parameter record ``p`` (:data:`PARAMS`), and
# its state ``x0, x1`` (SNO: x_fast, x_slow; RRAM: g; spin: pos).  These functions return
# scalars (numba inlines them into the compiled callers at no cost); the exponentials that
# many cells share -- a hold interval, a pulse's per-pulse factor -- are computed by the
# caller (:func:`hold_rates`, :func:`pulse_factors`), which can compute each once.


@numba.njit(cache=True, inline="always")
def window(m, p):
    """``(g_min_S, g_max_S)`` of a cell."""
    if m == MODEL_SNO:
        g0 = p.sno_g0_S
        return g0 * (1.0 - p.sno_amp_fast - p.sno_amp_slow), g0
    if m == MODEL_RRAM:
        return p.rram_g_min_S, p.rram_g_max_S
    return p.spin_g_ap_S, p.spin_g_p_S


@numba.njit(cache=True, inline="always")
def conductance(m, positions, p, x0, x1):
    """The conductance of state ``(x0, x1)`` (before levels, drift and faults), S."""
    if m == MODEL_SNO:
        return sno.conductance_cell(p.sno_g0_S, p.sno_amp_fast, p.sno_amp_slow, x0, x1)
    if m == MODEL_RRAM:
        return x0
    return spin.conductance_cell(p.spin_g_ap_S, p.spin_g_p_S, x0, positions)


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
        return p.sno_hold_k_fast_per_s, p.sno_hold_k_slow_per_s
    if m == MODEL_RRAM:
        tau = p.rram_retention_tau_s
        return (1.0 / tau if math.isfinite(tau) else 0.0), 0.0
    return 0.0, 0.0


@numba.njit(cache=True, inline="always")
def relax(m, p, x0, x1, f0, f1):
    """State after a hold interval whose decay factors are ``f0, f1 = exp(-k dt)`` of
    :func:`hold_rates`."""
    if m == MODEL_SNO:
        tf = p.sno_hold_target_fast
        ts = p.sno_hold_target_slow
        return tf + (x0 - tf) * f0, ts + (x1 - ts) * f1
    if m == MODEL_RRAM:
        g_min = p.rram_g_min_S
        return g_min + (x0 - g_min) * f0, x1
    return x0, x1


@numba.njit(cache=True, inline="always")
def sno_law(p, polarity):
    """An SNO cell's pulse law for ``polarity``: the two reservoirs' rates at ``v_ref`` and
    their targets, ``(k_fast, k_slow, target_fast, target_slow)``."""
    if polarity > 0:
        return (
            p.sno_up_k_fast_per_s,
            p.sno_up_k_slow_per_s,
            p.sno_up_target_fast,
            p.sno_up_target_slow,
        )
    return (
        p.sno_down_k_fast_per_s,
        p.sno_down_k_slow_per_s,
        p.sno_down_target_fast,
        p.sno_down_target_slow,
    )


@numba.njit(cache=True, inline="always")
def pulse_factors(m, p, polarity, amplitude_V, width_s):
    """What one pulse of this polarity, amplitude and width does, per cell: SNO the two
    reservoirs' per-pulse factors ``q = exp(-k w)``; RRAM the pulse strength
    ``(w / w_ref) exp((|V| - v_ref) / v_slope)``; spin the switching probability."""
    if m == MODEL_SNO:
        f = sno.gate_field(amplitude_V, p.sno_v_ref_V, p.sno_v_slope_V)
        k_f, k_s, _, _ = sno_law(p, polarity)
        return math.exp(-k_f * f * width_s), math.exp(-k_s * f * width_s)
    if m == MODEL_RRAM:
        return rram.strength_cell(
            amplitude_V, width_s, p.rram_v_ref_V, p.rram_v_slope_V, p.rram_width_ref_s
        ), 0.0
    return spin.switching_probability_cell(
        amplitude_V, width_s, p.spin_tau0_s, p.spin_delta, p.spin_v_c_V
    ), 0.0


@numba.njit(cache=True, inline="always")
def pulse(m, levels, positions, abrupt, p, x0, x1, polarity, amplitude_V, q0, q1, noise, u):
    """State after one programming pulse with the factors ``q0, q1`` of
    :func:`pulse_factors` (``noise``: cycle-to-cycle factor; ``u``: a uniform draw for
    stochastic spin switching)."""
    if m == MODEL_SNO:
        _, _, t_f, t_s = sno_law(p, polarity)
        return (
            sno.pulse_step_cell(x0, t_f, q0, noise),
            sno.pulse_step_cell(x1, t_s, q1, noise),
        )
    if m == MODEL_RRAM:
        return rram.pulse_strength_cell(
            x0,
            polarity,
            amplitude_V,
            q0,
            noise,
            p.rram_g_min_S,
            p.rram_g_max_S,
            p.rram_dg_pot_S,
            p.rram_dg_dep_S,
            p.rram_nl_pot,
            p.rram_nl_dep,
            p.rram_v_set_V,
            abrupt,
            levels,
        ), x1
    prob = min(max(q0 * noise, 0.0), 1.0)
    return spin.pulse_cell(x0, polarity, prob, u, positions), x1


@numba.njit(cache=True, inline="always")
def sno_train_factors(p, count, polarity, q0, q1):
    """What ``count`` noiseless SNO pulses of factors ``q0, q1`` do to any state of a cell
    of parameters ``p`` (:func:`sno_train_apply`): each pulse maps ``x -> t + (x - t) q``, so
    the train keeps ``q^n`` of the distance to the target ``t`` and the conductances before
    its pulses sum a geometric series ``(1 - q^n) / (1 - q)``; returns ``(count, t_fast,
    q_fast^n, geo_fast, t_slow, q_slow^n, geo_slow)``.  A train of one count over many cells
    of one card computes these once."""
    _, _, t_f, t_s = sno_law(p, polarity)
    qn0 = q0**count
    u0 = 1.0 - q0
    geo0 = (1.0 - qn0) / u0 if u0 > 1e-300 else float(count)
    qn1 = q1**count
    u1 = 1.0 - q1
    geo1 = (1.0 - qn1) / u1 if u1 > 1e-300 else float(count)
    return count, t_f, qn0, geo0, t_s, qn1, geo1


@numba.njit(cache=True, inline="always")
def sno_train_apply(p, x0, x1, amplitude_V, width_s, F):
    """State ``(x0, x1)`` after the train of :func:`sno_train_factors` ``F``, and the train's
    energy ``sum V^2 G width`` at the conductance before each pulse, J."""
    count, t_f, qn0, geo0, t_s, qn1, geo1 = F
    d0 = x0 - t_f
    d1 = x1 - t_s
    sum_g = float(count)
    sum_g -= p.sno_amp_fast * (count * t_f + d0 * geo0)
    sum_g -= p.sno_amp_slow * (count * t_s + d1 * geo1)
    e = amplitude_V * amplitude_V * width_s * p.sno_g0_S * sum_g
    return t_f + d0 * qn0, t_s + d1 * qn1, e


@numba.njit(cache=True, inline="always")
def sno_train(p, x0, x1, count, polarity, amplitude_V, width_s, q0, q1):
    """``count`` noiseless SNO gate pulses in closed form (:func:`sno_train_factors`);
    returns the state and the energy, J."""
    F = sno_train_factors(p, count, polarity, q0, q1)
    return sno_train_apply(p, x0, x1, amplitude_V, width_s, F)


@numba.njit(cache=True, inline="always")
def set_state(m, levels, positions, p, g_S):
    """The state whose conductance is nearest ``g_S`` (clipped to the window): SNO the state a
    doping exposure of the pristine cell reaches (the doping pulses' law, as a continuous
    time: the fast reservoir fills first), RRAM ``g_S``, spin the nearest position."""
    g_lo, g_hi = window(m, p)
    g = min(max(g_S, g_lo), g_hi)
    if m == MODEL_SNO:
        k_f, k_s, t_f, t_s = sno_law(p, -1)
        a_f = p.sno_amp_fast * t_f
        a_s = p.sno_amp_slow * t_s
        d = 1.0 - g / p.sno_g0_S  # the relative drop to reach
        if d <= 0.0:
            return 0.0, 0.0
        if d >= (a_f + a_s) * (1.0 - 1e-12):
            return t_f, t_s
        # drop(t) = a_f (1 - e^{-k_f t}) + a_s (1 - e^{-k_s t}) is concave: Newton from t = 0
        # climbs to the root from below
        t = 0.0
        for _ in range(100):
            ef = math.exp(-k_f * t)
            es = math.exp(-k_s * t)
            h = a_f * (1.0 - ef) + a_s * (1.0 - es) - d
            dh = a_f * k_f * ef + a_s * k_s * es
            if dh <= 0.0:
                break
            dt = h / dh
            t -= dt
            if abs(dt) <= 1e-13 * t:
                break
        return t_f * (1.0 - math.exp(-k_f * t)), t_s * (1.0 - math.exp(-k_s * t))
    if m == MODEL_RRAM:
        return rram.quantize_cell(g, g_lo, g_hi, levels), 0.0
    last = positions - 1.0
    return min(max(np.rint((g - g_lo) / (g_hi - g_lo) * last), 0.0), last), 0.0


@numba.njit(cache=True, inline="always")
def leak_rate(p, bias_V):
    """Leak-regime rate of an SNO cell at gate bias ``bias_V``, 1/s."""
    return sno.leak_rate_per_s(bias_V, p.sno_k_leak_per_s, p.sno_v_ref_V, p.sno_v_slope_V)


@numba.njit(cache=True, inline="always")
def leak_bias(pn, rate_per_s):
    """The gate bias a controller sets for the leak rate ``rate_per_s`` (nominal card), V."""
    return sno.leak_bias_V(rate_per_s, pn.sno_k_leak_per_s, pn.sno_v_ref_V, pn.sno_v_slope_V)


@numba.njit(cache=True, inline="always")
def leak_target(p, g_base_S):
    """The doping an SNO cell's leak regime relaxes toward: equilibrium (both reservoirs
    alike) at the conductance ``g_base_S``, within ``[0, 1]``."""
    x_b = (1.0 - g_base_S / p.sno_g0_S) / (p.sno_amp_fast + p.sno_amp_slow)
    return min(max(x_b, 0.0), 1.0)


@numba.njit(cache=True, inline="always")
def leak(x_b, x0, x1, keep):
    """SNO leak regime: both reservoirs relax toward the doping ``x_b`` of
    :func:`leak_target` by the factor ``keep = exp(-rate * duration)``, so the conductance's
    distance from the target's shrinks by exactly ``keep``."""
    return x_b + (x0 - x_b) * keep, x_b + (x1 - x_b) * keep

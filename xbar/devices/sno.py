"""SmNiO3 (SNO) relaxation cell: two first-order dopant reservoirs.

State per cell: the doping ``x_fast`` (surface exchange) and ``x_slow`` (bulk
diffusion) of two reservoirs, each in [0, 1].  Under a condition ``c`` each
relaxes toward its target,

    dx/dt = k_c (x_c - x)   =>   x(t) = x_c + (x(0) - x_c) exp(-k_c t),

and the conductance is linear in the doping,

    G = g_pristine (1 - a_f x_fast - a_s x_slow).

So within one constant condition the response of a pristine cell,
``(G0 - G)/G0 = C - A1 exp(-k1 t) - A2 exp(-k2 t)``, is exactly the paper's
double exponential, with ``C = a_f x_f,c + a_s x_s,c``,
``A1 = a_f (x_f,c - x_f(0))`` and ``A2 = a_s (x_s,c - x_s(0))``.  Habituation
comes from dopant left over from earlier exposures (the slow reservoir empties
in air much more slowly than it fills in H2) and from saturation at full doping.

Gated operation (Supp. I): a pulse of polarity +1 undopes (conductance up), -1
dopes.  A card whose gate names a doping and an undoping condition (``[sno.gate]
dope``, ``undope``; a synapse derived from a film by :mod:`xbar.devices.derive`)
makes a pulse of width ``w`` that condition's exposure for ``w``: each reservoir
relaxes toward the condition's target at its rate times the field factor
``exp((|V| - v_ref)/v_slope)``.  A card with ``k0_fast_per_s``, ``k0_slow_per_s``
instead drives both reservoirs toward 0 (+1) or 1 (-1) at ``k0`` times the field
factor (:func:`gate_law`).

Leak regime (a synapse's forgetting, :func:`leak_rate_per_s`): the gate held at
a small bias ``V`` against the equilibrium of a baseline doping lets both
reservoirs relax toward that baseline at one rate
``k_leak sinh(V / v_slope) / sinh(v_ref / v_slope)`` -- the Butler-Volmer form,
zero at zero bias and the gate's exponential law at high bias.

The physics is written once, as scalar numba functions (``*_cell``), used by the
compiled synapse kernels directly and, through numba ufuncs, by the vectorised
functions below that :class:`xbar.devices.CellArray` calls.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar.devices.cards import Card
from xbar.devices.model import PulseStep, cell_ufunc
from xbar.errors import CardError

RESERVOIRS = ("fast", "slow")

# --------------------------------------------------------------------------- scalar physics


@numba.njit(cache=True, inline="always")
def conductance_cell(g0_S, amp_fast, amp_slow, x_fast, x_slow):
    """Conductance of one cell, S."""
    return g0_S * (1.0 - amp_fast * x_fast - amp_slow * x_slow)


@numba.njit(cache=True, inline="always")
def relax_cell(x, target, k_per_s, dt_s):
    """One reservoir after ``dt_s`` of first-order relaxation toward ``target`` (exact)."""
    return target + (x - target) * math.exp(-k_per_s * dt_s)


@numba.njit(cache=True, inline="always")
def gate_field(amplitude_V, v_ref_V, v_slope_V):
    """Rate factor ``exp((|V| - v_ref) / v_slope)`` of a gate pulse."""
    return math.exp((amplitude_V - v_ref_V) / v_slope_V)


@numba.njit(cache=True, inline="always")
def pulse_step_cell(x, target, q, noise):
    """One reservoir after one gate pulse of per-pulse factor ``q = exp(-k w)``: toward
    ``target`` by ``(1 - q)`` of the distance times ``noise``, clipped to [0, 1]."""
    x2 = x + (target - x) * (1.0 - q) * noise
    return 0.0 if x2 < 0.0 else (1.0 if x2 > 1.0 else x2)


@numba.njit(cache=True, inline="always")
def pulse_cell(x, target, k_per_s, width_s, noise):
    """One reservoir after one gate pulse toward ``target``, clipped to [0, 1].

    ``k_per_s`` is the reservoir's rate at this pulse's amplitude, ``noise`` the
    cycle-to-cycle factor multiplying the step.
    """
    return pulse_step_cell(x, target, math.exp(-k_per_s * width_s), noise)


@numba.njit(cache=True, inline="always")
def leak_rate_per_s(bias_V, k_leak_per_s, v_ref_V, v_slope_V):
    """Relaxation rate toward the baseline at gate bias ``bias_V`` (>= 0), 1/s."""
    return k_leak_per_s * math.sinh(bias_V / v_slope_V) / math.sinh(v_ref_V / v_slope_V)


@numba.njit(cache=True, inline="always")
def leak_bias_V(rate_per_s, k_leak_per_s, v_ref_V, v_slope_V):
    """The gate bias whose leak rate is ``rate_per_s`` (inverse of :func:`leak_rate_per_s`)."""
    return v_slope_V * math.asinh(rate_per_s / k_leak_per_s * math.sinh(v_ref_V / v_slope_V))


_relax_u = cell_ufunc(relax_cell, "f8(f8, f8, f8, f8)")
_pulse_u = cell_ufunc(pulse_cell, "f8(f8, f8, f8, f8, f8)")
_conductance_u = cell_ufunc(conductance_cell, "f8(f8, f8, f8, f8, f8)")
_field_u = cell_ufunc(gate_field, "f8(f8, f8, f8)")

#: One reservoir's exact first-order relaxation toward ``target`` over ``dt_s``, element-wise
#: (the law :func:`relax` applies; :mod:`xbar.devices.fit` fits with it).
relax_reservoir = _relax_u


# --------------------------------------------------------------------------- array interface


def conditions(card: Card) -> tuple[str, ...]:
    """Conditions a cell can relax under."""
    return tuple(card.sno.conditions)


def init_state(card: Card, p: dict, shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    """Initial reservoir doping."""
    return {
        f"x_{r}": np.broadcast_to(np.asarray(p[f"sno.initial_{r}"], float), shape).copy()
        for r in RESERVOIRS
    }


def window(card: Card, p: dict):
    """``(g_min_S, g_max_S)``: fully doped and pristine conductance."""
    g0 = p["sno.g_pristine_S"]
    return g0 * (1.0 - p["sno.amp_fast"] - p["sno.amp_slow"]), g0


def conductance(card: Card, p: dict, s: dict[str, np.ndarray]) -> np.ndarray:
    """Conductance of every cell, S."""
    return _conductance_u(
        p["sno.g_pristine_S"], p["sno.amp_fast"], p["sno.amp_slow"], s["x_fast"], s["x_slow"]
    )


def relax(card: Card, p: dict, s: dict, dt_s: float, condition: str) -> dict[str, np.ndarray]:
    """Advance every cell by ``dt_s`` under ``condition`` (exact, closed form)."""
    c = f"sno.conditions.{condition}."
    return {
        f"x_{r}": _relax_u(s[f"x_{r}"], p[c + f"target_{r}"], p[c + f"k_{r}_per_s"], dt_s)
        for r in RESERVOIRS
    }


def check_pulses(card: Card) -> None:
    """Raise if the card has no pulse-driven operation."""
    if card.sno.gate is None:
        raise CardError(
            "is missing: this card has no pulse-driven operation "
            "(add an [sno.gate] table, see sno_gated.toml)",
            source=card.source or card.name,
            field="sno.gate",
        )


def gate_law(card: Card) -> dict[str, dict[str, str | float]]:
    """Where a pulse of each polarity takes each reservoir: for ``"up"`` (+1, undoping) and
    ``"down"`` (-1, doping), ``{"k_<r>": path of its rate at v_ref, "target_<r>": path of its
    target, or the target itself}`` for both reservoirs ``r``.

    A gate naming conditions (``dope``, ``undope``) points at them; otherwise the rates are
    ``sno.gate.k0_<r>_per_s`` and the targets 0 (up) and 1 (down).
    """
    gate = card.sno.gate
    law: dict[str, dict[str, str | float]] = {}
    for way, name, target in (("up", gate.undope, 0.0), ("down", gate.dope, 1.0)):
        rule: dict[str, str | float] = {}
        for r in RESERVOIRS:
            if name:
                rule[f"k_{r}"] = f"sno.conditions.{name}.k_{r}_per_s"
                rule[f"target_{r}"] = f"sno.conditions.{name}.target_{r}"
            else:
                rule[f"k_{r}"] = f"sno.gate.k0_{r}_per_s"
                rule[f"target_{r}"] = target
        law[way] = rule
    return law


def _value(p: dict, path_or_value: str | float):
    return p[path_or_value] if isinstance(path_or_value, str) else path_or_value


def pulse(card: Card, p: dict, s: dict, step: PulseStep) -> dict[str, np.ndarray]:
    """Apply one gate pulse to the ``active`` cells."""
    field = _field_u(step.amplitude_V, p["sno.gate.v_ref_V"], p["sno.gate.v_slope_V"])
    law = gate_law(card)
    up = np.asarray(step.polarity) > 0
    out = {}
    for r in RESERVOIRS:
        x = s[f"x_{r}"]
        k = np.where(up, _value(p, law["up"][f"k_{r}"]), _value(p, law["down"][f"k_{r}"]))
        target = np.where(
            up, _value(p, law["up"][f"target_{r}"]), _value(p, law["down"][f"target_{r}"])
        )
        x_new = _pulse_u(x, target, k * field, step.width_s, step.noise)
        out[f"x_{r}"] = np.where(step.active, x_new, x)
    return out

"""Filamentary RRAM cell: non-volatile, bounded window, nonlinear asymmetric steps.

State per cell: the conductance ``g``.  One pulse of polarity ``+1`` (set,
potentiation) or ``-1`` (reset, depression) changes it by

    s = (w / w_ref) exp((|V| - v_ref) / v_slope)
    dG+ = s dg_pot exp(-nl_pot x),      dG- = -s dg_dep exp(-nl_dep (1 - x)),

with ``x = (G - G_min) / (G_max - G_min)``; the step shrinks as the cell nears
the bound it is driven to (state dependence), the two directions have their own
size and nonlinearity (asymmetry); cycle-to-cycle noise scales the gradual step.
With ``abrupt_set`` a potentiating pulse of ``|V| >= v_set`` jumps to ``G_max``.
With finite ``levels`` the programmed conductance is rounded to the level grid
after every pulse, so a step smaller than half a level is lost.  Retention: between pulses
``G -> G_min + (G - G_min) exp(-dt / tau_ret)``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar.devices.cards import Card
from xbar.devices.model import PulseStep, cell_ufunc

# --------------------------------------------------------------------------- scalar physics


@numba.njit(cache=True, inline="always")
def quantize_cell(g_S, g_min_S, g_max_S, levels):
    """``g_S`` rounded to ``levels`` evenly spaced values in the window (0: unchanged)."""
    if levels == 0:
        return g_S
    step = (g_max_S - g_min_S) / (levels - 1)
    k = np.rint((g_S - g_min_S) / step)
    k = 0.0 if k < 0.0 else (levels - 1.0 if k > levels - 1.0 else k)
    return g_min_S + k * step


@numba.njit(cache=True, inline="always")
def strength_cell(amplitude_V, width_s, v_ref_V, v_slope_V, width_ref_s):
    """Pulse strength ``(w / w_ref) exp((|V| - v_ref) / v_slope)``."""
    return (width_s / width_ref_s) * math.exp((amplitude_V - v_ref_V) / v_slope_V)


@numba.njit(cache=True, inline="always")
def pulse_strength_cell(
    g,
    polarity,
    amplitude_V,
    strength,
    noise,
    g_min_S,
    g_max_S,
    dg_pot_S,
    dg_dep_S,
    nl_pot,
    nl_dep,
    v_set_V,
    abrupt_set,
    levels,
):
    """Conductance after one pulse of the given strength (state-dependent step, bounds,
    abrupt set, levels); ``noise`` multiplies the gradual step."""
    x = (g - g_min_S) / (g_max_S - g_min_S)
    if polarity > 0:
        step = strength * dg_pot_S * math.exp(-nl_pot * x)
    else:
        step = -strength * dg_dep_S * math.exp(-nl_dep * (1.0 - x))
    g_new = g + step * noise
    g_new = g_min_S if g_new < g_min_S else (g_max_S if g_new > g_max_S else g_new)
    if abrupt_set and polarity > 0 and amplitude_V >= v_set_V:
        g_new = g_max_S
    # finite levels: the programmed state itself is discrete, sub-level steps are lost
    return quantize_cell(g_new, g_min_S, g_max_S, levels)


@numba.njit(cache=True, inline="always")
def relax_cell(g, g_min_S, retention_tau_s, dt_s):
    """Retention loss over ``dt_s`` toward ``g_min_S``."""
    return g_min_S + (g - g_min_S) * math.exp(-dt_s / retention_tau_s)


_strength_u = cell_ufunc(strength_cell, "f8(f8, f8, f8, f8, f8)")
_pulse_u = cell_ufunc(
    pulse_strength_cell, "f8(f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, b1, i8)"
)
_relax_u = cell_ufunc(relax_cell, "f8(f8, f8, f8, f8)")


# --------------------------------------------------------------------------- array interface


def conditions(card: Card) -> tuple[str, ...]:
    """A non-volatile cell only rests."""
    return ("rest",)


def init_state(card: Card, p: dict, shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    """Initial conductance (``g_initial_S``, or ``g_min_S`` when 0)."""
    g0 = p["rram.g_min_S"] if card.rram.g_initial_S == 0 else p["rram.g_initial_S"]
    g0 = np.clip(g0, p["rram.g_min_S"], p["rram.g_max_S"])
    return {"g": np.broadcast_to(np.asarray(g0, float), shape).copy()}


def window(card: Card, p: dict):
    """``(g_min_S, g_max_S)``."""
    return p["rram.g_min_S"], p["rram.g_max_S"]


def conductance(card: Card, p: dict, s: dict[str, np.ndarray]) -> np.ndarray:
    """Conductance of every cell, S."""
    return s["g"]


def relax(card: Card, p: dict, s: dict, dt_s: float, condition: str) -> dict[str, np.ndarray]:
    """Retention loss over ``dt_s`` (no change with an infinite retention time)."""
    return {"g": _relax_u(s["g"], p["rram.g_min_S"], p["rram.retention_tau_s"], dt_s)}


def pulse(card: Card, p: dict, s: dict, step: PulseStep) -> dict[str, np.ndarray]:
    """Apply one programming pulse to the ``active`` cells."""
    g = s["g"]
    q = card.rram
    strength = _strength_u(
        step.amplitude_V,
        step.width_s,
        p["rram.v_ref_V"],
        p["rram.v_slope_V"],
        p["rram.width_ref_s"],
    )
    g_new = _pulse_u(
        g,
        step.polarity,
        step.amplitude_V,
        strength,
        step.noise,
        p["rram.g_min_S"],
        p["rram.g_max_S"],
        p["rram.dg_pot_S"],
        p["rram.dg_dep_S"],
        p["rram.nl_pot"],
        p["rram.nl_dep"],
        p["rram.v_set_V"],
        bool(q.abrupt_set),
        int(card.variability.levels),
    )
    return {"g": np.where(step.active, g_new, g)}

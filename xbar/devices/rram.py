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

import numpy as np

from xbar.devices.cards import Card
from xbar.devices.variability import quantize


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
    g_min = p["rram.g_min_S"]
    return {"g": g_min + (s["g"] - g_min) * np.exp(-dt_s / p["rram.retention_tau_s"])}


def check_pulses(card: Card) -> None:
    """RRAM cells always take pulses."""


def pulse(
    card: Card,
    p: dict,
    s: dict,
    *,
    active: np.ndarray,
    polarity: np.ndarray,
    amplitude_V: np.ndarray,
    width_s: np.ndarray,
    noise,
    rng: np.random.Generator,
) -> dict[str, np.ndarray]:
    """Apply one programming pulse to the ``active`` cells."""
    g_min, g_max = p["rram.g_min_S"], p["rram.g_max_S"]
    g = s["g"]
    x = (g - g_min) / (g_max - g_min)
    strength = (width_s / p["rram.width_ref_s"]) * np.exp(
        (amplitude_V - p["rram.v_ref_V"]) / p["rram.v_slope_V"]
    )
    up = strength * p["rram.dg_pot_S"] * np.exp(-p["rram.nl_pot"] * x)
    down = -strength * p["rram.dg_dep_S"] * np.exp(-p["rram.nl_dep"] * (1.0 - x))
    g_new = np.clip(g + np.where(polarity > 0, up, down) * noise, g_min, g_max)
    if card.rram.abrupt_set:
        set_now = (polarity > 0) & (amplitude_V >= p["rram.v_set_V"])
        g_new = np.where(set_now, g_max, g_new)
    # finite levels: the programmed state itself is discrete, sub-level steps are lost
    g_new = quantize(g_new, g_min, g_max, card.variability.levels)
    return {"g": np.where(active, g_new, g)}

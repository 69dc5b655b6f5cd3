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

Gated operation (Supp. I): a pulse drives both reservoirs toward 0 (polarity
+1, conductance up) or 1 (polarity -1) at ``k0 exp((|V| - v_ref)/v_slope)``
for the pulse width.  All functions are pure and vectorised over the cells.
"""

from __future__ import annotations

import numpy as np

from xbar.devices.cards import Card
from xbar.errors import CardError

RESERVOIRS = ("fast", "slow")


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
    return p["sno.g_pristine_S"] * (
        1.0 - p["sno.amp_fast"] * s["x_fast"] - p["sno.amp_slow"] * s["x_slow"]
    )


def relax(card: Card, p: dict, s: dict, dt_s: float, condition: str) -> dict[str, np.ndarray]:
    """Advance every cell by ``dt_s`` under ``condition`` (exact, closed form)."""
    c = f"sno.conditions.{condition}."
    out = {}
    for r in RESERVOIRS:
        target = p[c + f"target_{r}"]
        decay = np.exp(-p[c + f"k_{r}_per_s"] * dt_s)
        out[f"x_{r}"] = target + (s[f"x_{r}"] - target) * decay
    return out


def check_pulses(card: Card) -> None:
    """Raise if the card has no pulse-driven operation."""
    if card.sno.gate is None:
        raise CardError(
            "is missing: this card has no pulse-driven operation "
            "(add an [sno.gate] table, see sno_gated.toml)",
            source=card.source or card.name,
            field="sno.gate",
        )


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
    """Apply one gate pulse to the ``active`` cells."""
    target = np.where(polarity > 0, 0.0, 1.0)
    field = np.exp((amplitude_V - p["sno.gate.v_ref_V"]) / p["sno.gate.v_slope_V"])
    out = {}
    for r in RESERVOIRS:
        x = s[f"x_{r}"]
        k = p[f"sno.gate.k0_{r}_per_s"] * field
        step = (target - x) * (1.0 - np.exp(-k * width_s)) * noise
        out[f"x_{r}"] = np.where(active, np.clip(x + step, 0.0, 1.0), x)
    return out

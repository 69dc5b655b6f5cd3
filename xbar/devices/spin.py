"""Spin cells: domain-wall MTJ with discrete wall positions, or a binary stochastic MTJ.

State per cell: the wall position ``pos`` in ``0 .. positions-1`` (0 is fully
antiparallel).  The conductance is the parallel combination of the two domains,
``G = G_AP + (G_P - G_AP) pos / (positions - 1)``.  A pulse of width ``w`` and
amplitude ``V`` moves the wall one position in its polarity's direction with
probability ``P = 1 - exp(-w / tau)``, ``tau = tau0 exp(delta (1 - |V| / V_c))``
(thermally activated depinning); the wall stops at the ends.  A binary MTJ is
the two-position case.  The state is non-volatile.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar.devices.cards import Card
from xbar.devices.model import PulseStep, cell_ufunc

# --------------------------------------------------------------------------- scalar physics


@numba.njit(cache=True, inline="always")
def switching_probability_cell(amplitude_V, width_s, tau0_s, delta, v_c_V):
    """Probability that one pulse moves the wall by one position."""
    tau = tau0_s * math.exp(delta * (1.0 - amplitude_V / v_c_V))
    return -math.expm1(-width_s / tau)


@numba.njit(cache=True, inline="always")
def pulse_cell(pos, polarity, prob, u, positions):
    """Wall position after one pulse that moves it with probability ``prob`` (``u`` uniform)."""
    if u < prob:
        pos = pos + (1.0 if polarity > 0 else -1.0)
    return 0.0 if pos < 0.0 else (positions - 1.0 if pos > positions - 1.0 else pos)


@numba.njit(cache=True, inline="always")
def conductance_cell(g_ap_S, g_p_S, pos, positions):
    """Conductance of one cell at wall position ``pos``, S."""
    return g_ap_S + (g_p_S - g_ap_S) * pos / (positions - 1)


_probability_u = cell_ufunc(switching_probability_cell, "f8(f8, f8, f8, f8, f8)")
_pulse_u = cell_ufunc(pulse_cell, "f8(f8, f8, f8, f8, i8)")
_conductance_u = cell_ufunc(conductance_cell, "f8(f8, f8, f8, i8)")


# --------------------------------------------------------------------------- array interface


def conditions(card: Card) -> tuple[str, ...]:
    """A non-volatile cell only rests."""
    return ("rest",)


def init_state(card: Card, p: dict, shape: tuple[int, ...]) -> dict[str, np.ndarray]:
    """Initial wall position."""
    return {"pos": np.full(shape, float(card.spin.initial_position))}


def window(card: Card, p: dict):
    """``(g_min_S, g_max_S) = (G_AP, G_P)``."""
    return p["spin.g_ap_S"], p["spin.g_p_S"]


def conductance(card: Card, p: dict, s: dict[str, np.ndarray]) -> np.ndarray:
    """Conductance of every cell, S."""
    return _conductance_u(p["spin.g_ap_S"], p["spin.g_p_S"], s["pos"], card.spin.positions)


def relax(card: Card, p: dict, s: dict, dt_s: float, condition: str) -> dict[str, np.ndarray]:
    """Non-volatile: nothing changes at rest."""
    return dict(s)


def switching_probability(p: dict, amplitude_V, width_s) -> np.ndarray:
    """Probability that one pulse moves the wall by one position."""
    return _probability_u(amplitude_V, width_s, p["spin.tau0_s"], p["spin.delta"], p["spin.v_c_V"])


def pulse(card: Card, p: dict, s: dict, step: PulseStep) -> dict[str, np.ndarray]:
    """Apply one pulse; each active cell steps with its switching probability."""
    prob = switching_probability(p, step.amplitude_V, step.width_s) * step.noise
    prob = np.clip(prob, 0.0, 1.0)
    u = step.rng.random(s["pos"].shape)
    pos = s["pos"]
    moved = _pulse_u(pos, step.polarity, prob, u, card.spin.positions)
    return {"pos": np.where(step.active, moved, pos)}

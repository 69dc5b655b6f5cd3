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

import numpy as np

from xbar.devices.cards import Card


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
    g_ap, g_p = p["spin.g_ap_S"], p["spin.g_p_S"]
    return g_ap + (g_p - g_ap) * s["pos"] / (card.spin.positions - 1)


def relax(card: Card, p: dict, s: dict, dt_s: float, condition: str) -> dict[str, np.ndarray]:
    """Non-volatile: nothing changes at rest."""
    return dict(s)


def check_pulses(card: Card) -> None:
    """Spin cells always take pulses."""


def switching_probability(p: dict, amplitude_V, width_s) -> np.ndarray:
    """Probability that one pulse moves the wall by one position."""
    tau = p["spin.tau0_s"] * np.exp(p["spin.delta"] * (1.0 - amplitude_V / p["spin.v_c_V"]))
    return -np.expm1(-width_s / tau)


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
    """Apply one pulse; each active cell steps with its switching probability."""
    prob = np.clip(switching_probability(p, amplitude_V, width_s) * noise, 0.0, 1.0)
    moved = rng.random(s["pos"].shape) < prob
    step = np.where(active & moved, np.sign(polarity), 0.0)
    return {"pos": np.clip(s["pos"] + step, 0, card.spin.positions - 1)}

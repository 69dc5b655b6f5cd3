"""Variability shared by every device model: one mechanism, driven by card fields.

* device-to-device spread of any numeric card parameter, drawn once when a
  cell array is built (:func:`sample_parameters`);
* stuck-at-on / stuck-at-off faults, drawn once (:func:`sample_faults`);
* cycle-to-cycle noise: each pulse's state change is multiplied by
  ``1 + cycle_noise * z`` (:func:`pulse_noise`);
* finite levels, drift and faults shape the conductance a cell presents
  (:func:`present`); read noise is added at each read (:func:`read_noise`).

Every draw takes an explicit :class:`numpy.random.Generator`.  A zero sigma or
fraction draws nothing, so it reproduces the nominal device exactly.
"""

from __future__ import annotations

import math

import numpy as np

from xbar.devices.cards import Card, parameter_rule, parameter_table

Params = dict[str, "float | np.ndarray"]


def sample_parameters(card: Card, shape: tuple[int, ...], *, rng: np.random.Generator) -> Params:
    """Every numeric parameter of ``card``, by dotted path; spread ones as per-cell arrays.

    Parameters
    ----------
    card
        A validated card.
    shape
        Shape of the cell array.
    rng
        The random generator (used only for parameters with ``sigma > 0``).

    Returns
    -------
    dict
        ``path -> float`` for nominal parameters, ``path -> ndarray of shape`` for spread ones,
        clipped into the parameter's allowed range.
    """
    params: Params = dict(parameter_table(card))
    for path in sorted(card.variability.spread):
        spread = card.variability.spread[path]
        if spread.sigma == 0:
            continue
        nominal = params[path]
        if spread.distribution == "normal":
            value = nominal * (1.0 + spread.sigma * rng.standard_normal(shape))
        elif spread.distribution == "lognormal":
            value = nominal * np.exp(spread.sigma * rng.standard_normal(shape))
        else:
            half = math.sqrt(3.0) * spread.sigma
            value = nominal * (1.0 + rng.uniform(-half, half, shape))
        params[path] = _clip_to_rule(value, *parameter_rule(card, path))
    return params


def _clip_to_rule(value: np.ndarray, rule, allow_inf: bool) -> np.ndarray:
    if rule is None:
        return value
    lo, hi = rule.lo, rule.hi
    if lo is not None:
        floor = np.nextafter(lo, np.inf) if rule.lo_open else lo
        value = np.maximum(value, floor)
    if hi is not None:
        ceil = np.nextafter(hi, -np.inf) if rule.hi_open else hi
        value = np.minimum(value, ceil)
    return value


def sample_faults(
    card: Card, shape: tuple[int, ...], *, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Masks of cells stuck at the highest and at the lowest conductance."""
    v = card.variability
    if v.stuck_on_fraction == 0 and v.stuck_off_fraction == 0:
        none = np.zeros(shape, dtype=bool)
        return none, none.copy()
    u = rng.random(shape)
    stuck_on = u < v.stuck_on_fraction
    stuck_off = (u >= v.stuck_on_fraction) & (u < v.stuck_on_fraction + v.stuck_off_fraction)
    return stuck_on, stuck_off


def pulse_noise(card: Card, shape: tuple[int, ...], *, rng: np.random.Generator):
    """Factor ``1 + cycle_noise * z`` multiplying one pulse's state change (1.0 when off)."""
    sigma = card.variability.cycle_noise
    if sigma == 0:
        return 1.0
    return 1.0 + sigma * rng.standard_normal(shape)


def quantize(g_S: np.ndarray, g_min_S, g_max_S, levels: int) -> np.ndarray:
    """Round conductances to ``levels`` evenly spaced values in ``[g_min_S, g_max_S]``."""
    if levels == 0:
        return g_S
    step = (g_max_S - g_min_S) / (levels - 1)
    k = np.clip(np.rint((g_S - g_min_S) / step), 0, levels - 1)
    return g_min_S + k * step


def present(
    card: Card,
    g_S: np.ndarray,
    *,
    g_min_S,
    g_max_S,
    t_since_pulse_s: np.ndarray,
    stuck_on: np.ndarray,
    stuck_off: np.ndarray,
) -> np.ndarray:
    """The conductance a cell presents: levels, then drift, then stuck-at faults."""
    v = card.variability
    g = quantize(g_S, g_min_S, g_max_S, v.levels)
    if v.drift_nu:
        g = g * (1.0 + t_since_pulse_s / v.drift_t0_s) ** (-v.drift_nu)
    if stuck_on.any() or stuck_off.any():
        g = np.where(stuck_on, g_max_S, np.where(stuck_off, g_min_S, g))
    return g


def read_noise(card: Card, g_S: np.ndarray, *, rng: np.random.Generator) -> np.ndarray:
    """One noisy read of conductances ``g_S`` (unchanged when read_noise is 0)."""
    sigma = card.variability.read_noise
    if sigma == 0:
        return g_S
    return np.maximum(g_S * (1.0 + sigma * rng.standard_normal(np.shape(g_S))), 0.0)

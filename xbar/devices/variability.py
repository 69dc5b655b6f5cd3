"""Variability shared by every device model: one mechanism, driven by card fields.

* device-to-device spread of any numeric card parameter, drawn once when a
  cell array is built (:func:`sample_parameters`);
* stuck-at-on / stuck-at-off faults, drawn once (:func:`sample_faults`);
* cycle-to-cycle noise: each pulse's state change is multiplied by
  ``1 + cycle_noise * z`` (:func:`pulse_noise`);
* finite levels, drift and faults shape the conductance a cell presents
  (:func:`present`); read noise is added at each read (:func:`read_noise`).

Every draw comes from an explicit :class:`numpy.random.Generator`.  A cell array
splits its generator into independent streams, one per purpose (:class:`Streams`),
so switching one effect on never changes the draws of another: adding stuck
cells leaves the other cells' trajectories as they were, an extra read does not
change later pulses, a spread on one parameter does not change another's.  A
zero sigma or fraction draws nothing, so it reproduces the nominal device exactly.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from xbar.devices.cards import Card, parameter_rule, parameter_table
from xbar.errors import CardError

#: Draws outside a parameter's allowed range are redrawn at most this many times.
MAX_REDRAWS = 100


@dataclass(frozen=True)
class Streams:
    """Independent random streams of one cell array, all derived from one generator.

    ``parameters`` seeds one stream per spread parameter path; the others serve
    stuck-at faults, cycle-to-cycle pulse noise, stochastic switching and reads.
    """

    parameters_seed: int
    faults: np.random.Generator
    cycle: np.random.Generator
    switching: np.random.Generator
    read: np.random.Generator

    @classmethod
    def from_generator(cls, rng: np.random.Generator) -> Streams:
        """Split ``rng`` into the streams (deterministically)."""
        seed_rng, faults, cycle, switching, read = rng.spawn(5)
        return cls(int(seed_rng.integers(2**63)), faults, cycle, switching, read)

    def for_parameter(self, path: str) -> np.random.Generator:
        """The stream of one parameter's device-to-device draws."""
        return np.random.default_rng([self.parameters_seed, zlib.crc32(path.encode())])


Params = dict[str, "float | np.ndarray"]


def sample_parameters(card: Card, shape: tuple[int, ...], *, streams: Streams) -> Params:
    """Every numeric parameter of ``card``, by dotted path; spread ones as per-cell arrays.

    Parameters
    ----------
    card
        A validated card.
    shape
        Shape of the cell array.
    streams
        The array's random streams (each spread parameter draws from its own).

    Returns
    -------
    dict
        ``path -> float`` for nominal parameters, ``path -> ndarray of shape`` for spread ones.

    Notes
    -----
    ``sigma`` is relative to the nominal value.  The distribution is truncated to
    the parameter's allowed range: draws outside it are redrawn (a rate stays
    > 0, a fraction in [0, 1]), so no cell gets an unphysical value.
    """
    params: Params = dict(parameter_table(card))
    for path in sorted(card.variability.spread):
        spread = card.variability.spread[path]
        if spread.sigma == 0:
            continue
        rule, _ = parameter_rule(card, path)
        rng = streams.for_parameter(path)
        value = _draw(params[path], spread, shape, rng)
        for _ in range(MAX_REDRAWS):
            bad = ~_admitted(value, rule)
            if not bad.any():
                break
            value[bad] = _draw(params[path], spread, (int(bad.sum()),), rng)
        else:
            raise CardError(
                f"sigma = {spread.sigma:g} puts too many draws outside the allowed range "
                f"({rule.describe()}); reduce it",
                source=card.source or card.name,
                field=f"variability.spread.{path}",
            )
        params[path] = value
    return params


def _draw(nominal: float, spread, shape: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    if spread.distribution == "normal":
        return nominal * (1.0 + spread.sigma * rng.standard_normal(shape))
    if spread.distribution == "lognormal":
        return nominal * np.exp(spread.sigma * rng.standard_normal(shape))
    half = math.sqrt(3.0) * spread.sigma
    return nominal * (1.0 + rng.uniform(-half, half, shape))


def _admitted(value: np.ndarray, rule) -> np.ndarray:
    ok = np.isfinite(value)
    if rule is None:
        return ok
    if rule.lo is not None:
        ok &= (value > rule.lo) if rule.lo_open else (value >= rule.lo)
    if rule.hi is not None:
        ok &= (value < rule.hi) if rule.hi_open else (value <= rule.hi)
    return ok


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
    """Clip conductances to ``[g_min_S, g_max_S]`` and round them to ``levels`` evenly spaced
    values there (``levels = 0``: continuous, clipped only).  The one quantizer of device
    levels and of the weight mappings."""
    g = np.clip(np.asarray(g_S, float), g_min_S, g_max_S)
    if levels == 0:
        return g
    step = (g_max_S - g_min_S) / (levels - 1)
    k = np.clip(np.rint((g - g_min_S) / step), 0, levels - 1)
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
    """The conductance a cell presents: levels, then drift (kept in the window), then faults."""
    v = card.variability
    g = quantize(g_S, g_min_S, g_max_S, v.levels)
    if v.drift_nu:
        g = np.maximum(g * (1.0 + t_since_pulse_s / v.drift_t0_s) ** (-v.drift_nu), g_min_S)
    if stuck_on.any() or stuck_off.any():
        g = np.where(stuck_on, g_max_S, np.where(stuck_off, g_min_S, g))
    return g


def read_noise(card: Card, g_S: np.ndarray, *, rng: np.random.Generator) -> np.ndarray:
    """One noisy read of conductances ``g_S`` (unchanged when read_noise is 0)."""
    sigma = card.variability.read_noise
    if sigma == 0:
        return g_S
    return np.maximum(g_S * (1.0 + sigma * rng.standard_normal(np.shape(g_S))), 0.0)

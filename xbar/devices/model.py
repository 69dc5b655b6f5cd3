"""What a device model offers :class:`~xbar.devices.CellArray`: its array interface.

A model is a module (:mod:`xbar.devices.sno`, ``rram``, ``spin``) of scalar physics, compiled
(numba), and these functions over whole arrays of cells, ``p`` the cells' parameters by card
path and ``s`` their state by name:

* ``conditions(card)`` -- the conditions a cell can rest under;
* ``init_state(card, p, shape)`` -- each cell's initial state;
* ``window(card, p)`` -- ``(g_min_S, g_max_S)``;
* ``conductance(card, p, s)`` -- every cell's conductance, S;
* ``relax(card, p, s, dt_s, condition)`` -- the state after ``dt_s`` under a condition;
* ``pulse(card, p, s, step)`` -- the state after one pulse, a :class:`PulseStep`;
* ``check_pulses(card)`` (optional) -- raise :class:`~xbar.errors.CardError` when the card
  has no pulse-driven operation (a model without it always takes pulses).

The same scalar functions serve the packed per-cell kernels of compiled callers
(:mod:`xbar.devices.packed`) and, made ufuncs by :func:`cell_ufunc`, these array functions:
both follow one physics.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType

import numba
import numpy as np

from xbar.devices.cards import Card


@dataclass(frozen=True)
class PulseStep:
    """One pulse applied to an array of cells (every array of the cells' shape).

    Attributes
    ----------
    active
        bool: the cells the pulse reaches.
    polarity
        +1 (potentiate) or -1 (depress) per cell.
    amplitude_V, width_s
        The pulse, per cell.
    noise
        The cycle-to-cycle factor on each cell's step (1: none).
    rng
        The generator of stochastic switching.
    """

    active: np.ndarray
    polarity: np.ndarray
    amplitude_V: np.ndarray
    width_s: np.ndarray
    noise: np.ndarray | float
    rng: np.random.Generator


def cell_ufunc(scalar_fn: Callable, signature: str) -> np.ufunc:
    """A model's scalar physics (a numba-compiled function of one cell) as a NumPy ufunc
    over arrays of cells, from the same source.

    Parameters
    ----------
    scalar_fn
        The compiled scalar function.
    signature
        Its numba type signature, e.g. ``"f8(f8, f8, f8, f8)"``.

    Returns
    -------
    numpy.ufunc
        Compiled and cached on disk, like the scalar function.
    """
    return numba.vectorize([signature], cache=True)(scalar_fn.py_func)


def check_pulses(model: ModuleType, card: Card) -> None:
    """Raise :class:`~xbar.errors.CardError` unless ``card`` of ``model`` takes pulses."""
    check = getattr(model, "check_pulses", None)
    if check is not None:
        check(card)

"""The ideal weight store: exact numbers in ``[0, w_max]``.

:class:`IdealWeights` implements :class:`~xbar.synapses.interface.WeightStore` and the compiled
loop's entry points (:mod:`xbar.synapses.seam`) on a plain array: reads are ``spikes @ w``,
updates add and clip, the decay phase shrinks each column's distance from a baseline in closed
form, the normalisation scales columns.  The Python methods and the compiled entry points run
the same compiled functions.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from xbar.errors import InputError
from xbar.synapses import seam
from xbar.synapses.interface import WeightStore


class IdealState(NamedTuple):
    """An ideal store in compiled code.

    Attributes
    ----------
    w
        ``(n_inputs, n_outputs)`` float64, C-contiguous: the live weights (updated in place).
    w_max
        The upper bound of a weight (the lower bound is 0).
    """

    w: np.ndarray
    w_max: float


class IdealWeights(WeightStore):
    """Weights as exact numbers in ``[0, w_max]``.

    Parameters
    ----------
    w
        Initial ``(n_inputs, n_outputs)`` weights (copied).
    w_max
        Upper bound (the lower bound is 0).
    """

    def __init__(self, w: np.ndarray, *, w_max: float = 1.0) -> None:
        w = np.asarray(w, dtype=np.float64)
        if w.ndim != 2:
            raise InputError(f"weights must be 2-D (got shape {w.shape})", field="w")
        if not w_max > 0:
            raise InputError(f"w_max must be > 0 (got {w_max})", field="w_max")
        self._w = np.ascontiguousarray(np.clip(w, 0.0, w_max))
        self.w_max = float(w_max)
        self.n_inputs, self.n_outputs = self._w.shape

    @classmethod
    def random(
        cls,
        n_inputs: int,
        n_outputs: int,
        *,
        scale: float = 0.3,
        offset: float = 0.01,
        w_max: float = 1.0,
        rng: np.random.Generator,
    ) -> IdealWeights:
        """Diehl & Cook's initial weights ``(U[0,1) + offset) * scale``."""
        return cls((rng.random((n_inputs, n_outputs)) + offset) * scale, w_max=w_max)

    def forward(self, spikes: np.ndarray) -> np.ndarray:
        spikes = np.asarray(spikes, dtype=np.float64)
        if spikes.shape[-1] != self.n_inputs:
            raise InputError(
                f"spike vector has {spikes.shape[-1]} inputs, store has {self.n_inputs}",
                field="spikes",
            )
        return spikes @ self._w

    def update(self, dw: np.ndarray, *, t_s: float = 0.0) -> None:
        dw = np.asarray(dw, dtype=np.float64)
        if dw.shape != self._w.shape:
            raise InputError(f"dw has shape {dw.shape}, store has {self._w.shape}", field="dw")
        np.clip(self._w + dw, 0.0, self.w_max, out=self._w)

    def _decay(self, duration_s, leak, w_base, rows, whole, t_s) -> None:
        _decay(self.kernel_state(), leak, w_base, t_s, duration_s, rows, whole)

    def normalise(self, total: float, *, t_s: float = 0.0) -> None:
        normalise_columns(self._w, total)

    def weights(self) -> np.ndarray:
        return self._w.copy()

    # -- compiled capability -------------------------------------------------------------
    #: Reads draw no random numbers (inference may run images in parallel).
    random_reads = False

    def kernel_state(self) -> IdealState:
        """The live array for the compiled loop (it is updated in place)."""
        return IdealState(self._w, self.w_max)

    def begin_image(self, t_s: float | None, *, learn: bool, image: int | None = None) -> None:
        """Nothing to refresh for exact weights."""

    def resume(self, t_s: float) -> None:
        """The loop never pauses for an ideal store."""


@numba.njit(cache=True)
def normalise_columns(w, total):
    """Scale each column (post neuron) of ``w`` to sum to ``total`` (zero columns untouched)."""
    n_in, n_exc = w.shape
    sums = np.zeros(n_exc)
    for i in range(n_in):
        for j in range(n_exc):
            sums[j] += w[i, j]
    for j in range(n_exc):
        sums[j] = total / sums[j] if sums[j] > 0.0 else 1.0
    for i in range(n_in):
        for j in range(n_exc):
            w[i, j] *= sums[j]


# -- the compiled entry points (xbar.synapses.seam) -------------------------------------------


@seam.read_row.implement(IdealState)
def _read_row(store, i, gain, ge, held, learn):
    row = store.w[i]
    for j in range(ge.size):
        ge[j] += gain * row[j]


@numba.njit(cache=True, inline="always")
def _clip(x, w_max):
    return 0.0 if x < 0.0 else (w_max if x > w_max else x)


@seam.apply_row.implement(IdealState)
def _apply_row(store, i, dw_row, t_s):
    row = store.w[i]
    w_max = store.w_max
    for j in range(dw_row.size):
        row[j] = _clip(row[j] + dw_row[j], w_max)


@seam.apply_column.implement(IdealState)
def _apply_column(store, j, dw_col, t_s):
    w = store.w
    w_max = store.w_max
    for i in range(dw_col.size):
        w[i, j] = _clip(w[i, j] + dw_col[i], w_max)


@seam.programmed.implement(IdealState)
def _programmed(store):
    return store.w


@seam.decay.implement(IdealState)
def _decay(store, lam, w_base, t0_s, duration_s, rows, whole):
    """``w[i, j] <- w_base + (w[i, j] - w_base) exp(-lam[j])`` on the chosen rows."""
    w = store.w
    n_in, n_out = w.shape
    for j in range(n_out):
        if lam[j] == 0.0:
            continue
        f = math.exp(-lam[j])
        for i in range(n_in):
            if whole or rows[i]:
                w[i, j] = w_base + (w[i, j] - w_base) * f

"""The synaptic weight store behind the input -> excitatory connections.

The network talks to its weights through one interface, :class:`WeightStore`
(after aihwkit's analog tile: reads are the store's, and an update is a request
the store carries out its own way):

* :meth:`~WeightStore.forward` -- the conductance increments a spike vector delivers
  (a read);
* :meth:`~WeightStore.update` -- a training update ``dw``; an ideal store adds it,
  a device crossbar turns it into programming pulses;
* :meth:`~WeightStore.decay` -- ASP's decay phase over a duration: each column's
  distance from a baseline shrinks by ``exp(-leak[j])``; a device realises it by
  its own relaxation or by leak pulses, and lets its cells relax by their card;
* :meth:`~WeightStore.normalise` -- scale each column to a total (Diehl & Cook's
  normalisation before each training image);
* :meth:`~WeightStore.weights` -- the weights as programmed (what the rules see).

A store that can also run inside the network's compiled time-step loop says so
with :meth:`kernel_state` (a capability, not a type): it returns the array the
reads see and, for a device store, the synapse state the loop programs through
:mod:`xbar.learning.programming`; ``begin_image`` and ``resume`` let it refresh
what the reads see (e.g. a crossbar's transfer matrix) at image starts and when the
loop pauses.  :class:`IdealWeights` (exact numbers) is one such store; the device
crossbar of :mod:`xbar.synapses` another.  Any other store runs through
:mod:`xbar.snn.reference`, the same loop in NumPy that calls only the interface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numba
import numpy as np

from xbar.errors import InputError
from xbar.learning import programming
from xbar.snn import kernels as K


@runtime_checkable
class WeightStore(Protocol):
    """What the network needs from its input -> excitatory synapses."""

    n_inputs: int
    n_outputs: int

    def forward(self, spikes: np.ndarray) -> np.ndarray:
        """Conductance increments (weight units) of a ``(n_inputs,)`` or ``(B, n_inputs)``
        spike array."""
        ...

    def update(self, dw: np.ndarray, *, t_s: float = 0.0) -> None:
        """Carry out the training update ``dw`` (``(n_inputs, n_outputs)``) at time ``t_s``."""
        ...

    def decay(
        self,
        duration_s: float,
        leak: np.ndarray,
        *,
        w_base: float,
        rows: np.ndarray | None = None,
        t_s: float = 0.0,
    ) -> None:
        """Let ``duration_s`` pass from ``t_s``; column ``j``'s distance from ``w_base``
        shrinks by ``exp(-leak[j])`` (only on ``rows``, a boolean mask, when given)."""
        ...

    def normalise(self, total: float, *, t_s: float = 0.0) -> None:
        """Scale each column to sum to ``total`` (zero columns untouched)."""
        ...

    def weights(self) -> np.ndarray:
        """A copy of the programmed weights, ``(n_inputs, n_outputs)``."""
        ...


@dataclass(frozen=True)
class KernelState:
    """What the compiled loop needs from a store.

    Attributes
    ----------
    w
        ``(n_inputs, n_outputs)`` float64, C-contiguous: what the reads see; an ideal
        store's live weights (updated in place by the loop).
    device
        Whether learning programs the synapse state ``syn`` (a device crossbar).
    syn
        The synapse-state tuple of :mod:`xbar.learning.programming`.
    random_reads
        Whether a read draws random numbers (read noise): inference then runs one
        image after another.
    """

    w: np.ndarray
    device: bool
    syn: tuple
    random_reads: bool = False


_DUMMY = programming.dummy_state()


class IdealWeights:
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

    def decay(
        self,
        duration_s: float,
        leak: np.ndarray,
        *,
        w_base: float,
        rows: np.ndarray | None = None,
        t_s: float = 0.0,
    ) -> None:
        leak = np.ascontiguousarray(
            np.broadcast_to(np.asarray(leak, dtype=np.float64), (self.n_outputs,))
        )
        if rows is None:
            rows = np.ones(self.n_inputs, dtype=bool)
        _leak_columns(self._w, leak, float(w_base), np.asarray(rows, dtype=np.bool_))

    def normalise(self, total: float, *, t_s: float = 0.0) -> None:
        K.normalise_columns(self._w, total)

    def weights(self) -> np.ndarray:
        return self._w.copy()

    # -- compiled capability -------------------------------------------------------------
    def kernel_state(self) -> KernelState:
        """The live array for the compiled loop (it is updated in place)."""
        return KernelState(self._w, False, _DUMMY)

    def begin_image(self, t_s: float | None, *, learn: bool, image: int | None = None) -> None:
        """Nothing to refresh for exact weights."""

    def resume(self, t_s: float) -> None:
        """The loop never pauses for an ideal store."""


@numba.njit(cache=True)
def _leak_columns(w, leak, w_base, rows):
    """``w[i, j] <- w_base + (w[i, j] - w_base) exp(-leak[j])`` on the rows ``rows``."""
    n_in, n_out = w.shape
    for j in range(n_out):
        if leak[j] == 0.0:
            continue
        f = math.exp(-leak[j])
        for i in range(n_in):
            if rows[i]:
                w[i, j] = w_base + (w[i, j] - w_base) * f

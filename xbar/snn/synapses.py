"""The synaptic weight store behind the input -> excitatory connections.

The network talks to its weights through one narrow interface,
:class:`WeightStore`: read the conductance increments a spike vector delivers,
apply a weight change, leak toward a baseline, and report the weights.  This
issue's store is :class:`IdealWeights` (exact floating-point numbers); a
device crossbar (a later issue) implements the same four operations with
conductances, programming pulses and relaxation.

For speed, the network's compiled time-step loop works directly on an ideal
store's array (:meth:`IdealWeights.compiled_array`); the operations it applies
there are exactly ``read`` (row sums at input spikes), ``apply`` (rule
updates, clipped to ``[0, w_max]``) and ``leak`` (ASP's decay phase).  Any
other store runs through :mod:`xbar.snn.reference`, the same loop in NumPy
that calls only this interface.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from xbar.errors import InputError


@runtime_checkable
class WeightStore(Protocol):
    """What the network needs from its input -> excitatory synapses."""

    n_inputs: int
    n_outputs: int

    def read(self, spikes: np.ndarray) -> np.ndarray:
        """Conductance increments ``spikes @ W`` for a ``(n_inputs,)`` or ``(B, n_inputs)`` spike array."""
        ...

    def apply(self, dw: np.ndarray) -> None:
        """Add the weight change ``dw`` (``(n_inputs, n_outputs)``), keeping weights in bounds."""
        ...

    def leak(self, retain: np.ndarray, w_base: float, rows: np.ndarray | None = None) -> None:
        """Leak each column toward ``w_base``: ``w <- w_base + (w - w_base) * retain[j]``.

        ``rows``, a boolean ``(n_inputs,)`` mask, restricts the leak to those inputs.
        """
        ...

    def weights(self) -> np.ndarray:
        """A copy of the effective weights, ``(n_inputs, n_outputs)``."""
        ...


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
    def random(cls, n_inputs: int, n_outputs: int, *, scale: float = 0.3, offset: float = 0.01,
               w_max: float = 1.0, rng: np.random.Generator) -> IdealWeights:
        """Diehl & Cook's initial weights ``(U[0,1) + offset) * scale``."""
        return cls((rng.random((n_inputs, n_outputs)) + offset) * scale, w_max=w_max)

    def read(self, spikes: np.ndarray) -> np.ndarray:
        spikes = np.asarray(spikes, dtype=np.float64)
        if spikes.shape[-1] != self.n_inputs:
            raise InputError(f"spike vector has {spikes.shape[-1]} inputs, store has "
                             f"{self.n_inputs}", field="spikes")
        return spikes @ self._w

    def apply(self, dw: np.ndarray) -> None:
        dw = np.asarray(dw, dtype=np.float64)
        if dw.shape != self._w.shape:
            raise InputError(f"dw has shape {dw.shape}, store has {self._w.shape}", field="dw")
        np.clip(self._w + dw, 0.0, self.w_max, out=self._w)

    def leak(self, retain: np.ndarray, w_base: float, rows: np.ndarray | None = None) -> None:
        retain = np.broadcast_to(np.asarray(retain, dtype=np.float64), (self.n_outputs,))
        if rows is None:
            self._w[...] = w_base + (self._w - w_base) * retain[None, :]
        else:
            rows = np.asarray(rows, dtype=bool)
            self._w[rows] = w_base + (self._w[rows] - w_base) * retain[None, :]

    def weights(self) -> np.ndarray:
        return self._w.copy()

    def compiled_array(self) -> np.ndarray:
        """The live array, for the network's compiled loop (it is updated in place)."""
        return self._w

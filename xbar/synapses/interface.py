"""What the network needs from the store behind its input -> excitatory synapses.

The network talks to its weights through one interface, :class:`WeightStore` (after aihwkit's
analog tile: reads are the store's, and an update is a request the store carries out its own
way):

* :meth:`~WeightStore.forward` -- the conductance increments a spike vector delivers (a read);
* :meth:`~WeightStore.update` -- a training update ``dw``; an ideal store adds it, a device
  crossbar turns it into programming pulses;
* :meth:`~WeightStore.decay` -- a decay phase over a duration: each column's distance from a
  baseline shrinks by ``exp(-leak[j])``; a device realises it by its own relaxation or by leak
  pulses, and lets its cells relax by their card;
* :meth:`~WeightStore.normalise` -- scale each column to a total (Diehl & Cook's normalisation
  before each training image);
* :meth:`~WeightStore.weights` -- the weights as programmed (what the rules see).

A store that also runs inside the network's compiled loop says so with a method
``kernel_state()`` (a capability, not a type): it returns the store's state record, for whose
class the store registers the compiled entry points of :mod:`xbar.synapses.seam`, and has
``begin_image(t_s, learn=..., image=...)`` (bring the store to an image's start),
``resume(t_s)`` (the loop paused: flush, refresh) and ``random_reads`` (whether a read draws
random numbers; inference then runs one image after another).  :class:`~xbar.synapses.IdealWeights`
and :class:`~xbar.synapses.DeviceSynapses` are two such stores.  Any other store runs through
:mod:`xbar.snn.reference`, the same loop in NumPy that calls only this interface.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from xbar.errors import InputError


@runtime_checkable
class WeightStore(Protocol):
    """What the network needs from its input -> excitatory synapses (see the module notes).

    Attributes
    ----------
    n_inputs
        Rows: the input neurons.
    n_outputs
        Columns: the excitatory neurons.
    """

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
        shrinks by ``exp(-leak[j])`` (only on ``rows``, a boolean mask, when given).

        The stores of this package inherit this method, which checks and shapes the
        arguments and hands them to their own ``_decay(duration_s, leak, w_base, rows,
        whole, t_s)``: ``leak`` ``(n_outputs,)`` float64, ``rows`` ``(n_inputs,)`` bool, and
        ``whole`` whether every row leaks.

        Parameters
        ----------
        duration_s
            The decay phase's length, s (>= 0).
        leak
            The exponent per column, ``(n_outputs,)`` or a scalar (>= 0).
        w_base
            The baseline weight.
        rows
            The rows that leak (default: all).
        t_s
            The decay phase's start on the store's clock, s.

        Raises
        ------
        InputError
            ``leak`` or ``rows`` of the wrong shape, a negative or non-finite value.
        """
        leak = np.asarray(leak, dtype=np.float64)
        if leak.ndim > 1 or (leak.ndim == 1 and leak.shape != (self.n_outputs,)):
            raise InputError(
                f"must be a scalar or ({self.n_outputs},) (got shape {leak.shape})",
                field="leak",
            )
        if not (np.isfinite(leak).all() and (leak >= 0).all()):
            raise InputError("must be finite and >= 0", field="leak")
        if not (math.isfinite(duration_s) and duration_s >= 0):
            raise InputError(f"must be >= 0 (got {duration_s})", field="duration_s")
        whole = rows is None
        mask = np.ones(self.n_inputs, dtype=np.bool_) if whole else np.asarray(rows, np.bool_)
        if mask.shape != (self.n_inputs,):
            raise InputError(
                f"must be a ({self.n_inputs},) mask (got shape {mask.shape})", field="rows"
            )
        leak = np.ascontiguousarray(np.broadcast_to(leak, (self.n_outputs,)))
        self._decay(float(duration_s), leak, float(w_base), mask, whole, float(t_s))

    def normalise(self, total: float, *, t_s: float = 0.0) -> None:
        """Scale each column to sum to ``total`` (zero columns untouched)."""
        ...

    def weights(self) -> np.ndarray:
        """A copy of the programmed weights, ``(n_inputs, n_outputs)``."""
        ...

"""The seam between the network's compiled loop and its weight store: the store's entry points.

A weight store that runs inside the compiled loop (:mod:`xbar.snn.kernels`) hands the loop one
state record, a :class:`typing.NamedTuple` of its own class (:meth:`kernel_state`), and
registers, for that class, an implementation of each generic function below
(:mod:`xbar.compiled`).  The loop calls nothing else of the store: it never sees cells, read
noise, converters or records.  Within one time step the loop calls, for each input that
spikes, :data:`read_row` and then (when the rule changes that row) :data:`apply_row`; then
:data:`finish_read`; then, for each excitatory neuron that spikes, :data:`apply_column` when
the rule changes its column.  A presentation's decay phase is one :data:`decay`.

Times are seconds on the network's clock; ``ge`` is the excitatory neurons' conductance
(``(n_out,)``, in units of their leak); ``held`` is scratch the loop gives each call
(:data:`held_size` long, its first ``n_out`` zero at the start of every step) for a store
that reads a step's rows as one read; weight changes are in weight units, and the store
clips the result to its window.
"""

from __future__ import annotations

import numba

from xbar.compiled import generic


@numba.njit(cache=True)
def _nothing_held(store, ev_inp, lo, hi, gain, ge, held):
    pass


@numba.njit(cache=True)
def _never(store):
    return False


@numba.njit(cache=True)
def _outputs_only(store, n_out):
    return n_out


@generic(default=_outputs_only, inline="always")
def held_size(store, n_out):
    """The length of the scratch ``held`` the loop gives :data:`read_row` and
    :data:`finish_read`: at least ``n_out`` (default: ``n_out``).  Each image has its own
    (images of an inference run in parallel threads), so a store keeps its per-read scratch
    there, never in its state record."""


@generic(inline="always")
def read_row(store, i, gain, ge, held, learn):
    """Input ``i`` spikes in this step: its row's conductance increments ``gain * w_read[i]``
    go to ``ge``, or to ``held`` for :data:`finish_read`; ``learn``: this is a training read
    (a device counts its energy)."""


@generic(default=_nothing_held, inline="always")
def finish_read(store, ev_inp, lo, hi, gain, ge, held):
    """The step's spiking inputs were ``ev_inp[lo:hi]``: add to ``ge`` what :data:`read_row`
    held, after the read's noise and converter (default: nothing held)."""


@generic
def apply_row(store, i, dw_row, t_s):
    """Carry out the weight changes ``dw_row`` ``(n_out,)`` of input row ``i`` at ``t_s``."""


@generic
def apply_column(store, j, dw_col, t_s):
    """Carry out the weight changes ``dw_col`` ``(n_in,)`` of neuron column ``j`` at ``t_s``."""


@generic(inline="always")
def programmed(store):
    """The weights as programmed, ``(n_in, n_out)`` (what weight-dependent rules read)."""


@numba.njit(cache=True)
def column_distances(w, w_base, out):
    """``out[j] = sum_i |w[i, j] - w_base|``: each column's distance from the baseline."""
    n_in, n_out = w.shape
    for j in range(n_out):
        out[j] = 0.0
    for i in range(n_in):
        for j in range(n_out):
            out[j] += abs(w[i, j] - w_base)


@numba.njit(cache=True)
def _distance_of_programmed(store, w_base, out):
    column_distances(programmed(store), w_base, out)


@generic(default=_distance_of_programmed)
def pattern_distance(store, w_base, out):
    """Each column's distance from the baseline, ``out[j] = sum_i |w[i, j] - w_base|``, of
    the weights the network reads (a device's true weights, not its controller's belief;
    default: :data:`programmed`).  What the decay phase's tally
    (:class:`xbar.snn.kernels.Scratch`) measures its realised removal by."""


@generic
def decay(store, lam, w_base, t0_s, duration_s, rows, whole):
    """A decay phase over ``[t0_s, t0_s + duration_s]``: column ``j``'s distance from the
    baseline ``w_base`` shrinks by ``exp(-lam[j])`` on the rows where ``rows`` (bool,
    ``(n_in,)``) is set, or on every row when ``whole``."""


@generic(default=_never, inline="always")
def pause_before_step(store):
    """Whether a training loop must pause before its next step (and be resumed from it), e.g.
    to empty a record buffer (default: never)."""


@generic(default=_never, inline="always")
def pause_after_step(store):
    """Whether a training loop must pause after the step just run, e.g. for a read that is
    refreshed after every update (default: never)."""

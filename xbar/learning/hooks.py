"""What a learning rule gives the network's time-step loop: compiled hooks on its constants.

A rule is three records and a few compiled functions (:mod:`xbar.dispatch` generic functions,
chosen by the class of the rule's constants ``rc``):

* its parameters (a frozen dataclass, validated from a config table),
* its constants for compiled code (a :class:`typing.NamedTuple` built from the parameters),
* its traces (a NamedTuple of arrays: per input ``(n_in,)`` and per neuron ``(n_exc,)``),

and the hooks below.  The rule only *computes*: at a pre spike of input ``i`` it may fill the
row ``dw_row`` (``(n_exc,)``) of weight changes, at a post spike of neuron ``j`` the column
``dw_col`` (``(n_in,)``); over a presentation or a rest it may ask for a decay phase, giving per
neuron the exponent ``lam[j]`` by which the distance of its weights from the rule's baseline is
to shrink (``exp(-lam[j])``).  The weight store carries the changes out (an ideal store adds
and clips; a device crossbar programs its cells).  The compiled loop (:mod:`xbar.snn.kernels`)
and the NumPy reference loop (:mod:`xbar.snn.reference`) call the same hooks.

Steps are the network's integer time steps of ``dt_s`` seconds (presentations and rests
alike).  A hook a rule does not register takes the default: no trace, no change, no decay
phase.  :class:`NoRule` (a frozen network) registers none.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from xbar.compiled import generic

#: The "last spike" step of a neuron or input that has not spiked.
NEVER = -(10**15)


class NoRule(NamedTuple):
    """The constants of "no learning": every hook keeps its default (nothing changes)."""

    w_max: float = 1.0


class NoTraces(NamedTuple):
    """The traces of "no learning": none."""

    unused: np.ndarray


def no_traces(n_inputs: int, n_neurons: int) -> NoTraces:
    """The (empty) traces of :class:`NoRule`."""
    return NoTraces(np.zeros(0))


@numba.njit(cache=True)
def _unit_factors(rc, t_s):
    return 1.0, 1.0


@numba.njit(cache=True)
def _keep_traces(rc, traces, factors):
    pass


@numba.njit(cache=True)
def _no_row_change(rc, traces, i, step, dt_s, dw_row):
    return False


@numba.njit(cache=True)
def _no_column_change(rc, traces, j, step, dt_s, w, dw_col):
    return False


@numba.njit(cache=True)
def _no_decay_phase(rc):
    return False


@numba.njit(cache=True)
def _no_start(rc, traces, start):
    pass


@numba.njit(cache=True)
def _no_presentation_leak(rc, traces, start, counts, theta, duration_s, lam):
    return False


@numba.njit(cache=True)
def _no_rest_leak(rc, traces, theta, duration_s, lam):
    return False


@numba.njit(cache=True)
def _no_forgetting(rc, theta, lam):
    pass


@numba.njit(cache=True)
def _zero_baseline(rc):
    return 0.0


@numba.njit(cache=True)
def scale_pair(first, second, factors):
    """``first *= factors[0]``, ``second *= factors[1]`` (a rule's two per-neuron traces)."""
    f1, f2 = factors
    for j in range(first.size):
        first[j] *= f1
        second[j] *= f2


@generic(default=_unit_factors)
def trace_factors(rc, t_s):
    """The factors ``(f1, f2)`` by which the rule's per-neuron traces decay over ``t_s``
    seconds (default ``(1.0, 1.0)``)."""


@generic(default=_keep_traces)
def decay_traces(rc, traces, factors):
    """Multiply the per-neuron traces by ``factors`` from :data:`trace_factors` (in place)."""


@generic(default=_no_row_change)
def on_pre(rc, traces, i, step, dt_s, dw_row):
    """Input ``i`` spikes at ``step``: update its traces; fill ``dw_row`` ``(n_exc,)`` with the
    weight changes of row ``i`` and return True, or return False (no change)."""


@generic(default=_no_column_change)
def on_post(rc, traces, j, step, dt_s, w, dw_col):
    """Neuron ``j`` spikes at ``step``: update its traces; fill ``dw_col`` ``(n_in,)`` with the
    weight changes of column ``j`` and return True, or return False.  ``w`` ``(n_in, n_exc)``
    holds the weights as programmed (for weight-dependent rules)."""


@generic(default=_no_decay_phase)
def has_decay_phase(rc):
    """Whether the rule asks for a decay phase (over silent presentations and rests)."""


@generic(default=_no_start)
def begin_presentation(rc, traces, start):
    """Note what the decay phase of the presentation starting now needs, per neuron, in
    ``start`` ``(n_exc,)``."""


@generic(default=_no_presentation_leak)
def presentation_leak(rc, traces, start, counts, theta, duration_s, lam):
    """The decay phase of a presentation of ``duration_s``: fill ``lam`` ``(n_exc,)`` from
    ``start`` (:data:`begin_presentation`), the neurons' spike ``counts`` and thresholds
    ``theta``; return whether any is positive.  It acts on the synapses of inputs that did not
    spike."""


@generic(default=_no_rest_leak)
def rest_leak(rc, traces, theta, duration_s, lam):
    """The decay phase of a rest of ``duration_s`` (no input): fill ``lam`` ``(n_exc,)``;
    return whether any is positive.  It acts on every synapse."""


@generic(default=_zero_baseline)
def decay_baseline(rc):
    """The weight a decay phase leaks toward (default 0.0)."""


@generic(default=_no_forgetting)
def forget(rc, theta, lam):
    """What a decay phase of exponents ``lam`` does to the thresholds ``theta`` (in place)."""

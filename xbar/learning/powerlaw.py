"""Power-law weight-dependent STDP (Diehl & Cook 2015, after Querlioz et al.).

Only post spikes change weights: ``w <- clip(w + eta_post * (pre - x_tar) *
(w_max - w)**mu, 0, w_max)``.  The pre trace ``x_pre`` is *increased by 1* at
each pre spike and otherwise decays with ``tau_pre_s`` (Diehl & Cook 2015:
"every time a presynaptic spike arrives at the synapse, the trace is increased
by 1"), so it counts the recent spikes of an input
and a pixel at 63.75 Hz averages 1.275 against the target 0.4.  ``x_tar`` is
the target trace: inputs whose trace is below it at a post spike are
depressed, which disconnects pixels that rarely precede a post spike.

(The trace-STDP rule *sets* its pre trace to 1 instead, which caps it at 1:
0.56 on average for the same pixel, barely above ``x_tar``.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from xbar.learning import hooks
from xbar.schema import param
from xbar.schemadoc import documented


@documented
@dataclass(frozen=True)
class PowerLawParams:
    """Parameters of power-law weight-dependent STDP.

    Each field's meaning, unit and allowed range are in its ``metadata``
    (:func:`xbar.schema.spec`).
    """

    tau_pre_s: float = param(0.020, "Pre trace time constant.", unit="s", lo=0, lo_open=True)
    eta_post: float = param(1e-2, "Learning rate at a post spike.", lo=0)
    x_tar: float = param(
        0.4, "Target pre trace (the offset of Diehl & Cook's code, ``STDP_offset``).", lo=0
    )
    mu: float = param(
        0.2, "Weight-dependence exponent (``exp_ee_post`` of the reference code).", lo=0
    )
    w_max: float = param(1.0, "Upper weight bound (the lower bound is 0).", lo=0, lo_open=True)

    name = "powerlaw"


class PowerLawConstants(NamedTuple):
    """The power-law rule's constants in compiled code (the fields of :class:`PowerLawParams`)."""

    tau_pre_s: float
    eta_post: float
    x_tar: float
    mu: float
    w_max: float


class PowerLawTraces(NamedTuple):
    """The power-law rule's traces.

    Attributes
    ----------
    pre
        ``(n_in,)``: each input's trace ``x_pre`` (``+= 1`` at a spike) as it was at step
        ``pre_step`` (it is decayed when next read).
    pre_step
        ``(n_in,)`` int64: the step ``pre`` was last brought to.
    """

    pre: np.ndarray
    pre_step: np.ndarray


def powerlaw_traces(n_inputs: int, n_neurons: int) -> PowerLawTraces:
    """The power-law rule's traces before any spike (``(n_inputs,)`` arrays)."""
    return PowerLawTraces(np.zeros(n_inputs), np.zeros(n_inputs, dtype=np.int64))


@numba.njit(cache=True, inline="always")
def powerlaw_step(w, pre, eta_post, x_tar, mu, w_max):
    """The weight change one post spike asks for, before clipping.  A weight at or above
    ``w_max`` (a column normalisation can scale one there) has no headroom: the factor
    ``(w_max - w)**mu`` is 0 for it, not the NaN of a negative base."""
    room = w_max - w
    return eta_post * (pre - x_tar) * (room**mu if room > 0.0 else 0.0**mu)


@numba.njit(cache=True, inline="always")
def powerlaw_dw(w, pre, eta_post, x_tar, mu, w_max):
    """Weight after one post spike for a synapse of weight ``w`` and pre trace ``pre``."""
    x = w + powerlaw_step(w, pre, eta_post, x_tar, mu, w_max)
    return 0.0 if x < 0.0 else (w_max if x > w_max else x)


@hooks.on_pre.implement(PowerLawConstants)
def on_pre(rc, traces, i, step, dt_s, dw_row):
    """A pre spike of input ``i``: its trace ``+= 1`` (no weight changes)."""
    pre = traces.pre
    pre[i] = pre[i] * math.exp(-(step - traces.pre_step[i]) * dt_s / rc.tau_pre_s) + 1.0
    traces.pre_step[i] = step
    return False


@hooks.on_post.implement(PowerLawConstants)
def on_post(rc, traces, j, step, dt_s, w, dw_col):
    """A post spike of neuron ``j``: ``dw_col`` from :func:`powerlaw_step` at each weight of
    column ``j`` (clipped to ``[0, w_max]``) and each input's trace."""
    tau_pre = rc.tau_pre_s
    w_max = rc.w_max
    trace = traces.pre
    trace_step = traces.pre_step
    for i in range(dw_col.size):
        pre = trace[i] * math.exp(-(step - trace_step[i]) * dt_s / tau_pre)
        wc = w[i, j]
        wc = 0.0 if wc < 0.0 else (w_max if wc > w_max else wc)
        dw_col[i] = powerlaw_step(wc, pre, rc.eta_post, rc.x_tar, rc.mu, w_max)
    return True

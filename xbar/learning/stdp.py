"""Trace STDP as in Diehl & Cook's reference code (``ee_input`` rule).

Traces are event driven and decay exponentially: the pre trace is set to 1 at a
pre spike (time constant ``tau_pre_s``); the post traces are set to 1 at a post
spike (``tau_post1_s`` for depression, ``tau_post2_s`` for potentiation).

- at a pre spike:  ``w <- clip(w - eta_pre * post1, 0, w_max)``
- at a post spike: ``w <- clip(w + eta_post * pre * post2_before, 0, w_max)``

where ``post2_before`` is the post trace just before this spike's reset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from xbar.learning import hooks
from xbar.learning.hooks import NEVER
from xbar.schema import param
from xbar.schemadoc import documented


@documented
@dataclass(frozen=True)
class STDPParams:
    """Parameters of trace STDP (Diehl & Cook 2015 reference code).

    Each field's meaning, unit and allowed range are in its ``metadata``
    (:func:`xbar.schema.spec`); :func:`xbar.learning.rules.rule_from_dict` checks a
    config table against them.
    """

    tau_pre_s: float = param(
        0.020, "Pre-synaptic trace time constant.", unit="s", lo=0, lo_open=True
    )
    tau_post1_s: float = param(
        0.020,
        "Post trace time constant used for depression at pre spikes.",
        unit="s",
        lo=0,
        lo_open=True,
    )
    tau_post2_s: float = param(
        0.040,
        "Post trace time constant used for potentiation at post spikes.",
        unit="s",
        lo=0,
        lo_open=True,
    )
    eta_pre: float = param(1e-4, "Depression step at a pre spike, per unit post1 trace.", lo=0)
    eta_post: float = param(1e-2, "Potentiation step at a post spike, per unit pre trace.", lo=0)
    w_max: float = param(1.0, "Upper weight bound (the lower bound is 0).", lo=0, lo_open=True)

    name = "stdp"


class STDPConstants(NamedTuple):
    """Trace STDP's constants in compiled code (the fields of :class:`STDPParams`)."""

    tau_pre_s: float
    tau_post1_s: float
    tau_post2_s: float
    eta_pre: float
    eta_post: float
    w_max: float


class STDPTraces(NamedTuple):
    """Trace STDP's traces.

    Attributes
    ----------
    pre_last
        ``(n_in,)`` int64: each input's last spike step (the pre trace, set to 1 at a spike,
        is ``exp(-(step - pre_last) dt / tau_pre_s)``); :data:`NEVER` before the first.
    post1, post2
        ``(n_exc,)``: the depression and potentiation traces, set to 1 at a post spike.
    """

    pre_last: np.ndarray
    post1: np.ndarray
    post2: np.ndarray


def stdp_traces(n_inputs: int, n_neurons: int) -> STDPTraces:
    """Trace STDP's traces before any spike: ``(n_inputs,)`` and ``(n_neurons,)`` arrays."""
    return STDPTraces(
        np.full(n_inputs, NEVER, dtype=np.int64), np.zeros(n_neurons), np.zeros(n_neurons)
    )


@hooks.trace_factors.implement(STDPConstants)
def _trace_factors(rc, t_s):
    return math.exp(-t_s / rc.tau_post1_s), math.exp(-t_s / rc.tau_post2_s)


@hooks.decay_traces.implement(STDPConstants)
def _decay_traces(rc, traces, factors):
    hooks.scale_pair(traces.post1, traces.post2, factors)


@hooks.on_pre.implement(STDPConstants)
def on_pre(rc, traces, i, step, dt_s, dw_row):
    """A pre spike of input ``i``: ``dw_row = -eta_pre * post1``; its trace is set."""
    eta_pre = rc.eta_pre
    post1 = traces.post1
    traces.pre_last[i] = step
    for j in range(dw_row.size):
        dw_row[j] = -eta_pre * post1[j]
    return True


@hooks.on_post.implement(STDPConstants)
def on_post(rc, traces, j, step, dt_s, w, dw_col):
    """A post spike of neuron ``j``: ``dw_col = eta_post * pre * post2`` (``post2`` just
    before this spike); its traces are set to 1."""
    tau_pre = rc.tau_pre_s
    eta_post = rc.eta_post
    pre_last = traces.pre_last
    post1 = traces.post1
    post2 = traces.post2
    p2 = post2[j]
    post1[j] = 1.0
    post2[j] = 1.0
    for i in range(dw_col.size):
        pre = math.exp(-(step - pre_last[i]) * dt_s / tau_pre)
        dw_col[i] = eta_post * pre * p2
    return True


def stdp_window(delta_t_s: np.ndarray, params: STDPParams = STDPParams()) -> np.ndarray:
    """Weight change of one pre/post spike pair as a function of ``t_post - t_pre``.

    The pair terms far from the bounds: ``+eta_post * exp(-dt/tau_pre)`` when
    the post spike follows (``dt >= 0``; the rule multiplies it by the post2
    trace just before that post spike, so an isolated pair after a long silence
    does not potentiate) and ``-eta_pre * exp(dt/tau_post1)`` when the pre spike
    follows (``dt < 0``).
    """
    dt = np.asarray(delta_t_s, dtype=np.float64)
    return np.where(
        dt >= 0,
        params.eta_post * np.exp(-np.abs(dt) / params.tau_pre_s),
        -params.eta_pre * np.exp(-np.abs(dt) / params.tau_post1_s),
    )

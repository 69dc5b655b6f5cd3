"""Trace STDP as in Diehl & Cook's reference code (``ee_input`` rule).

Traces are event driven and decay exponentially: the pre trace is set to 1 at a
pre spike (time constant ``tau_pre_s``); the post traces are set to 1 at a post
spike (``tau_post1_s`` for depression, ``tau_post2_s`` for potentiation).

- at a pre spike:  ``w <- clip(w - eta_pre * post1, 0, w_max)``
- at a post spike: ``w <- clip(w + eta_post * pre * post2_before, 0, w_max)``

where ``post2_before`` is the post trace just before this spike's reset.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from xbar.learning.terms import NetworkTerms
from xbar.schema import spec


@dataclass(frozen=True)
class STDPParams:
    """Parameters of trace STDP (Diehl & Cook 2015 reference code).

    Each field's meaning, unit and allowed range are in its ``metadata``
    (:func:`xbar.schema.spec`); :func:`xbar.learning.rules.rule_from_dict` checks a
    config table against them.
    """

    tau_pre_s: float = field(
        default=0.020,
        metadata=spec("Pre-synaptic trace time constant.", unit="s", lo=0, lo_open=True),
    )
    tau_post1_s: float = field(
        default=0.020,
        metadata=spec(
            "Post trace time constant used for depression at pre spikes.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    tau_post2_s: float = field(
        default=0.040,
        metadata=spec(
            "Post trace time constant used for potentiation at post spikes.",
            unit="s",
            lo=0,
            lo_open=True,
        ),
    )
    eta_pre: float = field(
        default=1e-4, metadata=spec("Depression step at a pre spike, per unit post1 trace.", lo=0)
    )
    eta_post: float = field(
        default=1e-2, metadata=spec("Potentiation step at a post spike, per unit pre trace.", lo=0)
    )
    w_max: float = field(
        default=1.0, metadata=spec("Upper weight bound (the lower bound is 0).", lo=0, lo_open=True)
    )

    name = "stdp"


# Named places in trace STDP's constant vector (``rc``) of the compiled loop, built by
# :func:`stdp_constants`.
RC_TAU_PRE, RC_TAU_POST1, RC_TAU_POST2, RC_ETA_PRE, RC_ETA_POST, RC_W_MAX = 0, 1, 2, 3, 4, 5
N_RC = 6


def stdp_constants(params: STDPParams, net: NetworkTerms | None = None) -> np.ndarray:
    """Trace STDP's constant vector for the compiled loop (indices ``RC_*``).

    Parameters
    ----------
    params
        The rule's parameters.
    net
        Unused (the rule reads nothing of the network); accepted so that every rule's
        constants function has one signature.

    Returns
    -------
    numpy.ndarray
        ``(N_RC,)`` float64.
    """
    rc = np.zeros(N_RC)
    rc[RC_TAU_PRE] = params.tau_pre_s
    rc[RC_TAU_POST1] = params.tau_post1_s
    rc[RC_TAU_POST2] = params.tau_post2_s
    rc[RC_ETA_PRE] = params.eta_pre
    rc[RC_ETA_POST] = params.eta_post
    rc[RC_W_MAX] = params.w_max
    return rc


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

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

from dataclasses import dataclass, field

import numba
import numpy as np

from xbar.learning.terms import NetworkTerms
from xbar.schema import spec


@dataclass(frozen=True)
class PowerLawParams:
    """Parameters of power-law weight-dependent STDP.

    Each field's meaning, unit and allowed range are in its ``metadata``
    (:func:`xbar.schema.spec`).
    """

    tau_pre_s: float = field(
        default=0.020, metadata=spec("Pre trace time constant.", unit="s", lo=0, lo_open=True)
    )
    eta_post: float = field(default=1e-2, metadata=spec("Learning rate at a post spike.", lo=0))
    x_tar: float = field(
        default=0.4,
        metadata=spec(
            "Target pre trace (the offset of Diehl & Cook's code, ``STDP_offset``).", lo=0
        ),
    )
    mu: float = field(
        default=0.2,
        metadata=spec("Weight-dependence exponent (``exp_ee_post`` of the reference code).", lo=0),
    )
    w_max: float = field(
        default=1.0, metadata=spec("Upper weight bound (the lower bound is 0).", lo=0, lo_open=True)
    )

    name = "powerlaw"


# Named places in the power-law rule's constant vector (``rc``) of the compiled loop, built
# by :func:`powerlaw_constants`.
RC_TAU_PRE, RC_ETA_POST, RC_X_TAR, RC_MU, RC_W_MAX = 0, 1, 2, 3, 4
N_RC = 5


def powerlaw_constants(params: PowerLawParams, net: NetworkTerms | None = None) -> np.ndarray:
    """The power-law rule's constant vector for the compiled loop (indices ``RC_*``).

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
    rc[RC_ETA_POST] = params.eta_post
    rc[RC_X_TAR] = params.x_tar
    rc[RC_MU] = params.mu
    rc[RC_W_MAX] = params.w_max
    return rc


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

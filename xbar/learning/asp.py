r"""Adaptive Synaptic Plasticity (ASP): Zuo, Panda et al. 2017, Supplementary III.

Traces (eqs. 1-3, with the printed typos corrected: each trace jumps at a spike
and otherwise decays exponentially):

- ``Pre_rec``: recent pre trace, *set* to 1 at a pre spike, time constant
  ``tau_rec_s``;
- ``Pre_acc``: accumulative pre trace, ``+= 1`` at a pre spike, ``tau_acc = 10 tau_rec``;
- ``Post``: post trace, ``+= 1`` at a post spike, ``tau_post = 2 tau_acc``.

Recovery phase (eq. 4), at a post spike of neuron ``j``, for every input ``i``::

    dw_ij = eta(t) * (Pre_rec_i - offset) - k_const / 2**Pre_acc_i,
    eta(t) = eta0 / Post_j(t)

``Post_j`` is read just after this spike's increment, so it is >= 1 and
``eta <= eta0``: that is the regularisation of ``1/Post`` where the trace would
be zero.

Decay phase (eq. 5, leak toward a baseline), with no input stimulus::

    tau_leak_j(t) dw_ij/dt = -alpha (w_ij - w_base)
    tau_leak_j(t) = tau_leak_s * (Post_j(t) + post_eps) * (V_th_rel + theta_j) / V_th_rel

the same for every synapse of neuron ``j``; ``V_th_rel = V_thresh - E_rest``
(13 mV) is the threshold measured from rest, so the factor is 1 for a neuron
whose adaptive threshold ``theta`` is still 0.  ``post_eps`` bounds the leak
rate of a silent neuron (``Post = 0``) at ``alpha / (tau_leak_s * post_eps)``.
The network applies the decay phase over each rest period between images,
where no synapse is active, in closed form (:func:`leak_exponent`).

How ``tau_leak`` reads recency and significance is configurable:
``recency = "post"`` is the paper's ``Post`` (``tau_post`` = 1 s: a neuron is
"recent" for a few images); ``recency = "slow"`` (the default) replaces it in
``tau_leak`` only by a second post trace with time constant ``tau_recency_s``
(60 s, about a task), so a neuron that fired in this task leaks far more slowly
than one that last fired in an earlier task, while ``eta = eta0 / Post`` is
unchanged.  ``significance = "none"`` (the default) drops the ``theta`` factor.  With
``forget_theta`` (the default) the decay phase relaxes ``theta`` with the
weights, ``theta -> theta exp(-Lambda)``, so that a neuron whose pattern has
been erased is not left silent behind the high threshold of what it forgot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba

from xbar.errors import ConfigError


@dataclass(frozen=True)
class ASPParams:
    """Parameters of ASP.  The paper gives none of these values; see docs/network.md."""

    tau_rec_s: float = 0.050
    """Recent pre trace time constant (s), > 0; ``tau_acc = 10 tau_rec``, ``tau_post = 2 tau_acc``."""
    eta0: float = 0.02
    """Recovery learning rate at ``Post = 1`` (``eta = eta0 / Post``), >= 0."""
    offset: float = 0.55
    """Offset subtracted from ``Pre_rec`` in eq. 4, in [0, 1]."""
    k_const: float = 1e-4
    """Significance-dependent depression ``k / 2**Pre_acc`` of eq. 4, >= 0."""
    alpha: float = 1.0
    """Decay constant of eq. 5, >= 0 (0 switches the decay phase off)."""
    tau_leak_s: float = 2000.0
    """Leak time constant of a neuron whose recency trace is 1 (and ``theta = 0``, where
    ``significance = "theta"``) (s), > 0.  A neuron neither recent (trace 0) nor significant
    leaks with time constant ``tau_leak_s * post_eps`` (100 s): 50 % of its distance from
    baseline over a 140-image task (70 s)."""
    post_eps: float = 0.05
    """Regularisation added to ``Post`` in ``tau_leak`` (bounds a silent neuron's leak), > 0."""
    w_base: float | None = None
    """Baseline weight the decay phase leaks toward; ``None``: the flat weight
    ``column_total / n_inputs`` of the normalised network."""
    w_max: float = 1.0
    """Upper weight bound, > 0."""
    recency: str = "slow"
    """The trace ``tau_leak`` reads as recency: ``"post"`` (the paper's ``Post``) or
    ``"slow"`` (a second post trace, ``+= 1`` at a post spike, time constant
    ``tau_recency_s``, read only by ``tau_leak``: ``eta = eta0 / Post`` is unchanged)."""
    tau_recency_s: float = 60.0
    """Time constant of the slow recency trace (s), > 0; used with ``recency = "slow"``."""
    significance: str = "none"
    """What ``tau_leak`` reads as significance: ``"theta"`` (the factor
    ``(V_th_rel + theta) / V_th_rel``, the paper's) or ``"none"`` (factor 1, the default)."""
    forget_theta: bool = True
    """The decay phase also relaxes the neuron's adaptive threshold: over a leak of
    exponent ``Lambda``, ``theta -> theta exp(-Lambda)`` (a forgotten neuron may fire again)."""

    name = "asp"

    @property
    def tau_acc_s(self) -> float:
        """Accumulative pre trace time constant, ``10 tau_rec``."""
        return 10.0 * self.tau_rec_s

    @property
    def tau_post_s(self) -> float:
        """Post trace time constant, ``2 tau_acc``."""
        return 2.0 * self.tau_acc_s

    def validate(self, source: str | None = None) -> None:
        """Raise :class:`ConfigError` naming the first out-of-range field."""
        checks = [
            ("tau_rec_s", self.tau_rec_s > 0, "> 0"),
            ("eta0", self.eta0 >= 0, ">= 0"),
            ("offset", 0 <= self.offset <= 1, "in [0, 1]"),
            ("k_const", self.k_const >= 0, ">= 0"),
            ("alpha", self.alpha >= 0, ">= 0"),
            ("tau_leak_s", self.tau_leak_s > 0, "> 0"),
            ("post_eps", self.post_eps > 0, "> 0"),
            ("w_max", self.w_max > 0, "> 0"),
        ]
        for f, allowed in (("recency", RECENCY), ("significance", SIGNIFICANCE)):
            v = getattr(self, f)
            if v not in allowed:
                raise ConfigError(f"must be one of {', '.join(map(repr, allowed))} (got {v!r})",
                                  source=source, field=f"asp.{f}", value=v)
        if not isinstance(self.forget_theta, bool):
            raise ConfigError(f"must be true or false (got {self.forget_theta!r})",
                              source=source, field="asp.forget_theta", value=self.forget_theta)
        checks.append(("tau_recency_s", self.tau_recency_s > 0, "> 0"))
        if self.w_base is not None:
            checks.append(("w_base", 0 <= self.w_base <= self.w_max, "in [0, w_max]"))
        for f, ok, rule in checks:
            if not ok:
                raise ConfigError(f"must be {rule} (got {getattr(self, f)})", source=source,
                                  field=f"asp.{f}", value=getattr(self, f))


RECENCY = ("post", "slow")
SIGNIFICANCE = ("theta", "none")

# Named places in ASP's constant vector (``rc``) of the compiled loop, built by
# :func:`asp_constants`.
RC_TAU_REC, RC_TAU_ACC, RC_TAU_POST, RC_ETA0, RC_OFFSET, RC_K_CONST, RC_W_MAX = 0, 1, 2, 3, 4, 5, 6
RC_ALPHA, RC_TAU_LEAK, RC_POST_EPS, RC_W_BASE, RC_V_TH_REL = 7, 8, 9, 10, 11
RC_SLOW, RC_TAU_RECENCY, RC_THETA_SIG, RC_FORGET_THETA = 12, 13, 14, 15
N_RC = 16


def asp_constants(rule: ASPParams, w_base: float, v_th_rel_V: float):
    """ASP's constant vector for the compiled loop (indices ``RC_*``)."""
    import numpy as np

    rc = np.zeros(N_RC)
    rc[RC_TAU_REC], rc[RC_TAU_ACC] = rule.tau_rec_s, rule.tau_acc_s
    rc[RC_TAU_POST] = rule.tau_post_s
    rc[RC_ETA0], rc[RC_OFFSET], rc[RC_K_CONST], rc[RC_W_MAX] = (rule.eta0, rule.offset,
                                                               rule.k_const, rule.w_max)
    rc[RC_ALPHA], rc[RC_TAU_LEAK], rc[RC_POST_EPS] = rule.alpha, rule.tau_leak_s, rule.post_eps
    rc[RC_W_BASE], rc[RC_V_TH_REL] = w_base, v_th_rel_V
    rc[RC_SLOW] = 1.0 if rule.recency == "slow" else 0.0
    rc[RC_TAU_RECENCY] = rule.tau_recency_s
    rc[RC_THETA_SIG] = 1.0 if rule.significance == "theta" else 0.0
    rc[RC_FORGET_THETA] = 1.0 if rule.forget_theta else 0.0
    return rc


@numba.njit(cache=True)
def recovery_dw(pre_rec, pre_acc, post, eta0, offset, k_const):
    """Eq. 4: weight change at a post spike.

    Parameters
    ----------
    pre_rec, pre_acc
        The synapse's recent and accumulative pre traces at the post spike.
    post
        The post trace just after this spike's increment (>= 1).
    eta0, offset, k_const
        See :class:`ASPParams`.
    """
    return eta0 / post * (pre_rec - offset) - k_const / 2.0 ** pre_acc


@numba.njit(cache=True)
def leak_exponent(post0, duration_s, tau_post_s, tau_leak_s, alpha, post_eps, thresh_scale):
    r"""Integrated leak rate :math:`\Lambda = \int_0^T \alpha/\tau_{leak}(t)\,dt` of eq. 5.

    With ``Post(t) = P e^{-t/tau_post}`` and ``tau_leak = tau_leak_s (Post + eps) s``
    (``s`` = ``thresh_scale`` = ``(V_th_rel + theta) / V_th_rel``)::

        Lambda = alpha / (tau_leak_s s eps) * [T + tau_post ln((P e^{-T/tau_post} + eps) / (P + eps))]

    so that ``w(T) - w_base = (w(0) - w_base) exp(-Lambda)`` exactly.
    """
    if duration_s <= 0.0 or alpha == 0.0:
        return 0.0
    p_end = post0 * math.exp(-duration_s / tau_post_s)
    integral = (duration_s + tau_post_s * math.log((p_end + post_eps) / (post0 + post_eps))) / post_eps
    return alpha * integral / (tau_leak_s * thresh_scale)


@numba.njit(cache=True, inline="always")
def recency_trace(rc, post1, post2):
    """The trace ``tau_leak`` reads (``Post`` or the slow trace) and its time constant."""
    if rc[RC_SLOW] != 0.0:
        return post2, rc[RC_TAU_RECENCY]
    return post1, rc[RC_TAU_POST]


@numba.njit(cache=True, inline="always")
def slow_trace_decay(rc, t):
    """Decay factor over ``t`` of ASP's second post trace (1 when it is not kept)."""
    if rc[RC_SLOW] != 0.0:
        return math.exp(-t / rc[RC_TAU_RECENCY])
    return 1.0


@numba.njit(cache=True, inline="always")
def neuron_leak_exponent(rc, recency, tau_recency_s, theta, duration_s):
    """Eq. 5's integrated leak rate over ``duration_s`` for a neuron whose recency trace
    starts at ``recency`` (time constant ``tau_recency_s``) and whose threshold is ``theta``."""
    scale = (rc[RC_V_TH_REL] + theta) / rc[RC_V_TH_REL] if rc[RC_THETA_SIG] != 0.0 else 1.0
    return leak_exponent(recency, duration_s, tau_recency_s, rc[RC_TAU_LEAK], rc[RC_ALPHA],
                         rc[RC_POST_EPS], scale)

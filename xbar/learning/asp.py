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
    tau_leak_s: float = 1e5
    """Leak time constant of a neuron with ``Post = 1`` and ``theta = 0`` (s), > 0."""
    post_eps: float = 0.05
    """Regularisation added to ``Post`` in ``tau_leak`` (bounds a silent neuron's leak), > 0."""
    w_base: float | None = None
    """Baseline weight the decay phase leaks toward; ``None``: the flat weight
    ``column_total / n_inputs`` of the normalised network."""
    w_max: float = 1.0
    """Upper weight bound, > 0."""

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
        if self.w_base is not None:
            checks.append(("w_base", 0 <= self.w_base <= self.w_max, "in [0, w_max]"))
        for f, ok, rule in checks:
            if not ok:
                raise ConfigError(f"must be {rule} (got {getattr(self, f)})", source=source,
                                  field=f"asp.{f}", value=getattr(self, f))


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

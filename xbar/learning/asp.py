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
"recent" for a few images); ``recency = "slow"`` replaces it in
``tau_leak`` only by a second post trace with time constant ``tau_recency_s``
(60 s, about a task), so a neuron that fired in this task leaks far more slowly
than one that last fired in an earlier task, while ``eta = eta0 / Post`` is
unchanged.  ``significance = "none"`` drops the ``theta`` factor.  With
``forget_theta`` the decay phase relaxes ``theta`` with the
weights, ``theta -> theta exp(-Lambda)``, so that a neuron whose pattern has
been erased is not left silent behind the high threshold of what it forgot.

Presets (:data:`PRESETS`, ``[asp] preset``; keys given beside a preset override it):

- ``"paper"`` (the default): Supplementary III as written -- ``recency = "post"``,
  ``significance = "theta"``, no ``theta`` forgetting, and the paper's homeostasis
  (``homeostasis = "paper"``: 0.1 mV per spike, decay time constant 10^8 ms, which the ASP
  run's network uses in place of its own);
- ``"tuned"``: this simulator's earlier defaults -- ``recency = "slow"``, ``significance =
  "none"``, ``forget_theta``, and the network's own (Diehl & Cook's) homeostasis.

The values the paper does not give (``tau_rec_s``, ``eta0``, ``offset``, ``k_const``,
``alpha``, ``tau_leak_s``, ``post_eps``) are the same in both; docs/network.md gives the
reason for each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numba
import numpy as np

from xbar.compiled import constants_from
from xbar.learning import hooks
from xbar.learning.hooks import NEVER
from xbar.learning.terms import NetworkTerms
from xbar.schema import param
from xbar.schemadoc import documented

#: The traces ``tau_leak`` may read as recency (:attr:`ASPParams.recency`).
RECENCY = ("post", "slow")
#: What ``tau_leak`` may read as significance (:attr:`ASPParams.significance`).
SIGNIFICANCE = ("theta", "none")
#: Where the ASP run's adaptive threshold comes from (:attr:`ASPParams.homeostasis`).
HOMEOSTASIS = ("paper", "network")
#: The paper's homeostasis: ``theta`` += 0.1 mV per spike, decay time constant 10^8 ms.
PAPER_THETA_PLUS_V = 1e-4
PAPER_TAU_THETA_S = 1e5
#: Preset name -> the values it sets (every other field keeps its default); see the module
#: notes.  The record's defaults are the ``"paper"`` preset's.
PRESETS: dict[str, dict[str, object]] = {
    "paper": {},
    "tuned": {
        "recency": "slow",
        "significance": "none",
        "forget_theta": True,
        "homeostasis": "network",
    },
}


@documented
@dataclass(frozen=True)
class ASPParams:
    """Parameters of ASP; the defaults are the ``"paper"`` preset (module notes).  The paper
    gives the form and the homeostasis, not the other values; see docs/network.md.

    Each field's meaning, unit and allowed range are in its ``metadata``
    (:func:`xbar.schema.spec`); the one rule between fields (``w_base <= w_max``) is
    :meth:`check`.  A config's ``[asp] preset`` starts from that preset's values
    (:meth:`from_preset`); in Python, ``ASPParams.from_preset("tuned", alpha=0.5)``.
    """

    preset: str = param(
        "paper",
        'The preset the other values start from: ``"paper"`` (Supplementary III as written) '
        'or ``"tuned"`` (recency = "slow", significance = "none", forget_theta, the '
        "network's homeostasis); keys given beside it override it.",
        choices=tuple(PRESETS),
    )

    tau_rec_s: float = param(
        0.050,
        "Recent pre trace time constant; ``tau_acc = 10 tau_rec``, ``tau_post = 2 tau_acc``.",
        unit="s",
        lo=0,
        lo_open=True,
    )
    eta0: float = param(
        0.02, "Recovery learning rate at ``Post = 1`` (``eta = eta0 / Post``).", lo=0
    )
    offset: float = param(0.55, "Offset subtracted from ``Pre_rec`` in eq. 4.", lo=0, hi=1)
    k_const: float = param(
        1e-4, "Significance-dependent depression ``k / 2**Pre_acc`` of eq. 4.", lo=0
    )
    alpha: float = param(1.0, "Decay constant of eq. 5 (0 switches the decay phase off).", lo=0)
    tau_leak_s: float = param(
        2000.0,
        "Leak time constant of a neuron whose recency trace is 1 (and ``theta = 0``, where "
        '``significance = "theta"``).  A neuron neither recent (trace 0) nor significant '
        "leaks with time constant ``tau_leak_s * post_eps`` (100 s): 50 % of its distance "
        "from baseline over a 140-image task (70 s).",
        unit="s",
        lo=0,
        lo_open=True,
    )
    post_eps: float = param(
        0.05,
        "Regularisation added to ``Post`` in ``tau_leak`` (bounds a silent neuron's leak).",
        lo=0,
        lo_open=True,
    )
    w_base: float | None = param(
        None,
        "Baseline weight the decay phase leaks toward, at most ``w_max``; absent (``None``): "
        "the flat weight ``column_total / n_inputs`` of the normalised network.",
        lo=0,
        default_text="column_total / n_inputs",
    )
    w_max: float = param(1.0, "Upper weight bound (the lower bound is 0).", lo=0, lo_open=True)
    recency: str = param(
        "post",
        'The trace ``tau_leak`` reads as recency: ``"post"`` (the paper\'s ``Post``) or '
        '``"slow"`` (a second post trace, ``+= 1`` at a post spike, time constant '
        "``tau_recency_s``, read only by ``tau_leak``: ``eta = eta0 / Post`` is unchanged).",
        choices=RECENCY,
    )
    tau_recency_s: float = param(
        60.0,
        'Time constant of the slow recency trace; used with ``recency = "slow"``.',
        unit="s",
        lo=0,
        lo_open=True,
    )
    significance: str = param(
        "theta",
        'What ``tau_leak`` reads as significance: ``"theta"`` (the factor '
        '``(V_th_rel + theta) / V_th_rel``, the paper\'s) or ``"none"`` (factor 1).',
        choices=SIGNIFICANCE,
    )
    forget_theta: bool = param(
        False,
        "The decay phase also relaxes the neuron's adaptive threshold: over a leak of "
        "exponent ``Lambda``, ``theta -> theta exp(-Lambda)`` (a forgotten neuron may fire "
        "again).  Not in the paper.",
    )
    homeostasis: str = param(
        "paper",
        "The adaptive threshold of the ASP run's network: ``\"paper\"`` (Supplementary III's "
        "'theta = 0.1' per spike, read as 0.1 mV, Diehl & Cook's unit, and its decay time "
        "constant 10^8 ms, in place of ``[network] theta_plus_V``, ``tau_theta_s``) or "
        "``\"network\"`` (the network's own, Diehl & Cook's 0.05 mV and 10^7 ms by default).",
        choices=HOMEOSTASIS,
    )

    name = "asp"
    presets = PRESETS

    @property
    def tau_acc_s(self) -> float:
        """Accumulative pre trace time constant, ``10 tau_rec``."""
        return 10.0 * self.tau_rec_s

    @property
    def tau_post_s(self) -> float:
        """Post trace time constant, ``2 tau_acc``."""
        return 2.0 * self.tau_acc_s

    @classmethod
    def from_preset(cls, preset: str = "paper", **values: object) -> ASPParams:
        """The record of ``preset`` (:data:`PRESETS`) with ``values`` overriding it.

        Raises
        ------
        ConfigError
            An unknown preset or field, or a value out of its range, naming ``asp.<field>``.
        """
        from xbar import schema
        from xbar.errors import ConfigError

        if preset not in PRESETS:
            raise ConfigError(
                f"must be one of {', '.join(map(repr, PRESETS))} (got {preset!r})",
                field="asp.preset",
                value=preset,
            )
        table = {**PRESETS[preset], **values, "preset": preset}
        return schema.build(cls, table, source="", prefix="asp", error=ConfigError)

    def network_overrides(self) -> dict[str, float]:
        """The network parameters the ASP run's network takes from this record: the paper's
        homeostasis with ``homeostasis = "paper"``, else none."""
        if self.homeostasis == "paper":
            return {"theta_plus_V": PAPER_THETA_PLUS_V, "tau_theta_s": PAPER_TAU_THETA_S}
        return {}

    def check(self) -> list[tuple[str, str]]:
        """Problems between fields, as ``(field name, message)`` pairs (none: ``[]``)."""
        if self.w_base is not None and not self.w_base <= self.w_max:
            return [("w_base", f"must be <= w_max = {self.w_max:g} (got {self.w_base:g})")]
        return []


class ASPConstants(NamedTuple):
    """ASP's constants in compiled code: the fields of :class:`ASPParams` (``w_base`` resolved),
    the threshold above rest ``v_th_rel_V`` of the network, and the choices as flags."""

    tau_rec_s: float
    tau_acc_s: float
    tau_post_s: float
    eta0: float
    offset: float
    k_const: float
    w_max: float
    alpha: float
    tau_leak_s: float
    post_eps: float
    w_base: float
    v_th_rel_V: float
    slow: bool
    tau_recency_s: float
    theta_significance: bool
    forget_theta: bool


class ASPTraces(NamedTuple):
    """ASP's traces (Supplementary III, eqs. 1-3).

    Attributes
    ----------
    pre_last
        ``(n_in,)`` int64: each input's last spike step (``Pre_rec``, set to 1 at a spike, is
        ``exp(-(step - pre_last) dt / tau_rec)``).
    pre_acc
        ``(n_in,)``: ``Pre_acc`` (``+= 1`` at a spike) as it was at step ``pre_acc_step``.
    pre_acc_step
        ``(n_in,)`` int64: the step ``pre_acc`` was last brought to.
    post
        ``(n_exc,)``: ``Post``, ``+= 1`` at a post spike, ``tau_post_s``.
    post_slow
        ``(n_exc,)``: the slow recency trace, ``+= 1`` at a post spike, ``tau_recency_s``
        (kept only with ``recency = "slow"``).
    """

    pre_last: np.ndarray
    pre_acc: np.ndarray
    pre_acc_step: np.ndarray
    post: np.ndarray
    post_slow: np.ndarray


def asp_constants(params: ASPParams, net: NetworkTerms) -> ASPConstants:
    """ASP's constants for the compiled loop.

    Parameters
    ----------
    params
        The rule's parameters.
    net
        The network's flat weight (the baseline where ``params.w_base`` is ``None``) and
        threshold above rest (the significance factor's ``V_th_rel``).

    Returns
    -------
    ASPConstants
        The string choices as flags: ``slow`` (``recency = "slow"``) and
        ``theta_significance`` (``significance = "theta"``).
    """
    return constants_from(
        ASPConstants,
        params,
        w_base=net.w_flat if params.w_base is None else params.w_base,
        v_th_rel_V=net.v_th_rel_V,
        slow=params.recency == "slow",
        theta_significance=params.significance == "theta",
    )


def asp_traces(n_inputs: int, n_neurons: int) -> ASPTraces:
    """ASP's traces before any spike: ``(n_inputs,)`` and ``(n_neurons,)`` arrays."""
    return ASPTraces(
        np.full(n_inputs, NEVER, dtype=np.int64),
        np.zeros(n_inputs),
        np.zeros(n_inputs, dtype=np.int64),
        np.zeros(n_neurons),
        np.zeros(n_neurons),
    )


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
    return eta0 / post * (pre_rec - offset) - k_const / 2.0**pre_acc


@numba.njit(cache=True)
def leak_exponent(post0, duration_s, tau_post_s, tau_leak_s, alpha, post_eps, thresh_scale):
    r"""Integrated leak rate :math:`\Lambda = \int_0^T \alpha/\tau_{leak}(t)\,dt` of eq. 5.

    With ``Post(t) = P e^{-t/tau_post}`` and ``tau_leak = tau_leak_s (Post + eps) s``
    (``s`` = ``thresh_scale`` = ``(V_th_rel + theta) / V_th_rel``)::

        Lambda = alpha / (tau_leak_s s eps)
                 * [T + tau_post ln((P e^{-T/tau_post} + eps) / (P + eps))]

    so that ``w(T) - w_base = (w(0) - w_base) exp(-Lambda)`` exactly.
    """
    if duration_s <= 0.0 or alpha == 0.0:
        return 0.0
    p_end = post0 * math.exp(-duration_s / tau_post_s)
    log_ratio = math.log((p_end + post_eps) / (post0 + post_eps))
    integral = (duration_s + tau_post_s * log_ratio) / post_eps
    return alpha * integral / (tau_leak_s * thresh_scale)


@numba.njit(cache=True, inline="always")
def recency_trace(rc, post, post_slow):
    """The trace ``tau_leak`` reads (``Post`` or the slow trace) and its time constant."""
    if rc.slow:
        return post_slow, rc.tau_recency_s
    return post, rc.tau_post_s


@numba.njit(cache=True, inline="always")
def neuron_leak_exponent(rc, recency, tau_recency_s, theta, duration_s):
    """Eq. 5's integrated leak rate over ``duration_s`` for a neuron whose recency trace
    starts at ``recency`` (time constant ``tau_recency_s``) and whose threshold is ``theta``."""
    scale = (rc.v_th_rel_V + theta) / rc.v_th_rel_V if rc.theta_significance else 1.0
    return leak_exponent(
        recency, duration_s, tau_recency_s, rc.tau_leak_s, rc.alpha, rc.post_eps, scale
    )


@hooks.trace_factors.implement(ASPConstants)
def _trace_factors(rc, t_s):
    slow = math.exp(-t_s / rc.tau_recency_s) if rc.slow else 1.0
    return math.exp(-t_s / rc.tau_post_s), slow


@hooks.decay_traces.implement(ASPConstants)
def _decay_traces(rc, traces, factors):
    hooks.scale_pair(traces.post, traces.post_slow, factors)


@hooks.on_pre.implement(ASPConstants)
def on_pre(rc, traces, i, step, dt_s, dw_row):
    """A pre spike of input ``i``: ``Pre_acc += 1``, ``Pre_rec = 1`` (no weight changes)."""
    acc = traces.pre_acc
    acc[i] = acc[i] * math.exp(-(step - traces.pre_acc_step[i]) * dt_s / rc.tau_acc_s) + 1.0
    traces.pre_acc_step[i] = step
    traces.pre_last[i] = step
    return False


@hooks.on_post.implement(ASPConstants)
def on_post(rc, traces, j, step, dt_s, w, dw_col):
    """A post spike of neuron ``j``: ``Post += 1`` (and the slow trace), then the recovery
    phase, eq. 4 (:func:`recovery_dw`), for every input."""
    post_trace = traces.post
    slow = traces.post_slow
    pre_last = traces.pre_last
    acc = traces.pre_acc
    acc_step = traces.pre_acc_step
    post_trace[j] += 1.0
    if rc.slow:
        slow[j] += 1.0
    post = post_trace[j]
    for i in range(dw_col.size):
        pre_rec = math.exp(-(step - pre_last[i]) * dt_s / rc.tau_rec_s)
        a = acc[i] * math.exp(-(step - acc_step[i]) * dt_s / rc.tau_acc_s)
        dw_col[i] = recovery_dw(pre_rec, a, post, rc.eta0, rc.offset, rc.k_const)
    return True


@hooks.has_decay_phase.implement(ASPConstants)
def _has_decay_phase(rc):
    return rc.alpha > 0.0


@hooks.begin_presentation.implement(ASPConstants)
def _begin_presentation(rc, traces, start):
    post = traces.post
    slow = traces.post_slow
    for j in range(start.size):
        start[j] = recency_trace(rc, post[j], slow[j])[0]


@hooks.presentation_leak.implement(ASPConstants)
def _presentation_leak(rc, traces, start, counts, theta, duration_s, lam):
    """The decay phase over a presentation acts on the neurons that stayed silent, from their
    recency trace at its start."""
    tau_r = recency_trace(rc, 0.0, 0.0)[1]
    any_leak = False
    for j in range(lam.size):
        lam[j] = 0.0
        if (counts[j] == 0) & (rc.alpha > 0.0):
            lam[j] = neuron_leak_exponent(rc, start[j], tau_r, theta[j], duration_s)
            any_leak |= lam[j] > 0.0
    return any_leak


@hooks.rest_leak.implement(ASPConstants)
def _rest_leak(rc, traces, theta, duration_s, lam):
    post = traces.post
    slow = traces.post_slow
    any_leak = False
    for j in range(lam.size):
        lam[j] = 0.0
        if rc.alpha > 0.0:
            trace, tau_r = recency_trace(rc, post[j], slow[j])
            lam[j] = neuron_leak_exponent(rc, trace, tau_r, theta[j], duration_s)
            any_leak |= lam[j] > 0.0
    return any_leak


@hooks.decay_baseline.implement(ASPConstants)
def _decay_baseline(rc):
    return rc.w_base


@hooks.forget.implement(ASPConstants)
def _forget(rc, theta, lam):
    """With ``forget_theta``: ``theta -> theta exp(-lam)``."""
    if rc.forget_theta:
        for j in range(theta.size):
            theta[j] *= math.exp(-lam[j])

"""The excitatory and inhibitory LIF populations in compiled code: constants, state, update.

Integration within a step follows Brian2's ``exponential_euler`` scheme: the conductances
decay exactly and the membrane relaxes exactly toward the instantaneous equilibrium
``(E_rest + ge E_exc + gi E_inh) / (1 + ge + gi)`` with rate ``(1 + ge + gi) / tau`` (exact for
constant conductances).  Conductances are in units of the leak conductance.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from xbar.compiled import constants_from
from xbar.errors import ConfigError
from xbar.learning.hooks import NEVER
from xbar.snn.params import NetworkParams


class NeuronConstants(NamedTuple):
    """The network's constants in compiled code: the fields of :class:`NetworkParams` of these
    names, the refractory periods in steps and the resolved input gain."""

    dt_s: float
    tau_exc_s: float
    e_rest_exc_V: float
    e_exc_V: float
    e_inh_exc_V: float
    v_thresh_exc_V: float
    v_reset_exc_V: float
    ref_exc_steps: int
    tau_ge_s: float
    tau_gi_s: float
    theta_plus_V: float
    tau_theta_s: float
    tau_inh_s: float
    e_rest_inh_V: float
    e_inh_inh_V: float
    v_thresh_inh_V: float
    v_reset_inh_V: float
    ref_inh_steps: int
    w_ei: float
    w_ie: float
    input_gain: float


class Neurons(NamedTuple):
    """The state of the two populations, each ``(n_exc,)``.

    Attributes
    ----------
    v_e, ge_e, gi_e
        Excitatory membrane (V) and conductances.
    theta
        Excitatory adaptive thresholds (V).
    last_e
        int64: each excitatory neuron's last spike step (:data:`NEVER` before the first).
    v_i, ge_i, gi_i, last_i
        The same of the inhibitory neurons.
    """

    v_e: np.ndarray
    ge_e: np.ndarray
    gi_e: np.ndarray
    theta: np.ndarray
    last_e: np.ndarray
    v_i: np.ndarray
    ge_i: np.ndarray
    gi_i: np.ndarray
    last_i: np.ndarray


def neuron_constants(p: NetworkParams) -> NeuronConstants:
    """The compiled loop's constants of resolved network parameters.

    Parameters
    ----------
    p
        Network parameters resolved for an input count (:meth:`NetworkParams.resolve`).

    Returns
    -------
    NeuronConstants

    Raises
    ------
    ConfigError
        If ``p`` is not resolved (no input gain).
    """
    if p.input_gain is None:
        raise ConfigError("parameters must be resolved for an input count first (resolve())")
    return constants_from(
        NeuronConstants,
        p,
        ref_exc_steps=round(p.t_ref_exc_s / p.dt_s),
        ref_inh_steps=round(p.t_ref_inh_s / p.dt_s),
    )


def rested_neurons(p: NetworkParams, theta: np.ndarray | None = None) -> Neurons:
    """Both populations at rest, no spikes; thresholds ``theta`` (copied) or zero."""
    n = p.n_exc
    return Neurons(
        np.full(n, p.e_rest_exc_V),
        np.zeros(n),
        np.zeros(n),
        np.zeros(n) if theta is None else np.array(theta, dtype=np.float64),
        np.full(n, NEVER, dtype=np.int64),
        np.full(n, p.e_rest_inh_V),
        np.zeros(n),
        np.zeros(n),
        np.full(n, NEVER, dtype=np.int64),
    )


@numba.njit(cache=True, inline="always")
def expm(x):
    """``exp(-x)`` for ``x >= 0``; a 6-term series below 0.1 (relative error < 2e-9)."""
    if x < 0.1:
        return 1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x * (1.0 / 120.0)))))
    return math.exp(-x)


@numba.njit(cache=True, inline="always")
def v_step(v, ge, gi, e_rest, e_exc, e_inh, dt_over_tau):
    """The membrane after one step of the exponential-Euler scheme (module notes)."""
    if ge == 0.0 and gi == 0.0:
        return e_rest + (v - e_rest) * expm(dt_over_tau)
    g = 1.0 + ge + gi
    v_inf = (e_rest + ge * e_exc + gi * e_inh) / g
    return v_inf + (v - v_inf) * expm(dt_over_tau * g)


@numba.njit(cache=True, inline="always")
def pulse(v, qe, qi, e_exc, e_inh, tau):
    """Membrane after the remaining conductance pulses (charges ``qe``, ``qi``, in s).

    The pulses last ~ms << tau, so they act as ``dv/dt = -(g(t)/tau)(v - E)``:
    ``v -> E_eff + (v - E_eff) exp(-(qe + qi)/tau)``.
    """
    q = qe + qi
    if q <= 0.0:
        return v
    e_eff = (qe * e_exc + qi * e_inh) / q
    return e_eff + (v - e_eff) * math.exp(-q / tau)

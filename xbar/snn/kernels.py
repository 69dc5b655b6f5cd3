"""The network's compiled (numba) time-step loop, its rest in closed form, batched inference.

Nothing here is public API: :mod:`xbar.snn.network` packs the constants and state and calls
these.  Every loop over neurons and synapses is compiled; Python does per-image work only
(drawing Poisson spike events, the boost retry).  The loop knows the neurons (their constants
:class:`~xbar.snn.neurons.NeuronConstants` and state :class:`~xbar.snn.neurons.Neurons`); it
reaches the learning rule only through the hooks of :mod:`xbar.learning.hooks` (on the rule's
constants and traces) and the weight store only through the entry points of
:mod:`xbar.synapses.seam` (on the store's state record).  numba compiles it once per pair of
rule and store classes.

Within a step the schedule is Brian2's: state update (:func:`~xbar.snn.neurons.v_step`),
thresholds, synaptic events (input -> excitatory, then excitatory -> inhibitory -> every
other excitatory neuron), resets.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np

from xbar.learning import hooks
from xbar.learning.hooks import NEVER, NoRule
from xbar.snn.neurons import Neurons, pulse, v_step
from xbar.synapses import seam


class Scratch(NamedTuple):
    """What a presentation keeps across a paused and resumed call of :func:`run_image`.

    Attributes
    ----------
    counts
        ``(n_exc,)`` int64: the presentation's excitatory spike counts.
    start
        ``(n_exc,)``: what the rule's decay phase noted at the presentation's start.
    pre_active
        ``(n_in,)`` bool: the inputs that spike in the presentation.
    lam_total
        ``(n_exc,)``: the decay exponents each neuron's synapses received since the tally was
        last zeroed (presentations and rests; :func:`tally_decay`).
    log_keep
        ``(n_exc,)``: the sum over those decay phases of ``ln(d_after / d_before)``, ``d`` the
        column's distance from the baseline (:data:`xbar.synapses.seam.pattern_distance`):
        ``1 - exp(log_keep)`` is the fraction of the pattern the decay removed.
    dist_before, dist_after
        ``(n_exc,)`` scratch of :func:`tally_decay`.
    """

    counts: np.ndarray
    start: np.ndarray
    pre_active: np.ndarray
    lam_total: np.ndarray
    log_keep: np.ndarray
    dist_before: np.ndarray
    dist_after: np.ndarray


def new_scratch(n_inputs: int, n_neurons: int) -> Scratch:
    """Zeroed :class:`Scratch` for ``n_inputs`` inputs and ``n_neurons`` neurons."""
    return Scratch(
        np.zeros(n_neurons, dtype=np.int64),
        np.zeros(n_neurons),
        np.zeros(n_inputs, np.bool_),
        *(np.zeros(n_neurons) for _ in range(4)),
    )


@numba.njit(cache=True)
def tally_decay(scratch, lam):
    """Add one decay phase of exponents ``lam`` to the tally (:class:`Scratch`), its realised
    removal from ``dist_before`` and ``dist_after`` (a column already at the baseline, or
    one that did not leak, adds nothing to ``log_keep``)."""
    for j in range(lam.size):
        scratch.lam_total[j] += lam[j]
        d0 = scratch.dist_before[j]
        if lam[j] > 0.0 and d0 > 0.0:
            scratch.log_keep[j] += math.log(max(scratch.dist_after[j], 1e-300) / d0)


@numba.njit(cache=True)
def run_image(ev_ptr, ev_inp, n_from, s0, net, rule, traces, neurons, store, scratch, learn, adapt):
    """Present one image from step ``n_from`` on; returns the next step to run (the image's
    step count ``ev_ptr.size - 1`` when it is done, less when the store asked for a pause).

    ``ev_inp[ev_ptr[n]:ev_ptr[n+1]]`` are the inputs that spike at step ``n`` of the image,
    which starts at the network's step ``s0``.  ``net`` are the neuron constants, ``rule`` and
    ``traces`` the rule's constants and traces, ``neurons`` the populations' state, ``store``
    the weight store's state record, ``scratch`` a :class:`Scratch`; all are updated in place.
    With ``learn`` the rule's changes are carried out by the store and a decay phase follows
    the presentation; with ``adapt`` the thresholds adapt.
    """
    n_steps = ev_ptr.size - 1
    counts = scratch.counts
    n_in, n_exc = seam.programmed(store).shape
    dt = net.dt_s
    dte = dt / net.tau_exc_s
    dti = dt / net.tau_inh_s
    dge = math.exp(-dt / net.tau_ge_s)
    dgi = math.exp(-dt / net.tau_gi_s)
    dth = math.exp(-dt / net.tau_theta_s)
    ref_e = net.ref_exc_steps
    ref_i = net.ref_inh_steps
    gain = net.input_gain
    factors = hooks.trace_factors(rule, dt)
    v_e, ge_e, gi_e, theta, last_e, v_i, ge_i, gi_i, last_i = neurons
    spk_e = np.empty(n_exc, dtype=np.int64)
    spk_i = np.empty(n_exc, dtype=np.int64)
    held = np.zeros(seam.held_size(store, n_exc))
    dw_row = np.zeros(n_exc)
    dw_col = np.zeros(n_in)
    decaying = learn & hooks.has_decay_phase(rule)
    if n_from == 0:
        for j in range(n_exc):
            counts[j] = 0
        if decaying:
            hooks.begin_presentation(rule, traces, scratch.start)
            for i in range(n_in):
                scratch.pre_active[i] = False
            for q in range(ev_ptr[0], ev_ptr[n_steps]):
                scratch.pre_active[ev_inp[q]] = True
    for n in range(n_from, n_steps):
        if learn and seam.pause_before_step(store):
            return n
        s = s0 + n
        t_s = s * dt
        # 1. state update
        for j in range(n_exc):
            if s - last_e[j] >= ref_e:
                v_e[j] = v_step(
                    v_e[j], ge_e[j], gi_e[j], net.e_rest_exc_V, net.e_exc_V, net.e_inh_exc_V, dte
                )
            # conductances below 1e-12 (in units of the leak) are flushed to 0
            ge_e[j] = ge_e[j] * dge if ge_e[j] > 1e-12 else 0.0
            gi_e[j] = gi_e[j] * dgi if gi_e[j] > 1e-12 else 0.0
            if s - last_i[j] >= ref_i:
                v_i[j] = v_step(
                    v_i[j], ge_i[j], gi_i[j], net.e_rest_inh_V, net.e_exc_V, net.e_inh_inh_V, dti
                )
            ge_i[j] = ge_i[j] * dge if ge_i[j] > 1e-12 else 0.0
            gi_i[j] = gi_i[j] * dgi if gi_i[j] > 1e-12 else 0.0
        if adapt:
            for j in range(n_exc):
                theta[j] *= dth
        if learn:
            hooks.decay_traces(rule, traces, factors)
        # 2. thresholds
        ne = 0
        ni = 0
        for j in range(n_exc):
            if s - last_e[j] >= ref_e and v_e[j] > net.v_thresh_exc_V + theta[j]:
                spk_e[ne] = j
                ne += 1
            if s - last_i[j] >= ref_i and v_i[j] > net.v_thresh_inh_V:
                spk_i[ni] = j
                ni += 1
        # 3. synaptic events: input -> exc (with the pre-spike part of the rule)
        lo = ev_ptr[n]
        hi = ev_ptr[n + 1]
        for q in range(lo, hi):
            i = ev_inp[q]
            seam.read_row(store, i, gain, ge_e, held, learn)
            if learn and hooks.on_pre(rule, traces, i, s, dt, dw_row):
                seam.apply_row(store, i, dw_row, t_s)
        seam.finish_read(store, ev_inp, lo, hi, gain, ge_e, held)
        # exc -> inh one-to-one; the post-spike part of the rule
        for q in range(ne):
            j = spk_e[q]
            ge_i[j] += net.w_ei
            counts[j] += 1
            if learn and hooks.on_post(rule, traces, j, s, dt, seam.programmed(store), dw_col):
                seam.apply_column(store, j, dw_col, t_s)
        # inh -> every other exc
        for q in range(ni):
            j = spk_i[q]
            for k in range(n_exc):
                if k != j:
                    gi_e[k] += net.w_ie
        # 4. resets
        for q in range(ne):
            j = spk_e[q]
            v_e[j] = net.v_reset_exc_V
            last_e[j] = s
            if adapt:
                theta[j] += net.theta_plus_V
        for q in range(ni):
            j = spk_i[q]
            v_i[j] = net.v_reset_inh_V
            last_i[j] = s
        if learn and seam.pause_after_step(store):
            return n + 1
    if decaying:
        # the decay phase over the presentation, on the synapses of the inputs that stayed
        # silent throughout it
        duration = n_steps * dt
        lam = np.zeros(n_exc)
        if hooks.presentation_leak(rule, traces, scratch.start, counts, theta, duration, lam):
            silent = np.empty(n_in, dtype=np.bool_)
            for i in range(n_in):
                silent[i] = not scratch.pre_active[i]
            base = hooks.decay_baseline(rule)
            seam.pattern_distance(store, base, scratch.dist_before)
            seam.decay(store, lam, base, s0 * dt, duration, silent, False)
            seam.pattern_distance(store, base, scratch.dist_after)
            tally_decay(scratch, lam)
        hooks.forget(rule, theta, lam)
    return n_steps


@numba.njit(cache=True)
def rest(net, rule, traces, neurons, duration_s, learn, adapt):
    """Advance the neurons and traces over a rest period (no input) in closed form.

    The conductances, traces and adaptive thresholds decay exactly; the membranes relax
    exactly toward rest after the still-decaying conductances have acted as short pulses
    (:func:`~xbar.snn.neurons.pulse`; error of order ``(tau_g / tau) * g tau_g / tau``, below
    0.02 mV in the tests); spikes during the rest are neglected (the input is off and the
    conductances decay within a few ms).  A rest's decay phase is the network's, through its
    store, before this.
    """
    v_e, ge_e, gi_e, theta, last_e, v_i, ge_i, gi_i, last_i = neurons
    T = duration_s
    # charge per unit conductance the time-stepped scheme delivers from a
    # conductance decaying from 1 (held constant over each step): dt / (1 - e^{-dt/tau_g})
    qe_unit = net.dt_s / (1.0 - math.exp(-net.dt_s / net.tau_ge_s))
    qi_unit = net.dt_s / (1.0 - math.exp(-net.dt_s / net.tau_gi_s))
    fe = math.exp(-T / net.tau_exc_s)
    fi = math.exp(-T / net.tau_inh_s)
    for j in range(v_e.size):
        v1 = pulse(
            v_e[j],
            ge_e[j] * qe_unit,
            gi_e[j] * qi_unit,
            net.e_exc_V,
            net.e_inh_exc_V,
            net.tau_exc_s,
        )
        v_e[j] = net.e_rest_exc_V + (v1 - net.e_rest_exc_V) * fe
        v1 = pulse(
            v_i[j],
            ge_i[j] * qe_unit,
            gi_i[j] * qi_unit,
            net.e_exc_V,
            net.e_inh_inh_V,
            net.tau_inh_s,
        )
        v_i[j] = net.e_rest_inh_V + (v1 - net.e_rest_inh_V) * fi
        ge_e[j] *= math.exp(-T / net.tau_ge_s)
        gi_e[j] *= math.exp(-T / net.tau_gi_s)
        ge_i[j] *= math.exp(-T / net.tau_ge_s)
        gi_i[j] *= math.exp(-T / net.tau_gi_s)
    if adapt:
        ft = math.exp(-T / net.tau_theta_s)
        for j in range(theta.size):
            theta[j] *= ft
    if learn:
        hooks.decay_traces(rule, traces, hooks.trace_factors(rule, T))


@numba.njit(cache=True)
def _infer_image(store, ev_ptr, ev_inp, b, n_steps, net, theta, counts):
    """Image ``b`` of a batch from rest (no learning, frozen ``theta``) into ``counts[b]``."""
    n_exc = theta.size
    neurons = Neurons(
        np.full(n_exc, net.e_rest_exc_V),
        np.zeros(n_exc),
        np.zeros(n_exc),
        theta.copy(),
        np.full(n_exc, NEVER, dtype=np.int64),
        np.full(n_exc, net.e_rest_inh_V),
        np.zeros(n_exc),
        np.zeros(n_exc),
        np.full(n_exc, NEVER, dtype=np.int64),
    )
    no_tally = np.zeros(1)  # inference has no decay phase
    scratch = Scratch(
        np.zeros(n_exc, dtype=np.int64),
        np.zeros(1),
        np.zeros(1, dtype=np.bool_),
        no_tally,
        no_tally,
        no_tally,
        no_tally,
    )
    lo = b * n_steps
    traces = hooks.NoTraces(np.zeros(0))
    run_image(
        ev_ptr[lo : lo + n_steps + 1],
        ev_inp,
        0,
        0,
        net,
        NoRule(),
        traces,
        neurons,
        store,
        scratch,
        False,
        False,
    )
    for j in range(n_exc):
        counts[b, j] = scratch.counts[j]


# The batched inference kernels.  Each is its own top-level function (not one Python
# function compiled twice): numba's cache index is keyed by the function's name, source
# line and signature, not by ``parallel``, so twins of one function would load each
# other's machine code from the cache.


@numba.njit(cache=True, parallel=True)
def infer_batch(store, ev_ptr, ev_inp, n_images, n_steps, net, theta, counts):
    """Present ``n_images`` images independently and in parallel (no learning, frozen
    ``theta``); for reads that draw no random numbers.

    ``ev_ptr`` has ``n_images * n_steps + 1`` entries: the events of image ``b`` at step
    ``n`` are ``ev_inp[ev_ptr[b*n_steps+n]:ev_ptr[b*n_steps+n+1]]``.  Each image starts from
    rest.  ``counts`` is ``(n_images, n_exc)``.  Every read goes through the store.
    """
    for b in numba.prange(n_images):
        _infer_image(store, ev_ptr, ev_inp, b, n_steps, net, theta, counts)


@numba.njit(cache=True)
def infer_serial(store, ev_ptr, ev_inp, n_images, n_steps, net, theta, counts):
    """:func:`infer_batch` one image after another (reads with read noise draw from one
    generator, so their order is fixed)."""
    for b in range(n_images):
        _infer_image(store, ev_ptr, ev_inp, b, n_steps, net, theta, counts)

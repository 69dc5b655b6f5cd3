"""The network's time-step loop in plain NumPy, through the :class:`WeightStore` interface.

This is the path for weight stores that do not offer the compiled loop's ``kernel_state``:
every access to the input -> excitatory synapses goes through ``forward`` (the conductance
increments of this step's input spikes), ``update`` (a rule's weight change), ``decay`` (a
decay phase) and ``weights`` (for the weight-dependent rules); the normalisation and the rest
are the network's.  The rule's arithmetic is the rule's own compiled hooks
(:mod:`xbar.learning.hooks`), called from Python; the neurons are vectorised over the
population and step in Python once per time step, so this is slower than the compiled loop of
:mod:`xbar.snn.kernels`, which it reproduces for an ideal store (tested).  One difference: two
spikes of one input in the same step count once for the rule's pre-spike update.
"""

from __future__ import annotations

import numpy as np

from xbar.learning import hooks
from xbar.synapses.interface import WeightStore


def _v(v, ge, gi, e_rest, e_exc, e_inh, dt_over_tau):
    g = 1.0 + ge + gi
    v_inf = (e_rest + ge * e_exc + gi * e_inh) / g
    return v_inf + (v - v_inf) * np.exp(-dt_over_tau * g)


def run_image(
    store: WeightStore, ev_ptr, ev_inp, s0, net, rule, st, counts, learn, adapt, tally=None
) -> None:
    """Same contract as :func:`xbar.snn.kernels.run_image`, with a :class:`WeightStore`.

    ``st`` is a :class:`xbar.snn.network.NetworkState` (updated in place), ``counts`` the
    ``(n_exc,)`` spike counts it fills, ``tally`` a :class:`xbar.snn.kernels.Scratch` whose
    decay tally the presentation's decay phase adds to (``None``: none kept).
    """
    n_steps = len(ev_ptr) - 1
    n_in, n_exc = store.n_inputs, store.n_outputs
    nu, tr = st.neurons, st.traces
    dt = net.dt_s
    dge, dgi = np.exp(-dt / net.tau_ge_s), np.exp(-dt / net.tau_gi_s)
    dth = np.exp(-dt / net.tau_theta_s)
    factors = hooks.trace_factors(rule, dt)
    counts[:] = 0
    decaying = learn and hooks.has_decay_phase(rule)
    start = np.zeros(n_exc)
    if decaying:
        hooks.begin_presentation(rule, tr, start)
        pre_active = np.zeros(n_in, dtype=bool)
        pre_active[ev_inp[ev_ptr[0] : ev_ptr[n_steps]]] = True
    spikes = np.zeros(n_in)
    dw_row = np.zeros(n_exc)
    dw_col = np.zeros(n_in)
    for n in range(n_steps):
        s = s0 + n
        free_e = s - nu.last_e >= net.ref_exc_steps
        free_i = s - nu.last_i >= net.ref_inh_steps
        nu.v_e[free_e] = _v(
            nu.v_e,
            nu.ge_e,
            nu.gi_e,
            net.e_rest_exc_V,
            net.e_exc_V,
            net.e_inh_exc_V,
            dt / net.tau_exc_s,
        )[free_e]
        nu.v_i[free_i] = _v(
            nu.v_i,
            nu.ge_i,
            nu.gi_i,
            net.e_rest_inh_V,
            net.e_exc_V,
            net.e_inh_inh_V,
            dt / net.tau_inh_s,
        )[free_i]
        for g, f in ((nu.ge_e, dge), (nu.gi_e, dgi), (nu.ge_i, dge), (nu.gi_i, dgi)):
            g *= f
            g[g <= 1e-12 * f] = 0.0
        if adapt:
            nu.theta[...] *= dth
        if learn:
            hooks.decay_traces(rule, tr, factors)
        fire_e = np.flatnonzero(free_e & (nu.v_e > net.v_thresh_exc_V + nu.theta))
        fire_i = np.flatnonzero(free_i & (nu.v_i > net.v_thresh_inh_V))
        idx = ev_inp[ev_ptr[n] : ev_ptr[n + 1]]
        if idx.size:
            spikes[:] = 0.0
            np.add.at(spikes, idx, 1.0)
            nu.ge_e[...] += net.input_gain * store.forward(spikes)
            if learn:
                dw = np.zeros((n_in, n_exc))
                changed = False
                for i in np.unique(idx):
                    if hooks.on_pre(rule, tr, int(i), s, dt, dw_row):
                        dw[i] = dw_row
                        changed = True
                if changed:
                    store.update(dw, t_s=s * dt)
        if fire_e.size:
            nu.ge_i[fire_e] += net.w_ei
            counts[fire_e] += 1
            if learn:
                dw = np.zeros((n_in, n_exc))
                w = store.weights()
                changed = False
                for j in fire_e:
                    if hooks.on_post(rule, tr, int(j), s, dt, w, dw_col):
                        dw[:, j] = dw_col
                        changed = True
                if changed:
                    store.update(dw, t_s=s * dt)
        if fire_i.size:
            inh = np.zeros(n_exc)
            inh[fire_i] = net.w_ie
            nu.gi_e[...] += inh.sum() - inh  # every other excitatory neuron
        nu.v_e[fire_e] = net.v_reset_exc_V
        nu.last_e[fire_e] = s
        if adapt:
            nu.theta[fire_e] += net.theta_plus_V
        nu.v_i[fire_i] = net.v_reset_inh_V
        nu.last_i[fire_i] = s
    if decaying:
        lam = np.zeros(n_exc)
        duration = n_steps * dt
        if hooks.presentation_leak(rule, tr, start, counts, nu.theta, duration, lam):
            base = hooks.decay_baseline(rule)
            before = np.abs(store.weights() - base).sum(axis=0)
            store.decay(duration, lam, w_base=base, rows=~pre_active, t_s=s0 * dt)
            if tally is not None:
                from xbar.snn.kernels import tally_decay

                tally.dist_before[:] = before
                tally.dist_after[:] = np.abs(store.weights() - base).sum(axis=0)
                tally_decay(tally, lam)
        hooks.forget(rule, nu.theta, lam)

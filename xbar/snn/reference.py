"""The network's time-step loop in plain NumPy, through the :class:`WeightStore` interface.

This is the path for weight stores that do not offer the compiled loop's
``kernel_state``: every access to the input -> excitatory synapses goes through
``forward`` (the conductance increments of this step's input spikes), ``update``
(a rule's weight change), ``decay`` (ASP's decay phase) and ``weights`` (for the
weight-dependent rules); the normalisation and the rest are the network's.  It
is vectorised over neurons and synapses and steps in Python once per time step,
so it is slower than the compiled loop of :mod:`xbar.snn.kernels`, which it
reproduces for an ideal store (tested).  One difference: two spikes of one
input in the same step count once for the rule's pre-spike update.
"""

from __future__ import annotations

import numpy as np

from xbar.learning import asp as A
from xbar.learning import powerlaw as PW
from xbar.learning import stdp as S
from xbar.learning.rules import RULE_ASP, RULE_POWERLAW, RULE_STDP
from xbar.snn import kernels as K
from xbar.snn.synapses import WeightStore


def _v(v, ge, gi, e_rest, e_exc, e_inh, dt_over_tau):
    g = 1.0 + ge + gi
    v_inf = (e_rest + ge * e_exc + gi * e_inh) / g
    return v_inf + (v - v_inf) * np.exp(-dt_over_tau * g)


def run_image(
    store: WeightStore, ev_ptr, ev_inp, n_steps, s0, nc, rule, rc, learn, adapt, st, counts
) -> None:
    """Same contract as :func:`xbar.snn.kernels.run_image`, with a :class:`WeightStore`.

    ``st`` is a :class:`xbar.snn.network.NetworkState` (updated in place).
    """
    n_in, n_exc = store.n_inputs, store.n_outputs
    dt = nc[K.DT]
    dge, dgi = np.exp(-dt / nc[K.TAU_GE]), np.exp(-dt / nc[K.TAU_GI])
    dth = np.exp(-dt / nc[K.TAU_THETA])
    ref_e, ref_i = int(nc[K.REF_E]), int(nc[K.REF_I])
    if rule == RULE_STDP:
        dp1, dp2 = np.exp(-dt / rc[S.RC_TAU_POST1]), np.exp(-dt / rc[S.RC_TAU_POST2])
    elif rule == RULE_ASP:
        dp1, dp2 = np.exp(-dt / rc[A.RC_TAU_POST]), A.slow_trace_decay(rc, dt)
    else:
        dp1 = dp2 = 1.0
    counts[:] = 0
    asp_decay = learn and rule == RULE_ASP and rc[A.RC_ALPHA] > 0.0
    if asp_decay:
        post_start = A.recency_trace(rc, st.post1, st.post2)[0].copy()
        pre_active = np.zeros(n_in, dtype=bool)
        pre_active[ev_inp[ev_ptr[0] : ev_ptr[n_steps]]] = True
    spikes = np.zeros(n_in)
    for n in range(n_steps):
        s = s0 + n
        free_e = s - st.last_e >= ref_e
        free_i = s - st.last_i >= ref_i
        st.v_e[free_e] = _v(
            st.v_e, st.ge_e, st.gi_e, nc[K.EREST_E], nc[K.EEXC_E], nc[K.EINH_E], dt / nc[K.TAU_E]
        )[free_e]
        st.v_i[free_i] = _v(
            st.v_i, st.ge_i, st.gi_i, nc[K.EREST_I], nc[K.EEXC_I], nc[K.EINH_I], dt / nc[K.TAU_I]
        )[free_i]
        for g, f in ((st.ge_e, dge), (st.gi_e, dgi), (st.ge_i, dge), (st.gi_i, dgi)):
            g *= f
            g[g <= 1e-12 * f] = 0.0
        if adapt:
            st.theta *= dth
        if learn:
            st.post1 *= dp1
            st.post2 *= dp2
        fire_e = np.flatnonzero(free_e & (st.v_e > nc[K.VTH_E] + st.theta))
        fire_i = np.flatnonzero(free_i & (st.v_i > nc[K.VTH_I]))
        idx = ev_inp[ev_ptr[n] : ev_ptr[n + 1]]
        if idx.size:
            spikes[:] = 0.0
            np.add.at(spikes, idx, 1.0)
            st.ge_e += nc[K.GAIN] * store.forward(spikes)
            if learn:
                rows = np.unique(idx)
                if rule == RULE_STDP:
                    dw = np.zeros((n_in, n_exc))
                    dw[rows] = -rc[S.RC_ETA_PRE] * st.post1[None, :]
                    store.update(dw, t_s=s * dt)
                elif rule in (RULE_ASP, RULE_POWERLAW):
                    # accumulating pre trace: ASP's Pre_acc, the power-law rule's x_pre
                    tau_acc = rc[A.RC_TAU_ACC] if rule == RULE_ASP else rc[PW.RC_TAU_PRE]
                    st.pre_acc[rows] = (
                        st.pre_acc[rows] * np.exp(-(s - st.pre_acc_step[rows]) * dt / tau_acc) + 1.0
                    )
                    st.pre_acc_step[rows] = s
                st.pre_last[rows] = s
        if fire_e.size:
            st.ge_i[fire_e] += nc[K.W_EI]
            counts[fire_e] += 1
            if learn and rule in (RULE_STDP, RULE_POWERLAW, RULE_ASP):
                dw = np.zeros((n_in, n_exc))
                if rule == RULE_STDP:
                    pre = np.exp(-(s - st.pre_last) * dt / rc[S.RC_TAU_PRE])
                    dw[:, fire_e] = rc[S.RC_ETA_POST] * pre[:, None] * st.post2[fire_e][None, :]
                    st.post1[fire_e] = 1.0
                    st.post2[fire_e] = 1.0
                elif rule == RULE_POWERLAW:
                    pre = st.pre_acc * np.exp(-(s - st.pre_acc_step) * dt / rc[PW.RC_TAU_PRE])
                    w = store.weights()[:, fire_e]
                    room = np.maximum(rc[PW.RC_W_MAX] - w, 0.0)  # none at or above w_max
                    dw[:, fire_e] = (
                        rc[PW.RC_ETA_POST] * (pre[:, None] - rc[PW.RC_X_TAR]) * room ** rc[PW.RC_MU]
                    )
                else:
                    st.post1[fire_e] += 1.0
                    if rc[A.RC_SLOW]:
                        st.post2[fire_e] += 1.0
                    pre_rec = np.exp(-(s - st.pre_last) * dt / rc[A.RC_TAU_REC])
                    acc = st.pre_acc * np.exp(-(s - st.pre_acc_step) * dt / rc[A.RC_TAU_ACC])
                    dw[:, fire_e] = (
                        rc[A.RC_ETA0]
                        / st.post1[fire_e][None, :]
                        * (pre_rec[:, None] - rc[A.RC_OFFSET])
                        - rc[A.RC_K_CONST] / 2.0 ** acc[:, None]
                    )
                store.update(dw, t_s=s * dt)
        if fire_i.size:
            inh = np.zeros(n_exc)
            inh[fire_i] = nc[K.W_IE]
            st.gi_e += inh.sum() - inh  # every other excitatory neuron
        st.v_e[fire_e] = nc[K.VRESET_E]
        st.last_e[fire_e] = s
        if adapt:
            st.theta[fire_e] += nc[K.THETA_PLUS]
        st.v_i[fire_i] = nc[K.VRESET_I]
        st.last_i[fire_i] = s
    if asp_decay:
        leak = np.zeros(n_exc)
        tau_r = A.recency_trace(rc, 0.0, 0.0)[1]
        for j in np.flatnonzero(counts == 0):
            leak[j] = A.neuron_leak_exponent(rc, post_start[j], tau_r, st.theta[j], n_steps * dt)
        store.decay(n_steps * dt, leak, w_base=rc[A.RC_W_BASE], rows=~pre_active, t_s=s0 * dt)
        if rc[A.RC_FORGET_THETA]:
            st.theta *= np.exp(-leak)

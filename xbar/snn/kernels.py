"""Compiled (numba) kernels of the Diehl & Cook network.

Nothing here is public API: :mod:`xbar.snn.network` packs the parameters and
state and calls these.  Every loop over synapses is inside a compiled function;
Python does per-image work only (drawing Poisson spike events, the boost retry).

Integration within a step follows Brian2's ``exponential_euler`` scheme and its
schedule (state update, thresholds, synaptic events, resets): the conductances
decay exactly and the membrane relaxes exactly toward the instantaneous
equilibrium ``(E_rest + ge E_exc + gi E_inh) / (1 + ge + gi)`` with rate
``(1 + ge + gi) / tau`` (exact for constant conductances).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from xbar.devices import xoshiro as X
from xbar.learning import asp as A
from xbar.learning import powerlaw as PW
from xbar.learning import programming as P
from xbar.learning import stdp as S
from xbar.learning.asp import recovery_dw
from xbar.learning.powerlaw import powerlaw_dw, powerlaw_step
from xbar.learning.rules import RULE_ASP, RULE_POWERLAW, RULE_STDP

# indices into the neuron-constant vector ``nc``
DT, TAU_E, EREST_E, EEXC_E, EINH_E, VTH_E, VRESET_E, REF_E = 0, 1, 2, 3, 4, 5, 6, 7
TAU_GE, TAU_GI, THETA_PLUS, TAU_THETA = 8, 9, 10, 11
TAU_I, EREST_I, EEXC_I, EINH_I, VTH_I, VRESET_I, REF_I = 12, 13, 14, 15, 16, 17, 18
W_EI, W_IE, GAIN = 19, 20, 21
N_NC = 22

# The rule-constant vector ``rc`` is read only through the rule's own named places:
# ``S.RC_*`` (trace STDP), ``PW.RC_*`` (power law), ``A.RC_*`` (ASP); the registry
# :data:`xbar.learning.rules.REGISTRY` builds it.

NEVER = -(10**15)  # "last spike" step of a neuron or input that never spiked


@numba.njit(cache=True, inline="always")
def _expm(x):
    """``exp(-x)`` for ``x >= 0``; a 6-term series below 0.1 (relative error < 2e-9)."""
    if x < 0.1:
        return 1.0 - x * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x * (1.0 / 120.0)))))
    return math.exp(-x)


@numba.njit(cache=True, inline="always")
def _v_step(v, ge, gi, e_rest, e_exc, e_inh, dt_over_tau):
    if ge == 0.0 and gi == 0.0:
        return e_rest + (v - e_rest) * _expm(dt_over_tau)
    g = 1.0 + ge + gi
    v_inf = (e_rest + ge * e_exc + gi * e_inh) / g
    return v_inf + (v - v_inf) * _expm(dt_over_tau * g)


@numba.njit(cache=True, inline="always")
def _post_trace_decay(rule, rc, t):
    """Decay factors over time ``t`` of the two post-synaptic traces a rule keeps."""
    if rule == RULE_STDP:
        return math.exp(-t / rc[S.RC_TAU_POST1]), math.exp(-t / rc[S.RC_TAU_POST2])
    if rule == RULE_ASP:
        return math.exp(-t / rc[A.RC_TAU_POST]), A.slow_trace_decay(rc, t)
    return 1.0, 1.0


@numba.njit(cache=True)
def normalise_columns(w, total):
    """Scale each column (post neuron) of ``w`` to sum to ``total`` (zero columns untouched)."""
    n_in, n_exc = w.shape
    sums = np.zeros(n_exc)
    for i in range(n_in):
        for j in range(n_exc):
            sums[j] += w[i, j]
    for j in range(n_exc):
        sums[j] = total / sums[j] if sums[j] > 0.0 else 1.0
    for i in range(n_in):
        for j in range(n_exc):
            w[i, j] *= sums[j]


@numba.njit(cache=True, inline="always")
def _adc(x, bits, full_scale):
    """A column output (weight units) through a ``bits``-bit ADC over ``[0, full_scale]``."""
    lsb = full_scale / (2.0**bits - 1.0)
    k = np.rint(x / lsb)
    k = 0.0 if k < 0.0 else (2.0**bits - 1.0 if k > 2.0**bits - 1.0 else k)
    return k * lsb


@numba.njit(cache=True)
def run_image(
    w,
    ev_ptr,
    ev_inp,
    n_from,
    n_steps,
    s0,
    nc,
    rule,
    rc,
    learn,
    adapt,
    v_e,
    ge_e,
    gi_e,
    theta,
    last_e,
    v_i,
    ge_i,
    gi_i,
    last_i,
    post1,
    post2,
    pre_last,
    pre_acc,
    pre_acc_step,
    counts,
    post_start,
    pre_active,
    device,
    syn,
):
    """Present one image for steps ``n_from .. n_steps - 1``, the image starting at global step
    ``s0``; returns the next step to run (``n_steps`` when the presentation is done).

    ``ev_ptr[n]:ev_ptr[n+1]`` indexes ``ev_inp``, the inputs that spike at step
    ``n``.  State arrays are updated in place; ``counts`` (n_exc) receives the
    excitatory spike counts; ``post_start`` (n_exc) and ``pre_active`` (n_in,
    bool) hold the presentation's ASP bookkeeping across a resumed call.  ``w`` is
    what the reads see.  With ``learn`` the rule ``rule`` updates the synapses:
    an ideal store's ``w`` in place, or, with ``device``, the crossbar of the
    synapse state ``syn`` through :mod:`xbar.learning.programming` (then the call
    returns early, to be resumed, when the record buffer needs flushing or, with
    ``SI_STOP_ON_UPDATE``, after any step that changed a conductance).
    """
    n_in, n_exc = w.shape
    dt = nc[DT]
    dte = dt / nc[TAU_E]
    dti = dt / nc[TAU_I]
    dge = math.exp(-dt / nc[TAU_GE])
    dgi = math.exp(-dt / nc[TAU_GI])
    dth = math.exp(-dt / nc[TAU_THETA])
    ref_e = int(nc[REF_E])
    ref_i = int(nc[REF_I])
    gain = nc[GAIN]
    w_ei = nc[W_EI]
    w_ie = nc[W_IE]
    dp1, dp2 = _post_trace_decay(rule, rc, dt)
    spk_e = np.empty(n_exc, dtype=np.int64)
    spk_i = np.empty(n_exc, dtype=np.int64)
    asp_decay = learn and rule == RULE_ASP and rc[A.RC_ALPHA] > 0.0
    if n_from == 0:
        for j in range(n_exc):
            counts[j] = 0
        if asp_decay:
            for j in range(n_exc):
                post_start[j] = A.recency_trace(rc, post1[j], post2[j])[0]
            for i in range(n_in):
                pre_active[i] = False
            for q in range(ev_ptr[0], ev_ptr[n_steps]):
                pre_active[ev_inp[q]] = True
    # the device path: settings of the synapse crossbar
    si = syn[P.SYN_I]
    sf = syn[P.SYN_F]
    w_dev = syn[P.SYN_W]
    rr = syn[P.SYN_RR]
    rec_cap = syn[P.SYN_REC].shape[0]
    per_step = device and (si[P.SI_NOISY_READ] != 0 or si[P.SI_ADC_BITS] > 0)
    step_in = np.zeros(n_exc)
    dw_col = np.zeros(n_in)
    dw_row = np.zeros(n_exc)
    e_read_unit = sf[P.SF_V_READ] ** 2 * sf[P.SF_READ_WIDTH] if device else 0.0
    room = si[P.SI_STEP_ROOM]
    for n in range(n_from, n_steps):
        s = s0 + n
        if device and learn and si[P.SI_RECORD] != 0:
            if sf[P.A_N_REC] + room > rec_cap:
                return n
        t_s = s * dt
        # 1. state update
        for j in range(n_exc):
            if s - last_e[j] >= ref_e:
                v_e[j] = _v_step(v_e[j], ge_e[j], gi_e[j], nc[EREST_E], nc[EEXC_E], nc[EINH_E], dte)
            # conductances below 1e-12 (in units of the leak) are flushed to 0
            ge_e[j] = ge_e[j] * dge if ge_e[j] > 1e-12 else 0.0
            gi_e[j] = gi_e[j] * dgi if gi_e[j] > 1e-12 else 0.0
            if s - last_i[j] >= ref_i:
                v_i[j] = _v_step(v_i[j], ge_i[j], gi_i[j], nc[EREST_I], nc[EEXC_I], nc[EINH_I], dti)
            ge_i[j] = ge_i[j] * dge if ge_i[j] > 1e-12 else 0.0
            gi_i[j] = gi_i[j] * dgi if gi_i[j] > 1e-12 else 0.0
        if adapt:
            for j in range(n_exc):
                theta[j] *= dth
        if learn:
            for j in range(n_exc):
                post1[j] *= dp1
                post2[j] *= dp2
        # 2. thresholds
        ne = 0
        ni = 0
        for j in range(n_exc):
            if s - last_e[j] >= ref_e and v_e[j] > nc[VTH_E] + theta[j]:
                spk_e[ne] = j
                ne += 1
            if s - last_i[j] >= ref_i and v_i[j] > nc[VTH_I]:
                spk_i[ni] = j
                ni += 1
        # 3. synaptic events: input -> exc (with the pre-spike part of the rule)
        if per_step:
            for j in range(n_exc):
                step_in[j] = 0.0
        for q in range(ev_ptr[n], ev_ptr[n + 1]):
            i = ev_inp[q]
            row = w[i]
            if per_step:
                for j in range(n_exc):
                    step_in[j] += row[j]
            else:
                for j in range(n_exc):
                    ge_e[j] += gain * row[j]
            if learn:
                if device:
                    sf[P.A_E_READ] += e_read_unit * rr[i, 1]
                if rule == RULE_STDP:
                    eta_pre = rc[S.RC_ETA_PRE]
                    w_max = rc[S.RC_W_MAX]
                    if device:
                        for j in range(n_exc):
                            dw_row[j] = -eta_pre * post1[j]
                        P.program_row(syn, i, dw_row, t_s, P.PHASE_RECOVERY)
                    else:
                        for j in range(n_exc):
                            x = row[j] - eta_pre * post1[j]
                            row[j] = 0.0 if x < 0.0 else (w_max if x > w_max else x)
                elif rule == RULE_ASP:
                    pre_acc[i] = (
                        pre_acc[i] * math.exp(-(s - pre_acc_step[i]) * dt / rc[A.RC_TAU_ACC]) + 1.0
                    )
                    pre_acc_step[i] = s
                elif rule == RULE_POWERLAW:
                    pre_acc[i] = (
                        pre_acc[i] * math.exp(-(s - pre_acc_step[i]) * dt / rc[PW.RC_TAU_PRE]) + 1.0
                    )
                    pre_acc_step[i] = s
                pre_last[i] = s
        if per_step and ev_ptr[n + 1] > ev_ptr[n]:
            _device_read(
                si, sf, syn[P.SYN_WV], rr, syn[P.SYN_RNG], ev_inp, ev_ptr[n], ev_ptr[n + 1], step_in
            )
            for j in range(n_exc):
                ge_e[j] += gain * step_in[j]
        # exc -> inh one-to-one; post-spike part of the rule
        for q in range(ne):
            j = spk_e[q]
            ge_i[j] += w_ei
            counts[j] += 1
            if learn:
                if rule == RULE_STDP:
                    tau_pre = rc[S.RC_TAU_PRE]
                    eta_post = rc[S.RC_ETA_POST]
                    w_max = rc[S.RC_W_MAX]
                    p2 = post2[j]
                    if device:
                        for i in range(n_in):
                            pre = math.exp(-(s - pre_last[i]) * dt / tau_pre)
                            dw_col[i] = eta_post * pre * p2
                        P.program_column(syn, j, dw_col, t_s, P.PHASE_RECOVERY)
                    else:
                        for i in range(n_in):
                            pre = math.exp(-(s - pre_last[i]) * dt / tau_pre)
                            x = w[i, j] + eta_post * pre * p2
                            w[i, j] = 0.0 if x < 0.0 else (w_max if x > w_max else x)
                    post1[j] = 1.0
                    post2[j] = 1.0
                elif rule == RULE_POWERLAW:
                    tau_pre = rc[PW.RC_TAU_PRE]
                    eta_post = rc[PW.RC_ETA_POST]
                    x_tar = rc[PW.RC_X_TAR]
                    mu = rc[PW.RC_MU]
                    w_max = rc[PW.RC_W_MAX]
                    if device:
                        for i in range(n_in):
                            pre = pre_acc[i] * math.exp(-(s - pre_acc_step[i]) * dt / tau_pre)
                            wc = w_dev[i, j]
                            wc = 0.0 if wc < 0.0 else (w_max if wc > w_max else wc)
                            dw_col[i] = powerlaw_step(wc, pre, eta_post, x_tar, mu, w_max)
                        P.program_column(syn, j, dw_col, t_s, P.PHASE_RECOVERY)
                    else:
                        for i in range(n_in):
                            pre = pre_acc[i] * math.exp(-(s - pre_acc_step[i]) * dt / tau_pre)
                            w[i, j] = powerlaw_dw(w[i, j], pre, eta_post, x_tar, mu, w_max)
                elif rule == RULE_ASP:
                    post1[j] += 1.0
                    if rc[A.RC_SLOW] != 0.0:
                        post2[j] += 1.0
                    tau_rec = rc[A.RC_TAU_REC]
                    tau_acc = rc[A.RC_TAU_ACC]
                    eta0 = rc[A.RC_ETA0]
                    offset = rc[A.RC_OFFSET]
                    k_const = rc[A.RC_K_CONST]
                    w_max = rc[A.RC_W_MAX]
                    if device:
                        for i in range(n_in):
                            pre_rec = math.exp(-(s - pre_last[i]) * dt / tau_rec)
                            acc = pre_acc[i] * math.exp(-(s - pre_acc_step[i]) * dt / tau_acc)
                            dw_col[i] = recovery_dw(pre_rec, acc, post1[j], eta0, offset, k_const)
                        P.program_column(syn, j, dw_col, t_s, P.PHASE_RECOVERY)
                    else:
                        for i in range(n_in):
                            pre_rec = math.exp(-(s - pre_last[i]) * dt / tau_rec)
                            acc = pre_acc[i] * math.exp(-(s - pre_acc_step[i]) * dt / tau_acc)
                            x = w[i, j] + recovery_dw(pre_rec, acc, post1[j], eta0, offset, k_const)
                            w[i, j] = 0.0 if x < 0.0 else (w_max if x > w_max else x)
        # inh -> every other exc
        for q in range(ni):
            j = spk_i[q]
            for k in range(n_exc):
                if k != j:
                    gi_e[k] += w_ie
        # 4. resets
        for q in range(ne):
            j = spk_e[q]
            v_e[j] = nc[VRESET_E]
            last_e[j] = s
            if adapt:
                theta[j] += nc[THETA_PLUS]
        for q in range(ni):
            j = spk_i[q]
            v_i[j] = nc[VRESET_I]
            last_i[j] = s
        if device and learn and si[P.SI_STOP_ON_UPDATE] != 0 and si[P.SI_UPDATED] != 0:
            si[P.SI_UPDATED] = 0
            return n + 1
    if asp_decay:
        # ASP decay phase over the presentation: synapses whose pre and post
        # neurons were both silent throughout it leak toward w_base (eq. 5)
        duration = n_steps * dt
        w_base = rc[A.RC_W_BASE]
        tau_r = A.recency_trace(rc, 0.0, 0.0)[1]
        lam = np.zeros(n_exc)
        for j in range(n_exc):
            if counts[j] == 0:
                lam[j] = A.neuron_leak_exponent(rc, post_start[j], tau_r, theta[j], duration)
        if device:
            silent = np.empty(n_in, dtype=np.bool_)
            for i in range(n_in):
                silent[i] = not pre_active[i]
            P.decay_cells(syn, lam, s0 * dt, duration, silent, False)
        else:
            for j in range(n_exc):
                if lam[j] == 0.0:
                    continue
                f = math.exp(-lam[j])
                for i in range(n_in):
                    if not pre_active[i]:
                        w[i, j] = w_base + (w[i, j] - w_base) * f
        if rc[A.RC_FORGET_THETA] != 0.0:
            for j in range(n_exc):
                theta[j] *= math.exp(-lam[j])
    return n_steps


@numba.njit(cache=True)
def _device_read(si, sf, wv, rr, rng_states, ev_inp, lo, hi, out):
    """One read of the crossbar: the spiking rows' outputs ``out`` (weight units, summed by the
    caller) plus the card's read noise, through the ADC."""
    n_exc = out.size
    if si[P.SI_NOISY_READ] != 0:
        ref = 0.0
        if si[P.SI_MAPPING] == P.MAPPING_REFERENCE:
            var_ref = 0.0
            for q in range(lo, hi):
                var_ref += rr[ev_inp[q], 0]
            ref = math.sqrt(var_ref) * X.normal(rng_states, P.ST_READ)
        for j in range(n_exc):
            var = 0.0
            for q in range(lo, hi):
                var += wv[ev_inp[q], j]
            out[j] += math.sqrt(var) * X.normal(rng_states, P.ST_READ) - ref
    if si[P.SI_ADC_BITS] > 0:
        for j in range(n_exc):
            out[j] = _adc(out[j], si[P.SI_ADC_BITS], sf[P.SF_ADC_FULL_SCALE])


@numba.njit(cache=True, inline="always")
def _pulse(v, qe, qi, e_exc, e_inh, tau):
    """Membrane after the remaining conductance pulses (charges ``qe``, ``qi``, in s).

    The pulses last ~ms << tau, so they act as ``dv/dt = -(g(t)/tau)(v - E)``:
    ``v -> E_eff + (v - E_eff) exp(-(qe + qi)/tau)``.
    """
    q = qe + qi
    if q <= 0.0:
        return v
    e_eff = (qe * e_exc + qi * e_inh) / q
    return e_eff + (v - e_eff) * math.exp(-q / tau)


@numba.njit(cache=True, inline="always")
def rest_leak_exponent(rc, post1, post2, theta, duration_s):
    """ASP's integrated leak rate over a rest of ``duration_s`` for one neuron (eq. 5), from
    its post traces (the one ``recency`` names) and threshold."""
    trace, tau_r = A.recency_trace(rc, post1, post2)
    return A.neuron_leak_exponent(rc, trace, tau_r, theta, duration_s)


@numba.njit(cache=True)
def rest_leak_exponents(rule, rc, post1, post2, theta, duration_s, out):
    """:func:`rest_leak_exponent` of every neuron into ``out`` (zeros unless ASP decays)."""
    for j in range(out.size):
        out[j] = 0.0
    if rule == RULE_ASP and rc[A.RC_ALPHA] > 0.0:
        for j in range(out.size):
            out[j] = rest_leak_exponent(rc, post1[j], post2[j], theta[j], duration_s)


@numba.njit(cache=True)
def rest(
    w, duration_s, nc, rule, rc, learn, adapt, v_e, ge_e, gi_e, theta, v_i, ge_i, gi_i, post1, post2
):
    """Advance the network over a rest period (no input) in closed form.

    The conductances, traces and adaptive thresholds decay exactly; the
    membranes relax exactly toward rest after the still-decaying conductances
    have acted as short pulses (:func:`_pulse`; error of order
    ``(tau_g / tau) * g tau_g / tau``, below 0.02 mV in the tests);
    spikes during the rest are neglected (the input is off and the
    conductances decay within a few ms).  Under ASP the decay phase (eq. 5) is
    applied to every column of ``w`` exactly (a ``w`` with no rows skips it: a
    device store applies it itself, from :func:`rest_leak_exponents`).
    """
    n_in, n_exc = w.shape
    T = duration_s
    # charge per unit conductance the time-stepped scheme delivers from a
    # conductance decaying from 1 (held constant over each step): dt / (1 - e^{-dt/tau_g})
    qe_unit = nc[DT] / (1.0 - math.exp(-nc[DT] / nc[TAU_GE]))
    qi_unit = nc[DT] / (1.0 - math.exp(-nc[DT] / nc[TAU_GI]))
    fe = math.exp(-T / nc[TAU_E])
    fi = math.exp(-T / nc[TAU_I])
    for j in range(n_exc):
        v1 = _pulse(v_e[j], ge_e[j] * qe_unit, gi_e[j] * qi_unit, nc[EEXC_E], nc[EINH_E], nc[TAU_E])
        v_e[j] = nc[EREST_E] + (v1 - nc[EREST_E]) * fe
        v1 = _pulse(v_i[j], ge_i[j] * qe_unit, gi_i[j] * qi_unit, nc[EEXC_I], nc[EINH_I], nc[TAU_I])
        v_i[j] = nc[EREST_I] + (v1 - nc[EREST_I]) * fi
        ge_e[j] *= math.exp(-T / nc[TAU_GE])
        gi_e[j] *= math.exp(-T / nc[TAU_GI])
        ge_i[j] *= math.exp(-T / nc[TAU_GE])
        gi_i[j] *= math.exp(-T / nc[TAU_GI])
    if learn and rule == RULE_ASP and rc[A.RC_ALPHA] > 0.0:
        w_base = rc[A.RC_W_BASE]
        for j in range(n_exc):
            f = math.exp(-rest_leak_exponent(rc, post1[j], post2[j], theta[j], T))
            for i in range(n_in):
                w[i, j] = w_base + (w[i, j] - w_base) * f
            if rc[A.RC_FORGET_THETA] != 0.0:
                theta[j] *= f
    if adapt:
        ft = math.exp(-T / nc[TAU_THETA])
        for j in range(n_exc):
            theta[j] *= ft
    if learn:
        f1, f2 = _post_trace_decay(rule, rc, T)
        for j in range(n_exc):
            post1[j] *= f1
            post2[j] *= f2


@numba.njit(cache=True)
def _infer_image(w, ev_ptr, ev_inp, b, n_steps, nc, theta, counts, device, syn):
    """Image ``b`` of a batch from rest (no learning, frozen ``theta``) into ``counts[b]``."""
    n_in, n_exc = w.shape
    v_e = np.full(n_exc, nc[EREST_E])
    ge_e = np.zeros(n_exc)
    gi_e = np.zeros(n_exc)
    th = theta.copy()
    last_e = np.full(n_exc, NEVER, dtype=np.int64)
    v_i = np.full(n_exc, nc[EREST_I])
    ge_i = np.zeros(n_exc)
    gi_i = np.zeros(n_exc)
    last_i = np.full(n_exc, NEVER, dtype=np.int64)
    p1 = np.zeros(n_exc)
    p2 = np.zeros(n_exc)
    pl = np.zeros(1, dtype=np.int64)
    pa = np.zeros(1)
    pas = np.zeros(1, dtype=np.int64)
    c = np.zeros(n_exc, dtype=np.int64)
    ps = np.zeros(1)
    pact = np.zeros(1, dtype=np.bool_)
    lo = b * n_steps
    run_image(
        w,
        ev_ptr[lo : lo + n_steps + 1],
        ev_inp,
        0,
        n_steps,
        0,
        nc,
        0,
        np.zeros(1),
        False,
        False,
        v_e,
        ge_e,
        gi_e,
        th,
        last_e,
        v_i,
        ge_i,
        gi_i,
        last_i,
        p1,
        p2,
        pl,
        pa,
        pas,
        c,
        ps,
        pact,
        device,
        syn,
    )
    for j in range(n_exc):
        counts[b, j] = c[j]


# The batched inference kernels.  Each is its own top-level function (not one Python
# function compiled twice): numba's cache index is keyed by the function's name, source
# line and signature, not by ``parallel``, so twins of one function would load each
# other's machine code from the cache.


@numba.njit(cache=True, parallel=True)
def infer_batch(w, ev_ptr, ev_inp, n_images, n_steps, nc, theta, counts, device, syn):
    """Present ``n_images`` images independently and in parallel (no learning, frozen
    ``theta``); for reads that draw no random numbers.

    ``ev_ptr`` has ``n_images * n_steps + 1`` entries: the events of image
    ``b`` at step ``n`` are ``ev_inp[ev_ptr[b*n_steps+n]:ev_ptr[b*n_steps+n+1]]``.
    Each image starts from rest.  ``counts`` is ``(n_images, n_exc)``.  With
    ``device`` the reads go through the synapse state ``syn`` (read noise, ADC).
    """
    for b in numba.prange(n_images):
        _infer_image(w, ev_ptr, ev_inp, b, n_steps, nc, theta, counts, device, syn)


@numba.njit(cache=True)
def infer_serial(w, ev_ptr, ev_inp, n_images, n_steps, nc, theta, counts, device, syn):
    """:func:`infer_batch` one image after another (reads with read noise draw from one
    generator, so their order is fixed)."""
    for b in range(n_images):
        _infer_image(w, ev_ptr, ev_inp, b, n_steps, nc, theta, counts, device, syn)

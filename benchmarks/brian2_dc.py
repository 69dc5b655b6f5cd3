"""The Diehl & Cook network in Brian2, fed pre-drawn input spikes (run by snn_vs_brian2.py).

Runs inside the benchmark's own virtual environment (Brian2 2.9 needs numpy < 2.4):
    python brian2_dc.py --mode standalone|runtime --inp inputs.npz --out result.json

Same model as xbar: exponential-Euler integration (exact conductance decay,
membrane relaxed toward its instantaneous equilibrium), dt 0.5 ms, Diehl & Cook
trace STDP, column normalisation at the start of each image, 350 ms
presentation + 150 ms rest (stepped here, closed form in xbar), no boosted
repetition (the inputs are fixed in advance).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mode", choices=["standalone", "runtime"], required=True)
    ap.add_argument("--inp", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--profile", action="store_true", help="print Brian2's profiling summary")
    ap.add_argument("--save-weights", help="write the final weights (n_in, n_exc) to this .npy")
    a = ap.parse_args()

    import brian2 as b2
    from brian2 import mV, second

    z = np.load(a.inp)
    P = json.loads(str(z["params"]))
    W0 = z["w0"]
    n_in, n_e = W0.shape
    n_img = int(z["n_images"])
    period = (P["t_present_s"] + P["t_rest_s"]) * second
    build_dir = tempfile.mkdtemp(prefix="xbar_brian2_")
    if a.mode == "standalone":
        b2.set_device("cpp_standalone", directory=build_dir, build_on_run=False)
        if a.threads:
            b2.prefs.devices.cpp_standalone.openmp_threads = a.threads
    else:
        b2.prefs.codegen.target = "cython"
    b2.defaultclock.dt = P["dt_s"] * second

    ns = dict(
        v_rest_e=P["e_rest_exc_V"] * 1e3 * mV,
        v_reset_e=P["v_reset_exc_V"] * 1e3 * mV,
        v_thresh_e=P["v_thresh_exc_V"] * 1e3 * mV,
        E_exc=P["e_exc_V"] * 1e3 * mV,
        E_inh_e=P["e_inh_exc_V"] * 1e3 * mV,
        tau_e=P["tau_exc_s"] * second,
        tau_ge=P["tau_ge_s"] * second,
        tau_gi=P["tau_gi_s"] * second,
        theta_plus=P["theta_plus_V"] * 1e3 * mV,
        tau_theta=P["tau_theta_s"] * second,
        v_rest_i=P["e_rest_inh_V"] * 1e3 * mV,
        v_reset_i=P["v_reset_inh_V"] * 1e3 * mV,
        v_thresh_i=P["v_thresh_inh_V"] * 1e3 * mV,
        E_inh_i=P["e_inh_inh_V"] * 1e3 * mV,
        tau_i=P["tau_inh_s"] * second,
        tau_pre=P["tau_pre_s"] * second,
        tau_post1=P["tau_post1_s"] * second,
        tau_post2=P["tau_post2_s"] * second,
        eta_pre=P["eta_pre"],
        eta_post=P["eta_post"],
        wmax=P["w_max"],
        gain=P["input_gain"],
        total=P["column_total"],
    )
    eqs_e = """
    dv/dt = ((v_rest_e - v) + ge*(E_exc - v) + gi*(E_inh_e - v)) / tau_e : volt (unless refractory)
    dge/dt = -ge/tau_ge : 1
    dgi/dt = -gi/tau_gi : 1
    dtheta/dt = -theta/tau_theta : volt
    sum_w : 1
    """
    eqs_i = """
    dv/dt = ((v_rest_i - v) + ge*(E_exc - v) + gi*(E_inh_i - v)) / tau_i : volt (unless refractory)
    dge/dt = -ge/tau_ge : 1
    dgi/dt = -gi/tau_gi : 1
    """
    Ge = b2.NeuronGroup(
        n_e,
        eqs_e,
        threshold="v > v_thresh_e + theta",
        reset="v = v_reset_e; theta += theta_plus",
        refractory=P["t_ref_exc_s"] * second,
        method="exponential_euler",
        namespace=ns,
    )
    Gi = b2.NeuronGroup(
        n_e,
        eqs_i,
        threshold="v > v_thresh_i",
        reset="v = v_reset_i",
        refractory=P["t_ref_inh_s"] * second,
        method="exponential_euler",
        namespace=ns,
    )
    Ge.v = ns["v_rest_e"]
    Gi.v = ns["v_rest_i"]
    inp = b2.SpikeGeneratorGroup(n_in, z["spike_i"], z["spike_t"] * second)
    S = b2.Synapses(
        inp,
        Ge,
        model="""
        w : 1
        dpre/dt = -pre/tau_pre : 1 (event-driven)
        dpost1/dt = -post1/tau_post1 : 1 (event-driven)
        dpost2/dt = -post2/tau_post2 : 1 (event-driven)
        """
        + ("sum_w_post = w : 1 (summed)\n" if P["normalise"] else ""),
        on_pre="""ge_post += gain*w
        pre = 1.
        w = clip(w - eta_pre*post1, 0, wmax)""",
        on_post="""w = clip(w + eta_post*pre*post2, 0, wmax)
        post1 = 1.
        post2 = 1.""",
        namespace=ns,
    )
    ii, jj = np.meshgrid(np.arange(n_in), np.arange(n_e), indexing="ij")
    S.connect(i=ii.ravel(), j=jj.ravel())
    S.w = W0.ravel()
    if P["normalise"]:
        # Brian2 updates a summed variable on its target's clock, i.e. every step
        # (78,400 additions per step); no cheaper way to take column sums exists in
        # cpp_standalone (synaptic variables cannot be linked).  The normalisation
        # itself runs once per image, at its first step, before any synaptic event.
        S.run_regularly("w = w * total / sum_w_post", dt=period, when="groups", order=10)
    extra = []
    S_ei = b2.Synapses(Ge, Gi, on_pre=f"ge_post += {P['w_ei']!r}")
    S_ei.connect(j="i")
    S_ie = b2.Synapses(Gi, Ge, on_pre=f"gi_post += {P['w_ie']!r}")
    S_ie.connect(condition="i != j")
    mon = b2.SpikeMonitor(Ge)
    net = b2.Network(Ge, Gi, inp, S, S_ei, S_ie, mon, *extra)
    t0 = time.perf_counter()
    net.run(n_img * period, profile=a.profile)
    t_setup = time.perf_counter() - t0
    if a.mode == "standalone":
        t0 = time.perf_counter()
        b2.device.build(directory=build_dir, compile=True, run=False, debug=False)
        t_compile = time.perf_counter() - t0
        t0 = time.perf_counter()
        b2.device.run(directory=build_dir, with_output=False, run_args=[])
        t_run = time.perf_counter() - t0
    else:
        t_compile = 0.0
        t_run = t_setup
    if a.profile:
        print(b2.profiling_summary(net, show=8))
    if a.save_weights:
        wf = np.zeros((n_in, n_e))
        wf[np.asarray(S.i[:]), np.asarray(S.j[:])] = np.asarray(S.w[:])
        np.save(a.save_weights, wf)
        np.save(a.save_weights.replace(".npy", "_theta.npy"), np.asarray(Ge.theta[:] / b2.volt))
    st = np.asarray(mon.t / second)
    img = np.minimum((st / float(period / second)).astype(int), n_img - 1)
    counts = np.bincount(img, minlength=n_img)
    # spikes during the presentation only (xbar's rest is closed form and does not spike)
    in_present = (st - img * float(period / second)) < P["t_present_s"] - 1e-9
    counts_present = np.bincount(img[in_present], minlength=n_img)
    json.dump(
        {
            "mode": a.mode,
            "n_images": n_img,
            "run_s": t_run,
            "compile_s": t_compile,
            "spikes_per_image": counts_present.tolist(),
            "spikes_per_image_with_rest": counts.tolist(),
            "brian2": b2.__version__,
        },
        open(a.out, "w"),
    )


if __name__ == "__main__":
    main()

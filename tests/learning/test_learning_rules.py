"""STDP window, power-law STDP and ASP's recovery and decay phases on hand-built traces."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "snn"))
from snn_harness import Hand  # noqa: E402

from xbar.errors import ConfigError  # noqa: E402
from xbar.learning import ASPParams, PowerLawParams, STDPParams, rule_from_dict  # noqa: E402
from xbar.learning.asp import leak_exponent, recovery_dw  # noqa: E402
from xbar.learning.powerlaw import powerlaw_dw  # noqa: E402
from xbar.learning.stdp import stdp_window  # noqa: E402
from xbar.snn import NetworkParams  # noqa: E402
from xbar.synapses import IdealWeights  # noqa: E402

DT = 0.5e-3
# input 0 is a "driver" strong enough to make the neuron spike the step after it fires;
# input 1 is the probe synapse whose weight change we measure
GAIN = 40.0
W_DRIVE = 1.0
W_PROBE = 0.005


def _post_spikes(raster):
    return np.flatnonzero(raster[:, 0])


@pytest.mark.parametrize("lag", [-30, -10, -4, 4, 10, 30])
def test_stdp_window_from_the_kernel(lag):
    rule = STDPParams()
    h = Hand(
        [[W_DRIVE], [W_PROBE]],
        NetworkParams(n_exc=1, theta_plus_V=0.0),
        rule=rule,
        learn=True,
        gain=GAIN,
    )
    # a priming post spike, then at step 200 a second one, with the probe spiking at 200 + lag
    raster = h.run(400, spikes=[(50, 0), (199, 0), (201 + lag, 1)])
    post = _post_spikes(raster)
    assert post.tolist() == [52, 201]
    dw = h.w[1, 0] - W_PROBE
    if lag < 0:  # pre before post: potentiation by eta_post * pre * post2_before
        post2_before = math.exp(-(201 - 52) * DT / rule.tau_post2_s)
        expected = rule.eta_post * math.exp(lag * DT / rule.tau_pre_s) * post2_before
        # ... less the depression at the probe's own spike from the priming post spike
        expected -= rule.eta_pre * math.exp(-(201 + lag - 52) * DT / rule.tau_post1_s)
    else:  # post before pre: depression by eta_pre * post1
        expected = -rule.eta_pre * math.exp(-lag * DT / rule.tau_post1_s)
    assert dw == pytest.approx(expected, rel=1e-9)
    # the pair term of stdp_window has the same shape
    shape = stdp_window(np.array([-lag * DT]), rule)[0]
    if lag < 0:
        assert shape == pytest.approx(rule.eta_post * math.exp(lag * DT / rule.tau_pre_s))
    else:
        assert shape == pytest.approx(expected)


def test_stdp_weights_stay_in_bounds():
    h = Hand(
        [[W_DRIVE], [0.9995]],
        NetworkParams(n_exc=1),
        rule=STDPParams(eta_post=0.5),
        learn=True,
        gain=GAIN,
    )
    h.run(300, spikes=[(s, 1) for s in range(0, 300, 3)] + [(s, 0) for s in range(0, 300, 20)])
    assert 0 <= h.w[1, 0] <= 1


def test_powerlaw_update():
    assert powerlaw_dw(0.5, 1.0, 0.01, 0.4, 0.2, 1.0) == pytest.approx(0.5 + 0.01 * 0.6 * 0.5**0.2)
    assert powerlaw_dw(0.5, 0.0, 0.01, 0.4, 0.2, 1.0) == pytest.approx(0.5 - 0.01 * 0.4 * 0.5**0.2)
    assert powerlaw_dw(1.0, 1.0, 0.01, 0.4, 0.2, 1.0) == 1.0  # no growth at w_max
    assert powerlaw_dw(0.001, 0.0, 1.0, 0.4, 0.2, 1.0) == 0.0  # clipped at 0
    # above w_max (where a column normalisation can put a weight): no headroom, no NaN
    assert powerlaw_dw(1.3, 1.0, 0.01, 0.4, 0.2, 1.0) == 1.0
    assert powerlaw_dw(1.3, 0.0, 0.01, 0.4, 0.2, 1.0) == 1.0
    rule = PowerLawParams()
    h = Hand([[W_DRIVE], [W_PROBE]], NetworkParams(n_exc=1), rule=rule, learn=True, gain=GAIN)
    h.run(100, spikes=[(40, 1), (48, 0)])
    pre = math.exp(-10 * DT / rule.tau_pre_s)
    assert h.w[1, 0] == pytest.approx(
        powerlaw_dw(W_PROBE, pre, rule.eta_post, rule.x_tar, rule.mu, rule.w_max)
    )


def test_powerlaw_pre_trace_accumulates():
    """x_pre += 1 at each pre spike (Diehl & Cook): three recent spikes count three times."""
    rule = PowerLawParams()
    h = Hand([[W_DRIVE], [W_PROBE]], NetworkParams(n_exc=1), rule=rule, learn=True, gain=GAIN)
    h.run(100, spikes=[(30, 1), (34, 1), (40, 1), (48, 0)])
    pre = sum(math.exp(-(50 - s) * DT / rule.tau_pre_s) for s in (30, 34, 40))
    assert pre > 1.0  # more than a set-to-1 trace could ever be
    assert h.w[1, 0] == pytest.approx(
        powerlaw_dw(W_PROBE, pre, rule.eta_post, rule.x_tar, rule.mu, rule.w_max)
    )


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "reference"])
def test_powerlaw_pre_trace_decays_across_the_rest(compiled):
    """x_pre carries over to the next image only as far as it decays through the rest."""
    from snn_harness import Proxy, events

    from xbar.snn.network import Network

    rule = PowerLawParams()
    p = NetworkParams(n_exc=1, theta_plus_V=0.0, normalise=False, input_gain=GAIN)
    w = np.array([[W_DRIVE], [W_PROBE]])
    store = IdealWeights(w.copy()) if compiled else Proxy(IdealWeights(w.copy()))
    net = Network(p, 2, 1.0, rule, rng=np.random.default_rng(0), store=store)
    n = p.n_steps
    gap = n - 680 + int(round(p.t_rest_s / p.dt_s))  # steps from 680 to the next image's start
    # image 1: the probe fires at steps 670, 675, 680 and no post spike follows (no drive);
    # image 2: the drive fires at step 8 and makes the one post spike
    net.train_events([events(n, [(670, 1), (675, 1), (680, 1)]), events(n, [(8, 0)])])
    w_probe = net.weights()[1, 0]
    t_post = None
    for step in range(9, 13):  # the post spike follows the drive within a few steps
        pre = sum(math.exp(-(gap + step + 680 - s) * DT / rule.tau_pre_s) for s in (680, 675, 670))
        cand = powerlaw_dw(W_PROBE, pre, rule.eta_post, rule.x_tar, rule.mu, rule.w_max)
        if abs(cand - w_probe) < 1e-12:
            t_post = step
    assert t_post is not None, w_probe
    assert w_probe < W_PROBE  # decayed below x_tar over the 150 ms rest: depressed


def test_asp_recovery_phase_eq4_on_hand_built_traces():
    rule = ASPParams(tau_rec_s=0.02, eta0=0.01, offset=0.4, k_const=1e-3, alpha=0.0)
    # three probes: one spiking often (significant), one once long ago, one never
    h = Hand(
        [[W_DRIVE], [0.01], [0.01], [0.01]],
        NetworkParams(n_exc=1, theta_plus_V=0.0),
        rule=rule,
        learn=True,
        gain=GAIN,
    )
    probe1 = [(s, 1) for s in range(100, 200, 10)]
    raster = h.run(260, spikes=probe1 + [(20, 2), (198, 0)])
    post = _post_spikes(raster)
    assert post.size == 1 and 198 < post[0] <= 201
    t = int(post[0])
    pre_rec1 = math.exp(-(t - 190) * DT / rule.tau_rec_s)
    pre_acc1 = sum(math.exp(-(t - s) * DT / rule.tau_acc_s) for s, _ in probe1)
    pre_rec2 = math.exp(-(t - 20) * DT / rule.tau_rec_s)
    pre_acc2 = math.exp(-(t - 20) * DT / rule.tau_acc_s)
    post_tr = 1.0  # first post spike: Post = 0 + 1
    for i, (rec, acc) in enumerate(
        [(pre_rec1, pre_acc1), (pre_rec2, pre_acc2), (0.0, 0.0)], start=1
    ):
        expected = 0.01 + rule.eta0 / post_tr * (rec - rule.offset) - rule.k_const / 2**acc
        assert h.w[i, 0] == pytest.approx(max(expected, 0.0), rel=1e-9), i
    # the significant input gained, the silent ones lost
    assert h.w[1, 0] > 0.01 > h.w[2, 0] > h.w[3, 0] - 1e-12


def test_asp_learning_rate_falls_with_post_trace():
    # eta = eta0 / Post: the same pre traces give a smaller change when Post is larger
    a = recovery_dw(1.0, 5.0, 1.0, 0.01, 0.4, 0.0)
    b = recovery_dw(1.0, 5.0, 4.0, 0.01, 0.4, 0.0)
    assert a == pytest.approx(0.006) and b == pytest.approx(a / 4)
    # k / 2**Pre_acc: significant inputs are depressed less
    assert recovery_dw(0.0, 0.0, 1.0, 0.0, 0.0, 1e-3) == pytest.approx(-1e-3)
    assert recovery_dw(0.0, 3.0, 1.0, 0.0, 0.0, 1e-3) == pytest.approx(-1e-3 / 8)


@pytest.mark.parametrize("post0,scale", [(0.0, 1.0), (0.3, 1.0), (3.0, 1.0), (3.0, 2.5)])
def test_asp_decay_phase_closed_form_matches_quadrature(post0, scale):
    rule = ASPParams(tau_rec_s=0.05, tau_leak_s=2.0, post_eps=0.05, alpha=1.0)
    T = 0.15
    lam = leak_exponent(
        post0, T, rule.tau_post_s, rule.tau_leak_s, rule.alpha, rule.post_eps, scale
    )

    def rate(t):
        post = post0 * math.exp(-t / rule.tau_post_s)
        return rule.alpha / (rule.tau_leak_s * (post + rule.post_eps) * scale)

    assert lam == pytest.approx(quad(rate, 0, T, epsabs=1e-14)[0], rel=1e-9)


def test_asp_decay_phase_in_the_rest_leaks_toward_baseline_per_neuron():
    rule = ASPParams(
        tau_rec_s=0.05,
        tau_leak_s=2.0,
        post_eps=0.05,
        w_base=0.1,
        recency="post",
        significance="theta",
        forget_theta=False,
    )
    p = NetworkParams(n_exc=2)
    w = np.array([[0.5, 0.5], [0.0, 0.0]])
    h = Hand(w, p, rule=rule, learn=True)
    s = h.s
    s.traces.post[:] = [0.0, 4.0]  # neuron 0 silent, neuron 1 recently active
    s.theta[:] = [0.0, 0.013]  # neuron 1 also has a raised threshold (scale 2)
    h.rest(0.15)
    for j, (post0, scale) in enumerate([(0.0, 1.0), (4.0, 2.0)]):
        lam = leak_exponent(post0, 0.15, rule.tau_post_s, rule.tau_leak_s, 1.0, 0.05, scale)
        f = math.exp(-lam)
        assert h.w[0, j] == pytest.approx(0.1 + 0.4 * f, rel=1e-6)
        assert h.w[1, j] == pytest.approx(0.1 - 0.1 * f, rel=1e-6)
    # the silent neuron forgets much faster than the active, significant one
    assert abs(h.w[0, 0] - 0.1) < abs(h.w[0, 1] - 0.1)
    assert s.traces.post[1] == pytest.approx(4.0 * math.exp(-0.15 / rule.tau_post_s))


def test_rule_config_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"asp\.tau_rec_s must be > 0"):
        rule_from_dict("asp", {"tau_rec_s": -1.0})
    with pytest.raises(ConfigError, match="did you mean 'eta_post'"):
        rule_from_dict("stdp", {"eta_pots": 0.1})
    with pytest.raises(ConfigError, match="did you mean 'asp'"):
        rule_from_dict("aps")


def test_asp_decay_phase_over_a_presentation_only_for_silent_synapses():
    # neuron 0 silent all presentation, neuron 1 spikes; input 0 spikes, input 1 does not
    rule = ASPParams(
        tau_rec_s=0.05,
        tau_leak_s=2.0,
        post_eps=0.05,
        w_base=0.0,
        eta0=0.0,
        recency="post",
        forget_theta=False,
        k_const=0.0,
    )
    p = NetworkParams(n_exc=2, w_ie=0.0)
    w = np.array([[0.001, 1.0], [0.4, 0.4]])
    h = Hand(w, p, rule=rule, learn=True, gain=GAIN)
    n = 100
    from snn_harness import events

    ptr, inp = events(n, [(10, 0)])
    s = h.s
    s.traces.post[:] = [0.5, 0.5]
    counts = h.present(ptr, inp)
    assert counts.tolist()[0] == 0 and counts[1] > 0
    f = math.exp(-leak_exponent(0.5, n * DT, rule.tau_post_s, 2.0, 1.0, 0.05, 1.0))
    assert h.w[1, 0] == pytest.approx(0.4 * f, rel=1e-9)  # silent pre, silent post: leaks
    assert h.w[0, 0] == 0.001  # active pre: recovery phase
    assert h.w[1, 1] == 0.4  # active post: recovery phase


def test_asp_slow_recency_trace_sets_the_leak_and_post_does_not():
    rule = ASPParams(tau_leak_s=2.0, post_eps=0.05, w_base=0.1, recency="slow", tau_recency_s=30.0)
    p = NetworkParams(n_exc=2)
    h = Hand(np.array([[0.5, 0.5]]), p, rule=rule, learn=True)
    s = h.s
    s.traces.post[:] = [4.0, 0.0]  # Post: neuron 0 fired just now...
    s.traces.post_slow[:] = [0.0, 4.0]  # ...but the slow trace says neuron 1 is the recent one
    h.rest(0.15)
    for j, r0 in enumerate([0.0, 4.0]):
        lam = leak_exponent(r0, 0.15, 30.0, 2.0, 1.0, 0.05, 1.0)
        assert h.w[0, j] == pytest.approx(0.1 + 0.4 * math.exp(-lam), rel=1e-9)
    assert h.w[0, 0] < h.w[0, 1]  # the neuron that is old on the slow trace forgets
    assert s.traces.post_slow[1] == pytest.approx(4.0 * math.exp(-0.15 / 30.0), rel=1e-12)
    assert s.traces.post[0] == pytest.approx(4.0 * math.exp(-0.15 / rule.tau_post_s), rel=1e-12)


def test_asp_slow_trace_jumps_at_a_post_spike_and_eta_still_reads_post():
    # one post spike under the slow trace: post2 += 1, and the recovery step uses Post
    base = dict(tau_rec_s=0.05, tau_leak_s=1e9, w_base=0.0, eta0=0.01, k_const=0.0)
    out = {}
    for recency in ("post", "slow"):
        rule = ASPParams(**base, recency=recency, tau_recency_s=100.0)
        p = NetworkParams(n_exc=1)
        h = Hand(np.array([[W_DRIVE], [W_PROBE]]), p, rule=rule, learn=True, gain=GAIN)
        from snn_harness import events

        ptr, inp = events(60, [(5, 0), (5, 1)])
        s = h.s
        counts = h.present(ptr, inp)
        assert counts[0] >= 1
        out[recency] = (h.w.copy(), s.traces.post.copy(), s.traces.post_slow.copy(), counts[0])
    np.testing.assert_array_equal(out["post"][0], out["slow"][0])  # the same learning
    np.testing.assert_array_equal(out["post"][1], out["slow"][1])
    n_spk = out["slow"][3]
    assert out["post"][2][0] == 0.0
    assert 0.99 * n_spk < out["slow"][2][0] <= n_spk  # += 1 a spike, decaying over 100 s


def test_asp_significance_none_and_forget_theta():
    rule = ASPParams(
        tau_leak_s=2.0, post_eps=0.05, w_base=0.1, significance="none", forget_theta=True
    )
    p = NetworkParams(n_exc=2)
    h = Hand(np.array([[0.5, 0.5]]), p, rule=rule, learn=True)
    s = h.s
    s.theta[:] = [0.0, 0.026]  # scale 3 under "theta"; ignored under "none"
    h.rest(0.15)
    lam = leak_exponent(0.0, 0.15, rule.tau_post_s, 2.0, 1.0, 0.05, 1.0)
    assert h.w[0, 0] == h.w[0, 1] == pytest.approx(0.1 + 0.4 * math.exp(-lam), rel=1e-9)
    # the threshold leaks with the weights, and by its own tau_theta
    own = math.exp(-0.15 / p.tau_theta_s)
    assert s.theta[1] == pytest.approx(0.026 * math.exp(-lam) * own, rel=1e-9)


def test_asp_new_fields_are_checked():
    with pytest.raises(ConfigError, match=r"asp\.recency must be one of 'post', 'slow'"):
        rule_from_dict("asp", {"recency": "fast"})
    with pytest.raises(ConfigError, match=r"asp\.significance"):
        rule_from_dict("asp", {"significance": 1})
    with pytest.raises(ConfigError, match=r"asp\.forget_theta must be true or false"):
        rule_from_dict("asp", {"forget_theta": "yes"})
    with pytest.raises(ConfigError, match=r"asp\.tau_recency_s must be > 0"):
        rule_from_dict("asp", {"tau_recency_s": 0.0})


@pytest.mark.slow
@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "reference"])
def test_powerlaw_weights_stay_finite_when_normalisation_passes_w_max(compiled):
    """A column total of 40 on 64 inputs puts the learnt pixels of a column above w_max after
    each normalisation; the power law must treat them as saturated (it gave NaN weights)."""
    from xbar.data import load_dataset
    from xbar.snn import Network

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "snn"))
    from snn_harness import Proxy

    data = load_dataset("digits")
    store = IdealWeights.random(64, 4, rng=np.random.default_rng(0))
    net = Network(
        NetworkParams(n_exc=4, column_total=40.0),
        64,
        16.0,
        PowerLawParams(),
        rng=np.random.default_rng(0),
        store=store if compiled else Proxy(store),
        mean_fill=data.mean_fill,
    )
    net.train(data.images[data.labels == 0][:30], rng=np.random.default_rng(1))
    w = net.weights()
    assert np.isfinite(w).all() and w.max() == 1.0  # saturated pixels, and finite

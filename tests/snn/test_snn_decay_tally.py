"""The decay phase's tally (``Network.decay_tally``): the exponent each neuron received and
the fraction of its pattern the decay removed, closed form on ideal weights; and the
``neurons.csv`` / ``metrics.csv`` columns a run writes from it."""

from __future__ import annotations

import csv
import math

import numpy as np

from xbar.cli import main
from xbar.learning import ASPParams
from xbar.learning.asp import leak_exponent
from xbar.snn import Network, NetworkParams
from xbar.synapses import IdealWeights


def _net(rule, w0):
    params = NetworkParams(n_exc=w0.shape[1], normalise=False, min_spikes=0)
    return Network(
        params,
        w0.shape[0],
        16.0,
        rule,
        rng=np.random.default_rng(0),
        store=IdealWeights(w0.copy(), w_max=1.0),
        mean_fill=0.3,
    )


def _silent(net, n):
    """``n`` presentations without a single input spike."""
    steps = net.params.n_steps
    return net.train_events([(np.zeros(steps + 1, dtype=np.int64), np.zeros(0, np.int64))] * n)


def test_silent_presentations_remove_exactly_one_minus_exp_of_the_exponent():
    rng = np.random.default_rng(4)
    w0 = rng.uniform(0.0, 1.0, (64, 4))
    rule = ASPParams(w_base=0.1, tau_leak_s=20.0)
    net = _net(rule, w0)
    _silent(net, 3)
    lam, removed = net.decay_tally()
    # Post = 0 and theta = 0: every presentation and rest leaks at alpha / (tau_leak eps)
    p = net.params
    per_image = leak_exponent(0.0, p.t_present_s, rule.tau_post_s, 20.0, 1.0, 0.05, 1.0)
    per_image += leak_exponent(0.0, p.t_rest_s, rule.tau_post_s, 20.0, 1.0, 0.05, 1.0)
    np.testing.assert_allclose(lam, 3 * per_image, rtol=1e-12)
    np.testing.assert_allclose(removed, -np.expm1(-lam), rtol=1e-9)
    d0 = np.abs(w0 - 0.1).sum(axis=0)
    d1 = np.abs(net.weights() - 0.1).sum(axis=0)
    np.testing.assert_allclose(removed, 1 - d1 / d0, rtol=1e-9)
    # reset: read and zero
    assert net.decay_tally(reset=True)[0].sum() > 0
    assert not net.decay_tally()[0].any() and not net.decay_tally()[1].any()


def test_no_decay_phase_no_tally():
    net = _net(ASPParams(alpha=0.0), np.full((64, 2), 0.5))
    _silent(net, 2)
    lam, removed = net.decay_tally()
    assert not lam.any() and not removed.any()


def test_a_significant_neuron_gets_a_smaller_exponent_under_the_paper_preset():
    rule = ASPParams(w_base=0.1, tau_leak_s=20.0)
    net = _net(rule, np.full((64, 2), 0.5))
    net.state.theta[:] = [0.0, 13e-3]  # neuron 1's threshold 13 mV above: tau_leak doubled
    _silent(net, 1)
    lam = net.decay_tally()[0]
    assert math.isclose(lam[0] / lam[1], 2.0, rel_tol=1e-4)  # theta barely decays


def test_a_run_writes_the_decay_columns(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text(
        '[experiment]\nrules = ["asp"]\nseeds = [0]\n[data]\nsource = "digits"\n'
        "assign_per_class = 5\ntest_per_class = 5\n[network]\nn_exc = 3\n"
        "[asp]\ntau_leak_s = 20.0\n"
        "[[tasks]]\nclasses = [0]\ncount = 6\n[[tasks]]\nclasses = [1]\ncount = 6\n"
    )
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    with open(tmp_path / "o" / "neurons.csv") as fh:
        neurons = list(csv.DictReader(fh))
    with open(tmp_path / "o" / "metrics.csv") as fh:
        metrics = list(csv.DictReader(fh))
    for n in neurons:
        assert float(n["decay_exponent"]) > 0 and 0 < float(n["decay_removed"]) < 1
    first, second = metrics
    assert first["decay_exponent_winners"] == "" and first["decay_removed_winners"] == ""
    rest0 = [float(n["decay_exponent"]) for n in neurons if n["task"] == "0"]
    assert math.isclose(float(first["decay_exponent_rest"]), np.mean(rest0), rel_tol=1e-5)
    # task 1's winners are the neurons labelled 0 after task 0
    labels0 = {n["neuron"]: n["label"] for n in neurons if n["task"] == "0"}
    won = [
        float(n["decay_removed"])
        for n in neurons
        if n["task"] == "1" and labels0[n["neuron"]] == "0"
    ]
    if won:
        assert math.isclose(float(second["decay_removed_winners"]), np.mean(won), rel_tol=1e-5)
    else:
        assert second["decay_removed_winners"] == ""

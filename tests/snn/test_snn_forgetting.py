"""ASP's decay phase under the tuned preset, in synthetic cases (hand-set traces and weights):
how much an old, insignificant neuron forgets in a task,
how little a recent one does, and that a forgotten neuron learns again."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from xbar.data import load_dataset
from xbar.experiments.retention import class_mean_images, pattern_classes
from xbar.learning import ASPParams
from xbar.learning.asp import leak_exponent
from xbar.snn import Network, NetworkParams
from xbar.synapses import IdealWeights

TASK_IMAGES = 140  # one task of Fig. 3
REPO = Path(__file__).resolve().parents[2]


def _net(rule, n_exc=3, **net):
    params = NetworkParams(n_exc=n_exc, normalise=False, min_spikes=0, **net)
    w0 = np.full((64, n_exc), 0.1)
    w0[:32, :] = 0.6  # every neuron holds the same pattern: the top half of the image
    return Network(
        params,
        64,
        16.0,
        rule,
        rng=np.random.default_rng(0),
        store=IdealWeights(w0, w_max=1.0),
        mean_fill=0.3,
    )


def test_tuned_erases_half_of_an_old_insignificant_neuron_s_pattern_in_one_task():
    rule = ASPParams.from_preset("tuned", w_base=0.1)
    net = _net(rule)
    s = net.state
    s.traces.post_slow[:] = [0.0, 20.0, 0.0]  # neuron 1 is recent on the slow trace
    s.theta[:] = [0.0, 0.0, 0.013]  # neuron 2 is significant (scale 2)
    w_before = net.weights()
    net.train(np.zeros((TASK_IMAGES, 64)), rng=np.random.default_rng(1))  # no input at all
    T = TASK_IMAGES * (net.params.t_present_s + net.params.t_rest_s)
    erased = 1.0 - (net.weights()[0] - 0.1) / (w_before[0] - 0.1)
    # neither recent nor significant: exp(-T / (tau_leak eps)), half the pattern in 70 s
    assert erased[0] == pytest.approx(
        1.0 - math.exp(-T / (rule.tau_leak_s * rule.post_eps)), rel=1e-9
    )
    assert erased[0] >= 0.30
    # recent (slow trace 20 at the start): under 1 %
    lam = leak_exponent(20.0, T, rule.tau_recency_s, rule.tau_leak_s, 1.0, rule.post_eps, 1.0)
    assert erased[1] == pytest.approx(1.0 - math.exp(-lam), rel=1e-6)
    assert erased[1] < 0.01
    # a raised threshold does not slow the default leak (significance = "none")...
    assert erased[2] == pytest.approx(erased[0], rel=1e-12)
    # ...and goes with the pattern it was raised for
    assert s.theta[2] < 0.013 * (1.0 - erased[2]) * 1.0001


def test_with_theta_as_significance_a_significant_neuron_forgets_more_slowly():
    net = _net(ASPParams.from_preset("tuned", w_base=0.1, significance="theta"))
    net.state.theta[:] = [0.0, 0.0, 0.013]
    w_before = net.weights()
    net.train(np.zeros((TASK_IMAGES, 64)), rng=np.random.default_rng(1))
    erased = 1.0 - (net.weights()[0] - 0.1) / (w_before[0] - 0.1)
    assert erased[0] == pytest.approx(erased[1], rel=1e-12)
    assert 0.2 < erased[2] < erased[0]


def _forget_then_learn(rule, seed, data, means):
    """Train 4 neurons on 60 zeros, leave them 140 images without input (the boost retries
    lengthen each), then show 120 ones; the neuron that learnt the most 0s: its pattern's
    spread before and after the pause, its threshold, its spikes and pattern class after."""
    zeros = data.images[data.labels == 0][:60]
    ones = data.images[data.labels == 1][:120]
    net = Network(
        NetworkParams(n_exc=4),
        64,
        16.0,
        rule,
        rng=np.random.default_rng(seed),
        mean_fill=data.mean_fill,
    )
    net.train(zeros, rng=np.random.default_rng(1))
    cls0, _ = pattern_classes(net.weights(), means, list(range(10)))
    old = int(np.argmax(net.state.theta))
    spread0, theta0 = np.std(net.weights()[:, old]), net.state.theta[old]
    net.train(np.zeros((TASK_IMAGES, 64)), rng=np.random.default_rng(2))
    spread1, theta1 = np.std(net.weights()[:, old]), net.state.theta[old]
    counts = net.train(ones, rng=np.random.default_rng(3))
    cls, r = pattern_classes(net.weights(), means, list(range(10)))
    return dict(
        cls0=cls0[old],
        spread=(spread0, spread1),
        theta=(theta0, theta1),
        spikes=int(counts[:, old].sum()),
        cls=cls[old],
        r=r[old],
    )


@pytest.mark.slow
def test_a_forgotten_neuron_fires_for_and_learns_the_next_class():
    data = load_dataset("digits")
    means = class_mean_images(data.images, data.labels, list(range(10)))
    silent_without = 0
    for seed in range(4):
        got = _forget_then_learn(ASPParams.from_preset("tuned"), seed, data, means)
        assert got["cls0"] == 0
        assert got["spread"][1] < 0.5 * got["spread"][0]  # most of the 0 is erased
        assert got["theta"][1] < 0.5 * got["theta"][0]  # and its threshold with it
        assert got["spikes"] > 0  # it fires for the next class
        assert got["cls"] == 1 and got["r"] > 0.5  # and learns it
        # keeping the threshold (forget_theta = false), the same neuron may stay silent
        kept = _forget_then_learn(
            ASPParams.from_preset("tuned", forget_theta=False), seed, data, means
        )
        silent_without += kept["spikes"] == 0
    assert silent_without >= 1


@pytest.mark.slow
def test_forgetting_theta_keeps_leaked_neurons_responsive(tmp_path):
    """A fast leak with the paper's Post and theta: keeping theta leaves leaked neurons
    silent (no label after the last task); forgetting it with the weights does not."""
    import dataclasses

    import pandas as pd

    from xbar.experiments.config import load_config
    from xbar.experiments.sequential import run_experiment

    cfg = load_config(REPO / "examples" / "sequential_digits.toml").with_overrides(rules=("asp",))
    silent = {}
    for ft in (False, True):
        rp = dict(cfg.rule_params)
        rp["asp"] = dataclasses.replace(
            rp["asp"], recency="post", significance="theta", forget_theta=ft, tau_leak_s=100.0
        )
        c = dataclasses.replace(cfg, rule_params=rp, figures=False, seeds=(0, 1))
        run_experiment(c, tmp_path / str(ft), progress=False)
        nb = pd.read_csv(tmp_path / str(ft) / "neurons.csv")
        silent[ft] = int((nb[nb.task == 2].label == -1).sum())
    assert silent[False] >= 6  # of 18 neurons over two seeds (measured 9)
    assert silent[True] == 0

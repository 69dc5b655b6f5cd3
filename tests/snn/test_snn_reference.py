"""The NumPy loop behind the WeightStore interface reproduces the compiled loop."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from xbar.errors import ConfigError
from xbar.learning import ASPParams, PowerLawParams, STDPParams
from xbar.snn import Network, NetworkParams
from xbar.snn.encoding import poisson_events, rates_Hz
from xbar.synapses import IdealWeights

sys.path.insert(0, str(Path(__file__).resolve().parent))
from snn_harness import Proxy  # noqa: E402


def _events(images, p, seed):
    rng = np.random.default_rng(seed)
    return [
        poisson_events(rates_Hz(img, 16.0, p.max_rate_Hz), p.n_steps, p.dt_s, rng=rng)
        for img in images
    ]


@pytest.mark.parametrize(
    "rule",
    [
        STDPParams(),
        PowerLawParams(),
        ASPParams(tau_leak_s=5.0, w_base=0.05, recency="post", forget_theta=False),
        ASPParams(
            tau_leak_s=5.0,
            w_base=0.05,
            recency="slow",
            tau_recency_s=2.0,
            significance="none",
            forget_theta=True,
        ),
    ],
    ids=["stdp", "powerlaw", "asp", "asp_slow_forget_theta"],
)
def test_reference_loop_matches_compiled(rule):
    images = np.random.default_rng(0).integers(0, 17, size=(4, 64)).astype(float)
    params = NetworkParams(n_exc=6)
    w0 = IdealWeights.random(64, 6, rng=np.random.default_rng(1))
    nets = []
    for store in (IdealWeights(w0.weights()), Proxy(IdealWeights(w0.weights()))):
        net = Network(
            params, 64, 16.0, rule, rng=np.random.default_rng(2), store=store, mean_fill=0.3
        )
        counts = net.train_events(_events(images, net.params, 3))
        nets.append((net, counts))
    (a, ca), (b, cb) = nets
    assert np.array_equal(ca, cb) and ca.sum() > 0
    np.testing.assert_allclose(b.weights(), a.weights(), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(b.state.theta, a.state.theta, rtol=1e-9)
    assert b.store.calls["forward"] > 0 and b.store.calls["update"] > 0
    assert b.store.calls["normalise"] == len(images)
    if isinstance(rule, ASPParams):
        assert b.store.calls["decay"] > 0
    # inference through the Python interface reads through forward() too
    before = b.store.calls["forward"]
    resp_a = a.respond(images, rng=np.random.default_rng(5))
    resp_b = b.respond(images, rng=np.random.default_rng(5))
    assert np.array_equal(resp_a, resp_b) and b.store.calls["forward"] > before


def test_a_non_store_is_refused():
    with pytest.raises(ConfigError, match="does not implement WeightStore"):
        Network(
            NetworkParams(n_exc=2),
            4,
            16.0,
            None,
            rng=np.random.default_rng(0),
            store=np.zeros((4, 2)),
        )

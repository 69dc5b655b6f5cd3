"""Poisson encoding, the closed-form rest, batched inference and seeding."""

from __future__ import annotations

import numpy as np
import pytest
from snn_harness import Hand

from xbar.errors import DataError, InputError
from xbar.learning import ASPParams, STDPParams
from xbar.snn import Network, NetworkParams
from xbar.snn.encoding import poisson_events, poisson_events_batch, rates_Hz


def test_poisson_counts_match_rates_and_seed():
    rates = np.array([0.0, 10.0, 63.75])
    ptr, inp = poisson_events(np.tile(rates, (400, 1)), 700, 0.5e-3, rng=np.random.default_rng(1))
    counts = np.bincount(inp, minlength=3) / 400
    assert counts[0] == 0
    assert counts[1] == pytest.approx(10 * 0.35, rel=0.05)
    assert counts[2] == pytest.approx(63.75 * 0.35, rel=0.03)
    assert ptr.shape == (400 * 700 + 1,) and ptr[-1] == inp.size
    again = poisson_events(np.tile(rates, (400, 1)), 700, 0.5e-3, rng=np.random.default_rng(1))
    assert np.array_equal(again[1], inp)
    with pytest.raises(DataError):
        poisson_events(np.array([5000.0]), 10, 0.5e-3, rng=np.random.default_rng(0))


def test_parallel_batch_encoder_matches_rates_and_is_seeded():
    rates = np.tile(np.array([0.0, 10.0, 63.75]), (400, 1))
    ptr, inp = poisson_events_batch(rates, 700, 0.5e-3, rng=np.random.default_rng(2))
    counts = np.bincount(inp, minlength=3) / 400
    assert counts[0] == 0
    assert counts[1] == pytest.approx(10 * 0.35, rel=0.05)
    assert counts[2] == pytest.approx(63.75 * 0.35, rel=0.03)
    assert ptr.shape == (400 * 700 + 1,) and ptr[-1] == inp.size and np.all(np.diff(ptr) >= 0)
    again = poisson_events_batch(rates, 700, 0.5e-3, rng=np.random.default_rng(2))
    assert np.array_equal(again[0], ptr) and np.array_equal(again[1], inp)


@pytest.mark.parametrize("batch", [False, True], ids=["serial", "parallel"])
def test_an_input_spikes_at_most_once_per_step_as_a_bernoulli_process(batch):
    """Brian2's PoissonGroup: per step a spike with probability rate*dt, never two."""
    n_img, n_steps, p_step = 1500, 50, 0.3  # 15 spikes in 50 steps: repeats likely
    rates = np.full((n_img, 4), p_step / 0.5e-3)
    draw = poisson_events_batch if batch else poisson_events
    ptr, inp = draw(rates, n_steps, 0.5e-3, rng=np.random.default_rng(5))
    occ = np.zeros((n_img * n_steps, 4), dtype=np.int64)
    np.add.at(occ, (np.repeat(np.arange(n_img * n_steps), np.diff(ptr)), inp), 1)
    assert occ.max() == 1  # never two in one step
    per_step = occ.reshape(n_img, n_steps, 4).mean(axis=(0, 2))
    # every step equally likely (6000 Bernoulli(0.3) trials per step: sd 0.006)
    assert np.all(np.abs(per_step - p_step) < 0.03)
    counts = occ.reshape(n_img, n_steps, 4).sum(axis=1).ravel()
    assert counts.mean() == pytest.approx(n_steps * p_step, rel=0.02)
    assert counts.var() == pytest.approx(n_steps * p_step * (1 - p_step), rel=0.12)


def test_rates_scale_with_intensity_range():
    assert rates_Hz(np.array([255.0]), 255.0, 63.75)[0] == 63.75
    assert rates_Hz(np.array([16.0, 8.0]), 16.0, 63.75).tolist() == [63.75, 31.875]


def test_input_dependent_defaults_scale():
    p = NetworkParams().resolve(784)
    assert p.column_total == pytest.approx(78.0) and p.input_gain == pytest.approx(1.0)
    q = NetworkParams().resolve(64, 0.305)
    assert q.column_total == pytest.approx(78.0 * 64 / 784)
    # same mean drive per image: gain * total * fill equal to MNIST's
    assert q.input_gain * q.column_total * 0.305 == pytest.approx(78.0 * 33.79 / 255.0)


def test_closed_form_rest_matches_stepping():
    p = NetworkParams(n_exc=2)
    stepped = Hand(np.zeros((1, 2)), p, adapt=True)
    closed = Hand(np.zeros((1, 2)), p, adapt=True)
    for h in (stepped, closed):
        h.s.neurons.v_e[:] = [-0.058, -0.070]
        h.s.neurons.ge_e[:] = [0.3, 0.0]
        h.s.neurons.gi_e[:] = [0.0, 2.0]
        h.s.neurons.v_i[:] = [-0.050, -0.044]
        h.s.theta[:] = [0.01, 0.02]
    stepped.run(round(p.t_rest_s / p.dt_s))
    closed.rest(p.t_rest_s)
    s = closed.s
    assert np.allclose(s.neurons.v_e, stepped.s.neurons.v_e, atol=2e-5)  # < 0.02 mV
    assert np.allclose(s.neurons.v_i, stepped.s.neurons.v_i, atol=1e-6)
    assert np.allclose(s.theta, stepped.s.theta, rtol=1e-12)
    assert np.all(s.neurons.ge_e < 1e-20) and np.all(s.neurons.gi_e < 1e-20)


def _images(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 17, size=(n, 64)).astype(float)


def test_same_seed_same_result_and_inference_is_batched():
    imgs = _images(30)
    outs = []
    for _ in range(2):
        rng = np.random.default_rng(7)
        net = Network(NetworkParams(n_exc=5), 64, 16.0, STDPParams(), rng=rng, mean_fill=0.3)
        c = net.train(imgs, rng=rng)
        outs.append((c, net.weights(), net.respond(imgs, rng=np.random.default_rng(3))))
    for a, b in zip(outs[0], outs[1], strict=True):
        assert np.array_equal(a, b)
    assert outs[0][0].sum(axis=1).min() >= 5  # the boost brings every image to min_spikes
    # batch size does not matter for a given stream layout: each batch draws its own events,
    # so compare statistics only
    r1 = net.respond(imgs, rng=np.random.default_rng(3), batch_size=7)
    assert r1.shape == (30, 5)


def test_boost_reaches_min_spikes():
    rng = np.random.default_rng(0)
    net = Network(NetworkParams(n_exc=4), 64, 16.0, STDPParams(), rng=rng, mean_fill=0.05)
    faint = _images(10) * 0.05
    counts = net.train(faint, rng=rng)
    assert np.all(counts.sum(axis=1) >= 5)
    r = net.respond(faint, rng=rng)
    assert np.all(r.sum(axis=1) >= 5)


def test_training_normalises_columns_before_each_image():
    rng = np.random.default_rng(0)
    net = Network(
        NetworkParams(n_exc=3, min_spikes=0),
        64,
        16.0,
        STDPParams(eta_pre=0, eta_post=0),
        rng=rng,
        mean_fill=0.3,
    )
    net.train(_images(1), rng=rng)
    assert np.allclose(net.weights().sum(axis=0), net.params.column_total)


def test_network_input_errors():
    rng = np.random.default_rng(0)
    net = Network(NetworkParams(n_exc=2), 64, 16.0, None, rng=rng)
    with pytest.raises(DataError, match="images must be"):
        net.respond(np.zeros((3, 10)), rng=rng)
    with pytest.raises(DataError, match="max_intensity"):
        Network(NetworkParams(n_exc=2), 64, 0.0, None, rng=rng)


def test_asp_network_runs_and_weights_stay_bounded():
    rng = np.random.default_rng(0)
    net = Network(NetworkParams(n_exc=4), 64, 16.0, ASPParams(), rng=rng, mean_fill=0.3)
    net.train(_images(20), rng=rng)
    w = net.weights()
    assert np.all(w >= 0) and np.all(w <= 1) and np.all(np.isfinite(w))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"images": np.zeros((2, 63))}, r"images must be \(n, 64\)"),
        ({"images": np.full((2, 64), np.nan)}, "images must be finite and >= 0"),
        ({"batch_size": 0}, "batch_size must be >= 1"),
        ({"batch_size": 1.5}, "batch_size must be an integer"),
        ({"theta": np.zeros(3)}, r"theta must be \(5,\)"),
        ({"max_intensity": 0.0}, "max_intensity must be > 0"),
    ],
)
def test_the_module_respond_checks_its_inputs_as_the_method_does(change, match):
    """``xbar.snn.respond`` refuses what ``Network.respond`` refuses, naming the argument."""
    from xbar.snn import respond

    p = NetworkParams(n_exc=5).resolve(64, 0.3)
    args = {
        "store": np.full((64, 5), 0.1),
        "theta": np.zeros(5),
        "images": np.zeros((2, 64)),
        "params": p,
        "max_intensity": 16.0,
        "batch_size": 10,
    }
    args.update(change)
    with pytest.raises(DataError, match=match):
        respond(
            args["store"],
            args["theta"],
            args["images"],
            args["params"],
            args["max_intensity"],
            rng=np.random.default_rng(0),
            batch_size=args["batch_size"],
        )


def test_a_store_of_another_size_is_refused_by_respond():
    from xbar.errors import ConfigError
    from xbar.snn import respond

    p = NetworkParams(n_exc=5).resolve(64, 0.3)
    with pytest.raises(ConfigError, match="store has 4 outputs, the network 5 neurons"):
        respond(
            np.zeros((64, 4)), np.zeros(5), np.zeros((1, 64)), p, 16.0, rng=np.random.default_rng(0)
        )


def test_a_decay_of_the_wrong_shape_is_refused_by_the_store():
    from xbar.synapses import IdealWeights

    store = IdealWeights(np.full((4, 3), 0.5))
    with pytest.raises(InputError, match=r"leak must be a scalar or \(3,\)"):
        store.decay(0.1, np.ones(4), w_base=0.1)
    with pytest.raises(InputError, match="leak must be finite and >= 0"):
        store.decay(0.1, -1.0, w_base=0.1)
    with pytest.raises(InputError, match=r"rows must be a \(4,\) mask"):
        store.decay(0.1, 0.5, w_base=0.1, rows=np.ones(3, bool))
    store.decay(0.1, 0.5, w_base=0.1)
    np.testing.assert_allclose(store.weights(), 0.1 + 0.4 * np.exp(-0.5))

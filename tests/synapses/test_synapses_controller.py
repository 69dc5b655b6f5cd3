"""The programming controller: what it knows (the nominal card, the pulses it applied, the
clock) against the oracle that reads each cell's hidden state.

On a card without spread or noise the two controllers are the same controller; with a
device-to-device spread the model controller's belief parts from the cells, more with more
spread and more updates, and a verify read pulls it back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from xbar.cli import main
from xbar.data import load_dataset
from xbar.learning import ASPParams
from xbar.snn import Network, NetworkParams
from xbar.synapses import DeviceSynapses, IdealWeights, synapse_config

REPO = Path(__file__).resolve().parents[2]
PERFECT = str(REPO / "examples" / "devices" / "perfect_rram.toml")


def _store(card, controller, *, sigma=None, w0=None, track_belief=None, **extra):
    doc = {"card": card, "controller": controller, "max_pulses": 1000, **extra}
    if sigma is not None:
        doc["d2d_sigma"] = sigma
    cfg = synapse_config(doc, source="t.toml", base_dir=None)
    if w0 is None:
        w0 = np.random.default_rng(0).uniform(0.2, 0.8, (32, 8))
    return DeviceSynapses(cfg, w0, w_base=0.1, rng=1, track_belief=track_belief)


def _updates(store, n_updates, seed=2):
    """``n_updates`` sparse random weight changes, one second apart."""
    rng = np.random.default_rng(seed)
    shape = (store.n_inputs, store.n_outputs)
    for k in range(n_updates):
        dw = np.where(rng.random(shape) < 0.3, rng.normal(0.0, 0.05, shape), 0.0)
        store.update(dw, t_s=1.0 + k)
    return store


def _belief_error(store):
    """RMS distance between the weights the controller believes and the cells' true ones."""
    return float(np.sqrt(np.mean((store.weights() - store.believed_weights()) ** 2)))


@pytest.mark.parametrize(
    "card,extra",
    [
        ("sno_synapse", {}),
        ("sno_synapse", {"programming": "verify", "scheme": "v_half"}),
        (PERFECT, {"mapping": "differential", "scheme": "v_half"}),
        (PERFECT, {"programming": "verify"}),
    ],
)
def test_on_a_noiseless_nominal_card_both_controllers_give_the_same_store(card, extra):
    """The model controller's belief kept apart from the cells (as on a card with spread)
    stays the cells' own state, bit for bit: so where nothing can part them the store uses
    the cells as the belief."""
    stores = [
        _updates(_store(card, c, track_belief=True, **extra), 12) for c in ("model", "oracle")
    ]
    for s in stores:
        s.decay(5.0, np.full(s.n_outputs, 0.3), w_base=0.1, t_s=20.0)
        s.normalise(12.0, t_s=30.0)
    model, oracle = stores
    assert np.array_equal(model.weights(), oracle.weights())
    assert np.array_equal(model.believed_weights(), model.weights())
    assert np.array_equal(model.conductances(40.0), oracle.conductances(40.0))
    assert model.counters() == oracle.counters()
    assert model.take_records().equals(oracle.take_records())


def test_a_noiseless_network_run_is_the_same_under_either_controller():
    data = load_dataset("digits")
    images = data.images[data.labels == 0][:6]
    p = NetworkParams(n_exc=9)
    w0 = IdealWeights.random(64, 9, rng=np.random.default_rng(0)).weights()
    w_base = p.resolve(64, data.mean_fill).column_total / 64
    nets = []
    for controller in ("model", "oracle"):
        cfg = synapse_config(
            {"card": "sno_synapse", "controller": controller}, source="t.toml", base_dir=None
        )
        store = DeviceSynapses(cfg, w0, w_base=w_base, rng=1, track_belief=True)
        net = Network(
            p,
            64,
            data.max_intensity,
            ASPParams(),
            rng=np.random.default_rng(0),
            store=store,
            mean_fill=data.mean_fill,
        )
        net.train(images, rng=np.random.default_rng(3))
        nets.append(net)
    assert np.array_equal(nets[0].weights(), nets[1].weights())
    assert nets[0].store.counters() == nets[1].store.counters()


@pytest.mark.parametrize("card", ["sno_synapse", "rram"])
def test_the_oracle_s_belief_is_the_truth(card):
    assert _belief_error(_updates(_store(card, "oracle", sigma=0.2), 20)) == 0.0


@pytest.mark.parametrize("card", ["sno_synapse", "rram"])
def test_the_model_controller_s_error_grows_with_the_spread_and_the_updates(card):
    """Measured (32 x 8 array, 30 % of the weights changed by N(0, 0.05) per update): SNO
    0.044 -> 0.048 (spread 0.05, 5 -> 50 updates) and 0.176 -> 0.191 (spread 0.2); RRAM
    0.007 -> 0.024 and 0.035 -> 0.095 (``python benchmarks/controller_error.py``).  An SNO
    weight's zero is the undoped cell, whose conductance carries the pristine conductance's
    spread: the controller cannot know it, so most of the SNO error is there before any
    update (0.044 at none), and each update adds a little."""
    err = {
        (s, n): _belief_error(_updates(_store(card, "model", sigma=s), n))
        for s in (0.0, 0.05, 0.2)
        for n in (0, 5, 50)
    }
    growth = 1.5 if card == "rram" else 1.03
    for s in (0.05, 0.2):
        assert err[s, 50] > growth * err[s, 5] > err[s, 0]
    for n in (5, 50):
        assert err[0.2, n] > 2.0 * err[0.05, n]
    assert err[0.05, 5] > 0.003  # the belief has parted from the cells
    assert err[0.0, 50] == 0.0  # and does not without a spread


@pytest.mark.parametrize("card", ["sno_synapse", "rram"])
def test_verify_bounds_the_model_controller_s_error(card):
    """A verify read becomes the controller's belief: after 50 updates its error is the read's
    (measured at most 0.0006 against 0.024-0.12 open loop), whatever the spread."""
    for sigma in (0.05, 0.2):
        open_loop = _belief_error(_updates(_store(card, "model", sigma=sigma), 50))
        verified = _belief_error(
            _updates(_store(card, "model", sigma=sigma, programming="verify"), 50)
        )
        assert verified < 0.003 < open_loop
        assert verified < open_loop / 10


def test_a_bad_controller_exits_2_naming_the_field(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        '[experiment]\nrules = ["stdp"]\nseeds = [0]\n[synapses]\ncard = "rram"\n'
        'controller = "psychic"\n[[tasks]]\nclasses = [0]\ncount = 2\n'
    )
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "synapses.controller" in err and "'model'" in err and err.count("\n") == 1

"""Experiments on device synapses: the run, its pulse schedule, replay, and the ideal limit."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from xbar.cli import main
from xbar.data import load_dataset
from xbar.experiments.config import config_from_dict, load_config
from xbar.experiments.sequential import PULSE_COLUMNS, device_store, run_experiment
from xbar.learning import ASPParams, PowerLawParams, STDPParams
from xbar.snn import Network, NetworkParams
from xbar.synapses import DeviceSynapses, IdealWeights, synapse_config
from xbar.tomlwrite import dumps

REPO = Path(__file__).resolve().parents[2]
PERFECT = REPO / "examples" / "devices" / "perfect_rram.toml"


def _doc(synapses: dict, rules=("asp",), count=12) -> dict:
    return {
        "experiment": {"rules": list(rules), "seeds": [0]},
        "data": {"assign_per_class": 10, "test_per_class": 10},
        "network": {"n_exc": 6},
        "synapses": synapses,
        "tasks": [{"classes": [0], "count": count}, {"classes": [1], "count": count}],
    }


@pytest.mark.slow
def test_device_run_writes_metrics_pulses_and_figures(tmp_path):
    cfg = config_from_dict(
        _doc({"card": "sno_synapse", "compare_ideal": True}, rules=("stdp", "asp")),
        source="t.toml",
        base_dir=REPO,
    )
    run_experiment(cfg, tmp_path, progress=False)
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert len(rows) == 2 * 2 * 2  # rules x synapses x tasks
    for col in ("synapses", "pulses_program", "pulses_decay", "e_program_J", "e_read_J"):
        assert col in rows[0]
    dev = [r for r in rows if r["synapses"] == "sno_synapse"]
    ideal = [r for r in rows if r["synapses"] == "ideal"]
    assert all(int(r["pulses_program"]) > 0 and float(r["e_read_J"]) > 0 for r in dev)
    assert all(r["pulses_program"] == "" for r in ideal)
    assert all(int(r["pulses_decay"]) > 0 for r in dev if r["rule"] == "asp")
    table = pd.read_parquet(tmp_path / "pulses.parquet")
    assert list(table.columns) == PULSE_COLUMNS
    assert set(table.phase.astype(str)) <= {"recovery", "decay", "verify", "disturb"}
    assert set(table.rule) == {"stdp", "asp"} and set(table.task) == {0, 1}
    for name in (
        "weights_asp_task1.png",
        "weights_asp_ideal_task1.png",
        "conductances_asp_task1.png",
        "pulses_asp.png",
    ):
        assert (tmp_path / name).stat().st_size > 1000
    # the resolved config runs again and keeps the device table
    again = load_config(tmp_path / "config.toml")
    assert again.synapses is not None and again.synapses.card_name == "sno_synapse"


@pytest.mark.slow
def test_record_pulses_off_writes_no_schedule(tmp_path):
    cfg = config_from_dict(
        _doc({"card": "sno_synapse", "record_pulses": False}, count=4),
        source="t.toml",
        base_dir=REPO,
    )
    run_experiment(cfg, tmp_path, progress=False)
    assert not (tmp_path / "pulses.parquet").exists()


@pytest.mark.slow
@pytest.mark.parametrize("card", ["sno_synapse", "rram"])
def test_replaying_the_schedule_reproduces_the_conductances_exactly(tmp_path, card):
    syn = {"card": card, "mapping": "differential"}
    if card == "rram":
        syn["pulse_width_s"] = 1e-8
    cfg = config_from_dict(
        _doc(syn, rules=("asp", "stdp"), count=10), source="t.toml", base_dir=REPO
    )
    run_experiment(cfg, tmp_path, progress=False)
    table = pd.read_parquet(tmp_path / "pulses.parquet")
    data = load_dataset(cfg.data)
    for rule in ("asp", "stdp"):
        saved = np.load(tmp_path / f"conductances_{rule}_task1.npz")
        fresh = device_store(cfg, rule, 0, n_inputs=data.n_pixels, mean_fill=data.mean_fill)
        mine = table[table.rule == rule]
        assert len(mine) > 0
        fresh.replay(mine)
        assert np.array_equal(fresh.conductances(float(saved["time_s"])), saved["g_S"])


def _pair(rule, normalise: bool):
    data = load_dataset("digits")
    p = NetworkParams(n_exc=9, normalise=normalise)
    w0 = IdealWeights.random(64, 9, rng=np.random.default_rng(0)).weights()
    cfg = synapse_config(
        {
            "card": str(PERFECT),
            "normalise_tol": 0.0,
            "max_pulses": 100000,
            "record_pulses": False,
            "decay": "commanded",  # the ideal store's exponential, toward its baseline
        },
        source="t.toml",
        base_dir=None,
    )
    w_base = p.resolve(64, data.mean_fill).column_total / 64
    nets = [
        Network(
            p,
            64,
            data.max_intensity,
            rule,
            rng=np.random.default_rng(0),
            store=store,
            mean_fill=data.mean_fill,
        )
        for store in (IdealWeights(w0), DeviceSynapses(cfg, w0, w_base=w_base, rng=1))
    ]
    return data.images[data.labels == 0][:20], nets


# ASP's recovery phase with the paper's decay phase at a 1e5 s leak (nearly off)
# (and Diehl & Cook's homeostasis, the network's)
ASP_RECOVERY = ASPParams(
    tau_leak_s=1e5, recency="post", significance="theta", forget_theta=False, homeostasis="network"
)


@pytest.mark.parametrize("rule", [PowerLawParams(), ASP_RECOVERY], ids=["powerlaw", "asp"])
def test_a_perfect_device_reproduces_the_ideal_network(rule):
    """Linear, noiseless, non-volatile cells with 1e-4 steps: with the same input spikes the
    network spikes exactly as on ideal synapses, image after image (20 images), and the
    weights stay within 2e-3 (20 steps) of the ideal ones."""
    images, (ideal, device) = _pair(rule, True)
    r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
    for img in images:
        c1 = ideal.train(img[None], rng=r1)
        c2 = device.train(img[None], rng=r2)
        assert np.array_equal(c1, c2)
    assert np.abs(ideal.weights() - device.weights()).max() < 2e-3


def test_a_perfect_device_tracks_ideal_asp_with_its_decay_phase():
    """At the defaults the decay phase moves every silent cell a fraction of a 1e-4 step per
    rest; leak pulses round it stochastically, so spikes flip within a few images.  The
    weights still agree on average to 5e-3 after 20 images (measured 2.5e-3), correlation
    > 0.99 (measured 0.998)."""
    images, (ideal, device) = _pair(ASPParams(), True)
    r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
    for img in images:
        ideal.train(img[None], rng=r1)
        device.train(img[None], rng=r2)
    d = np.abs(ideal.weights() - device.weights())
    assert d.mean() < 5e-3
    assert np.corrcoef(ideal.weights().ravel(), device.weights().ravel())[0, 1] > 0.99


def test_a_perfect_device_tracks_ideal_trace_stdp():
    """Trace STDP depresses every active synapse by up to 1e-4 at each input spike, one
    device step: stochastic rounding keeps it unbiased but not exact, and a spike flips
    after a few images (WTA ties).  The weights still agree to 1.5e-2 at worst and 1e-3 on
    average after 20 images (measured 1.0e-2 and 4e-4), correlation > 0.999."""
    images, (ideal, device) = _pair(STDPParams(), False)
    r1, r2 = np.random.default_rng(5), np.random.default_rng(5)
    for img in images:
        ideal.train(img[None], rng=r1)
        device.train(img[None], rng=r2)
    d = np.abs(ideal.weights() - device.weights())
    assert d.max() < 1.5e-2 and d.mean() < 1e-3
    assert np.corrcoef(ideal.weights().ravel(), device.weights().ravel())[0, 1] > 0.999


def test_bad_synapses_in_a_run_config_exit_2_naming_the_field(tmp_path, capsys):
    doc = _doc({"card": "sno_synapse", "programing": "verify"})
    path = tmp_path / "bad.toml"
    path.write_text(dumps(doc))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "synapses.programing" in err and "did you mean 'programming'" in err
    doc = _doc({"card": "sno_gas"})
    path.write_text(dumps(doc))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "synapses.card" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_resume_with_fewer_seeds_keeps_every_kept_run_s_pulses(tmp_path):
    doc = _doc({"card": "sno_synapse"}, rules=("stdp",), count=3)
    doc["experiment"]["seeds"] = [0, 1]
    cfg = config_from_dict(doc, source="t.toml", base_dir=REPO)
    run_experiment(cfg, tmp_path, progress=False)
    full = pd.read_parquet(tmp_path / "pulses.parquet")
    assert set(full.seed) == {0, 1}
    # resume with seed 1 only: seed 0's rows stay in metrics.csv, so its pulses stay too
    run_experiment(cfg.with_overrides(seed=1), tmp_path, progress=False, resume=True)
    again = pd.read_parquet(tmp_path / "pulses.parquet")
    assert set(again.seed) == {0, 1}
    pd.testing.assert_frame_equal(
        again.sort_values(list(again.columns)).reset_index(drop=True),
        full.sort_values(list(full.columns)).reset_index(drop=True),
    )

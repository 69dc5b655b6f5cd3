"""The device crossbar as a weight store: mapping, programming, decay, reads, records."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xbar.array import CrossbarParams, CrossbarSolver
from xbar.errors import ConfigError
from xbar.resources import device_models_dir
from xbar.synapses import DeviceSynapses, synapse_config
from xbar.synapses import decay as K

CARDS = ["sno_synapse", "rram", "spin_dw"]


def store(table: dict, w0: np.ndarray, *, w_base: float = 0.1, seed: int = 1, tmp=None):
    cfg = synapse_config(table, source="test.toml", base_dir=tmp)
    return DeviceSynapses(cfg, w0, w_max=1.0, w_base=w_base, rng=seed)


def w_init(rows=16, cols=5, seed=0):
    return (np.random.default_rng(seed).random((rows, cols)) + 0.01) * 0.3


@pytest.mark.parametrize("mapping", ["reference", "differential"])
@pytest.mark.parametrize("card", CARDS)
def test_mapping_round_trip(card, mapping):
    w0 = w_init()
    s = store({"card": card, "mapping": mapping}, w0)
    w = s.weights()
    if card == "spin_dw":  # 16 wall positions: the nearest level, within half a step
        assert np.abs(w - w0).max() <= 0.5 / 15 + 1e-12
    else:
        np.testing.assert_allclose(w, w0, atol=1e-12)
    g = s.conductances()
    assert g.shape == (16, 10 if mapping == "differential" else 6)
    assert np.all(g >= s.g_min_S * (1 - 1e-12)) and np.all(g <= s.g_max_S * (1 + 1e-12))
    # the read sees what is programmed (ideal read, no noise)
    spikes = np.zeros(16)
    spikes[[1, 4, 9]] = 1
    np.testing.assert_allclose(s.forward(spikes), spikes @ w, rtol=1e-12)


@pytest.mark.parametrize("card", CARDS)
def test_programming_moves_the_right_way_and_stops_at_the_window(card):
    w0 = np.full((4, 2), 0.3)
    s = store({"card": card, "max_pulses": 5000}, w0)
    dw = np.zeros((4, 2))
    dw[:, 0] = 0.1
    dw[:, 1] = -0.1
    s.update(dw, t_s=0.0)
    w = s.weights()
    assert np.all(w[:, 0] > 0.3) and np.all(w[:, 1] < 0.3)
    for _ in range(30):  # drive to the bounds
        s.update(np.column_stack([np.full(4, 1.0), np.full(4, -1.0)]), t_s=0.0)
    w = s.weights()
    g = s.conductances(0.0)
    assert np.all(w <= 1.0 + 1e-9) and np.all(w >= -1e-9)
    assert np.all(g <= s.g_max_S * (1 + 1e-12)) and np.all(g >= s.g_min_S * (1 - 1e-12))
    assert w[:, 0].min() > 0.8 and w[:, 1].max() < 0.05
    c = s.counters()
    assert c.pulses_program > 0 and c.e_program_J > 0


def test_open_loop_rounding_is_unbiased_for_small_updates():
    """A change far below one pulse's step happens on average (stochastic rounding)."""
    w0 = np.full((400, 1), 0.3)
    s = store({"card": "rram", "pulse_width_s": 1e-7}, w0)
    step_w = s.cells.card.rram.dg_pot_S * math.exp(-s.cells.card.rram.nl_pot * 0.3) / s.scale_S
    s.update(np.full((400, 1), 0.05 * step_w), t_s=0.0)
    pulses = s.counters().pulses_program
    assert 0.02 * 400 < pulses < 0.09 * 400  # expected 0.05 per cell
    assert np.mean(s.weights() - 0.3) == pytest.approx(0.05 * step_w, rel=0.5)


def test_verify_reaches_its_tolerance_on_a_noiseless_card():
    w0 = np.full((6, 3), 0.2)
    s = store(
        {
            "card": "sno_synapse",
            "programming": "verify",
            "verify_tol": 0.002,
            "verify_iterations": 8,
        },
        w0,
    )
    dw = np.random.default_rng(3).uniform(-0.15, 0.15, (6, 3))
    s.update(dw, t_s=0.0)
    np.testing.assert_allclose(s.weights(), w0 + dw, atol=0.002)
    c = s.counters()
    assert c.verify_failed == 0 and c.pulses_verify > 0


def test_commanded_sno_gate_leak_matches_the_ideal_asp_leak(tmp_path):
    """decay = 'commanded' on a card with a gate leak regime: over a rest it realises
    exp(-lam) of each column's distance from w_base (the factor the ideal store applies), to
    rounding."""
    card = tmp_path / "sno_leaky.toml"
    text = (device_models_dir() / "sno_synapse.toml").read_text()
    assert "v_slope_V = 0.25\n" in text
    card.write_text(text.replace("v_slope_V = 0.25\n", "v_slope_V = 0.25\nk_leak_per_s = 1.0\n", 1))
    w0 = w_init(32, 4, seed=5)
    s = store({"card": str(card), "decay": "commanded"}, w0, w_base=0.1, tmp=tmp_path)
    lam = np.array([0.0, 1e-4, 0.05, 1.3])
    s.decay(0.15, lam, w_base=0.1, t_s=0.0)
    ideal = 0.1 + (w0 - 0.1) * np.exp(-lam)[None, :]
    # the hold regime (hours) adds a relative drift of ~1e-5 over 0.15 s
    np.testing.assert_allclose(s.weights(), ideal, atol=2e-5)
    assert s.counters().pulses_decay == 3  # one gate-leak interval per leaking column


@pytest.mark.parametrize("card", ["rram", "spin_dw"])
def test_commanded_leak_pulses_move_non_volatile_cells_toward_the_baseline(card):
    w0 = np.full((200, 2), 0.6)
    s = store({"card": card, "max_pulses": 1000, "decay": "commanded"}, w0, w_base=0.1)
    before = s.weights()
    s.decay(0.15, np.array([0.0, 0.7]), w_base=0.1, t_s=0.0)
    w = s.weights()
    np.testing.assert_array_equal(w[:, 0], before[:, 0])
    asked = 0.5 * (1 - math.exp(-0.7))  # toward 0.1 by this much
    moved = 0.6 - w[:, 1].mean()
    # open loop: counts from the step at the present state, which shrinks as a nonlinear
    # cell moves (RRAM), or the mean switching probability (spin): right way, right size
    assert 0.5 * asked < moved < 1.2 * asked
    assert s.counters().pulses_decay > 0


def test_a_volatile_card_forgets_without_updates():
    w0 = np.full((8, 2), 0.4)
    s = store({"card": "sno_gated"}, w0)
    s.begin_image(2.0, learn=False)
    # gate floating: protons leave every cell, the reference column's too, within a second:
    # all conductances rise to the pristine value and the weights are gone
    assert np.all(np.abs(s.weights()) < 0.05)
    assert np.all(s.conductances() > 0.95 * s.g_max_S)
    hold = store({"card": "sno_synapse"}, w0)
    hold.begin_image(2.0, learn=False)
    np.testing.assert_allclose(hold.weights(), w0, atol=1e-4)


def test_stuck_cells_do_not_move_and_levels_quantise(tmp_path):
    card = tmp_path / "rram_faulty.toml"
    base = str(device_models_dir() / "rram.toml")
    text = (
        open(base)
        .read()
        .replace("[variability]", "[variability]\nstuck_off_fraction = 0.2\nlevels = 33")
    )
    card.write_text(text)
    w0 = np.full((50, 4), 0.5)
    s = store({"card": str(card), "max_pulses": 1000}, w0, tmp=tmp_path)
    g0 = s.conductances(0.0)
    s.update(np.full((50, 4), 0.2), t_s=0.0)
    g1 = s.conductances(0.0)
    stuck = s.cells.stuck_off.T  # (rows, cols)
    assert stuck.any()
    np.testing.assert_array_equal(g1[stuck], g0[stuck])
    step = (s.cells.g_max_S - s.cells.g_min_S) / 32
    k = (g1 - s.cells.g_min_S) / step
    np.testing.assert_allclose(k, np.rint(k), atol=1e-9)


def test_cycle_noise_and_spread_act_during_learning(tmp_path):
    card = tmp_path / "sno_noisy.toml"
    base = str(device_models_dir() / "sno_synapse.toml")
    card.write_text(
        open(base)
        .read()
        .replace(
            "[variability]",
            "[variability]\ncycle_noise = 0.3\n"
            '[variability.spread."sno.conditions.dope.k_fast_per_s"]\nsigma = 0.2',
        )
    )
    w0 = np.full((40, 3), 0.3)
    clean = store({"card": "sno_synapse"}, w0)
    noisy = store({"card": str(card)}, w0, tmp=tmp_path)
    dw = np.full((40, 3), 0.05)
    clean.update(dw, t_s=0.0)
    noisy.update(dw, t_s=0.0)
    # nominal cells from one state: a count of n or n + 1 pulses (stochastic rounding) only
    assert len(np.unique(np.round(clean.weights(), 12))) <= 2
    assert len(np.unique(np.round(noisy.weights(), 12))) > 50


def test_v_half_disturbs_the_half_selected_cells():
    w0 = np.full((6, 3), 0.3)
    quiet = store({"card": "sno_synapse"}, w0)
    loud = store({"card": "sno_synapse", "scheme": "v_half"}, w0)
    dw = np.zeros((6, 3))
    dw[[0, 2], 1] = 0.05
    for s in (quiet, loud):
        s.update(dw, t_s=0.0)
    assert loud.counters().pulses_disturb > 0 and quiet.counters().pulses_disturb == 0
    # an unprogrammed cell in a programmed row (row 0, column 0) moved only under V/2
    assert quiet.weights()[0, 0] == pytest.approx(0.3, abs=1e-12)
    assert loud.weights()[0, 0] != pytest.approx(0.3, abs=1e-9)
    rec = loud.take_records()
    assert set(rec.phase.astype(str)) == {"recovery", "disturb"}
    assert np.allclose(rec.amplitude_V[rec.phase == "disturb"], 0.5 * loud.config.amplitude_V)


def test_read_noise_acts_per_read(tmp_path):
    card = tmp_path / "sno_read_noise.toml"
    base = str(device_models_dir() / "sno_synapse.toml")
    card.write_text(open(base).read().replace("[variability]", "[variability]\nread_noise = 0.05"))
    w0 = np.full((30, 2), 0.3)
    s = store({"card": str(card), "mapping": "differential"}, w0, tmp=tmp_path)
    spikes = np.zeros((4000, 30))
    spikes[:, :10] = 1
    out = s.forward(spikes)
    g = s.conductances()
    expected_sd = 0.05 * np.sqrt((g[:10, 0] ** 2 + g[:10, 2] ** 2).sum()) / abs(s.scale_S)
    assert out[:, 0].mean() == pytest.approx(10 * s.weights()[0, 0], rel=0.01)
    assert out[:, 0].std() == pytest.approx(expected_sd, rel=0.05)


def test_adc_quantises_every_read():
    w0 = w_init(10, 3)
    s = store({"card": "sno_synapse", "adc_bits": 4, "adc_full_scale": 2.0}, w0)
    out = s.forward(np.ones(10))
    lsb = 2.0 / 15
    np.testing.assert_allclose(out / lsb, np.rint(out / lsb), atol=1e-9)
    assert np.all(np.abs(out - np.minimum(w0.sum(axis=0), 2.0)) <= lsb / 2 + 1e-12)


def test_nodal_read_after_a_change_equals_a_fresh_solve():
    w0 = w_init(12, 4)
    table = {
        "card": "sno_synapse",
        "read": "nodal",
        "r_wire_row": 2.5,
        "r_wire_col": 2.5,
        "r_driver": 1.0,
        "r_sense": 1.0,
        "refresh": "update",
    }
    s = store(table, w0)
    dw = np.zeros((12, 4))
    dw[:, 2] = 0.08
    s.update(dw, t_s=0.0)
    params = CrossbarParams(
        12, 5, r_wire_row_ohm=2.5, r_wire_col_ohm=2.5, r_driver_ohm=1.0, r_sense_ohm=1.0
    )
    spikes = np.zeros(12)
    spikes[[0, 3, 11]] = 1.0
    i = CrossbarSolver(params, s.conductances()).read(spikes)
    fresh = (i[:4] - i[4]) / s.scale_S
    np.testing.assert_allclose(s.forward(spikes), fresh, rtol=1e-12, atol=1e-15)
    assert not np.allclose(fresh, spikes @ s.weights(), rtol=1e-6)  # the wires matter


def test_nodal_read_with_zero_wires_is_the_ideal_read():
    w0 = w_init(12, 4)
    s = store({"card": "sno_synapse", "read": "nodal"}, w0)
    np.testing.assert_allclose(s.read_weights(), s.weights(), rtol=1e-12, atol=1e-15)


def test_replay_reproduces_the_conductances_exactly(tmp_path):
    card = tmp_path / "sno_noisy.toml"
    base = str(device_models_dir() / "sno_synapse.toml")
    card.write_text(open(base).read().replace("[variability]", "[variability]\ncycle_noise = 0.2"))
    w0 = w_init(10, 3)
    table = {"card": str(card), "scheme": "v_half"}
    a = store(table, w0, tmp=tmp_path, seed=7)
    rng = np.random.default_rng(0)
    t = 0.0
    for _ in range(5):
        a.update(rng.normal(0, 0.02, (10, 3)), t_s=t)
        a.decay(0.15, np.array([0.01, 0.2, 0.0]), w_base=0.1, t_s=t + 0.35)
        t += 0.5
    rec = a.take_records()
    b = store(table, w0, tmp=tmp_path, seed=7)
    b.replay(rec)
    assert np.array_equal(a.conductances(t + 1.0), b.conductances(t + 1.0))


@pytest.mark.parametrize(
    "table, field",
    [
        ({"card": "sno_synapse", "mapingg": "reference"}, "synapses.mapingg"),
        ({"card": "sno_gas"}, "synapses.card"),
        ({"card": "no_such_card"}, "synapses.card"),
        ({"card": "sno_synapse", "g_min_S": 2e-5}, "synapses.g_min_S"),
        ({"card": "sno_synapse", "g_min_S": 5e-6, "g_max_S": 4e-6}, "synapses.g_min_S"),
        ({"card": "sno_synapse", "read": "spice"}, "synapses.read"),
        ({"card": "sno_synapse", "r_wire_row": -1.0}, "synapses.r_wire_row"),
    ],
)
def test_bad_synapse_tables_name_the_field(table, field):
    with pytest.raises(ConfigError) as err:
        synapse_config(table, source="cfg.toml", base_dir=None)
    assert field in str(err.value)


@pytest.mark.parametrize(
    "card, dw", [("sno_synapse", 0.2), ("sno_synapse", -0.2), ("rram", 0.2), ("rram", -0.2)]
)
def test_open_loop_reaches_large_changes(card, dw):
    """The nominal response inverted over the whole train, not from the first pulse's step:
    a large change on a saturating (SNO) or state-dependent (RRAM) cell comes out as asked
    (to 3 %: the RRAM count integrates the step as a continuum, and its ~9 pulses of 100 ns
    are coarse; the first pulse's step would give 0.13-0.17 of a 0.2 change)."""
    w0 = np.full((500, 1), 0.4)
    s = store({"card": card, "max_pulses": 100000}, w0)
    s.update(np.full((500, 1), dw), t_s=0.0)
    assert (s.weights() - w0).mean() == pytest.approx(dw, rel=0.03)


def test_reads_see_every_cell_at_the_image_even_after_a_rest_leak():
    """After an ASP rest every weight cell is current, but the reference column is not: the
    next image brings it (and every other untouched cell) up to date."""
    w0 = np.full((8, 2), 0.4)
    s = store({"card": "sno_gated"}, w0)
    s.decay(0.15, np.array([1e-3, 1e-3]), w_base=0.1, t_s=1.0)
    s.begin_image(1.15, learn=True, image=1)
    g = s.conductances(1.15)
    truth = (g[:, :2] - g[:, 2:3]) / s.scale_S
    np.testing.assert_allclose(s.weights(), truth, atol=1e-12)


def test_a_nodal_refresh_comes_after_the_column_normalisation():
    w0 = w_init(12, 4)
    s = store({"card": "sno_synapse", "read": "nodal"}, w0)  # zero wires: reads equal weights
    s.begin_image(0.0, learn=True, image=0)
    s.normalise(1.5, t_s=0.0)
    ks = s.kernel_state()
    np.testing.assert_allclose(ks.w_read, s.weights(), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(s.weights().sum(axis=0), 1.5, rtol=2e-3)


def test_a_presentation_leak_is_a_change_a_nodal_read_follows():
    w0 = np.full((6, 3), 0.6)
    s = store(
        {"card": "spin_dw", "read": "nodal", "refresh": "update", "max_pulses": 1000},
        w0,
        w_base=0.1,
    )
    K.decay_cells(s.kernel_state(), np.array([2.0, 0.0, 2.0]), 0.0, 0.35, np.ones(6, bool), False)
    s.resume(0.35)
    np.testing.assert_allclose(s.read_weights(), s.weights(), rtol=1e-12, atol=1e-15)
    assert s.weights()[:, 0].mean() < 0.5


@pytest.mark.parametrize("corrections", [1, 3])
def test_verify_makes_the_first_train_and_then_at_most_its_corrections(corrections):
    w0 = np.full((5, 2), 0.3)
    s = store(
        {
            "card": "spin_dw",
            "programming": "verify",
            "verify_tol": 1e-6,
            "verify_iterations": corrections,
        },
        w0,
    )  # 16 levels: 1e-6 is out of reach
    s.update(np.full((5, 2), 0.02), t_s=0.0)
    rec = s.take_records()
    trains = rec.groupby(["row", "col"]).size()
    assert trains.max() <= 1 + corrections
    assert s.counters().verify_failed == 10


def test_inference_after_training_with_refresh_on_update_runs_every_image_whole():
    """Training on a nodal read refreshed after every update leaves the store's "updated"
    flag set; inference never stops on it (it once cut the first image it met to one time
    step, a different one per call when the images ran in parallel)."""
    from xbar.data import load_dataset
    from xbar.learning import ASPParams
    from xbar.snn import Network, NetworkParams

    data = load_dataset("digits")
    params = NetworkParams(n_exc=4)
    w_base = params.resolve(64, data.mean_fill).column_total / 64
    table = {"card": "spin_dw", "read": "nodal", "refresh": "update", "r_wire_row": 1.0}
    s = store(table, w_init(64, 4), w_base=w_base)
    net = Network(
        params,
        64,
        data.max_intensity,
        ASPParams(),
        rng=np.random.default_rng(0),
        store=s,
        mean_fill=data.mean_fill,
    )
    net.train(data.images[:2], rng=np.random.default_rng(1))
    images = data.images[:40]
    first, second = (net.respond(images, rng=np.random.default_rng(2)) for _ in range(2))
    assert np.array_equal(first, second)
    # the first image alone gives the counts it has in the batch
    assert np.array_equal(net.respond(images[:1], rng=np.random.default_rng(2))[0], first[0])

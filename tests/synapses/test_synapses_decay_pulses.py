"""A decay phase by leak pulses: one count per column, toward w = 0, each cell by its kinetics."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from xbar.synapses import DeviceSynapses, synapse_config
from xbar.synapses import cellstep as C
from xbar.synapses import decay as K
from xbar.synapses.records import PHASE_DECAY


def store(table: dict, w0: np.ndarray, *, w_base: float = 0.0, seed: int = 1):
    cfg = synapse_config(table, source="test.toml", base_dir=None)
    return DeviceSynapses(cfg, w0, w_max=1.0, w_base=w_base, rng=seed)


def test_weight_zero_is_the_relaxed_state():
    """An SNO weight is the conductance its dopant took away (w = 0 undoped, at g_max);
    an RRAM or spin weight sits above g_min."""
    w0 = np.zeros((4, 2))
    sno = store({"card": "sno_synapse"}, w0)
    np.testing.assert_allclose(sno.conductances(), sno.g_max_S, rtol=1e-12)
    assert sno.scale_S < 0
    sno_up = store({"card": "sno_synapse"}, np.full((4, 2), 0.5))
    assert np.all(sno_up.conductances()[:, :2] < sno.g_max_S)
    rram = store({"card": "rram"}, w0)
    np.testing.assert_allclose(rram.conductances(), rram.g_min_S, rtol=1e-12)
    assert rram.scale_S > 0


@pytest.mark.parametrize("card", ["sno_synapse", "rram", "spin_dw"])
def test_one_count_for_every_cell_of_a_column(card):
    rng = np.random.default_rng(4)
    w0 = rng.uniform(0.1, 0.5, (24, 3))
    s = store({"card": card, "record_pulses": True, "max_pulses": 10000}, w0)
    s.decay(1e-3, np.array([0.0, 0.3, 1.0]), w_base=0.0, t_s=0.0)
    rec = s.take_records()
    decay = rec[rec["phase"].astype(str) == "decay"]
    assert set(decay["col"]) == {1, 2}  # column 0 has lambda 0
    for _, group in decay.groupby("col"):
        assert group["count"].nunique() == 1  # the same train for every cell
        assert len(group) == 24
        assert set(group["polarity"]) == {1 if card == "sno_synapse" else -1}
    # the larger exponent, the longer train
    counts = decay.groupby("col")["count"].first()
    assert counts[2] > counts[1] > 0
    assert PHASE_DECAY >= 0


def test_a_fresh_uniform_sno_column_forgets_by_exp_minus_lambda():
    """Cells in the state the count assumes (the column's mean) shrink by exp(-lambda), to
    a pulse's resolution."""
    w0 = np.full((16, 4), 0.3)
    s = store({"card": "sno_synapse", "max_pulses": 100000}, w0)
    lam = np.array([0.1, 0.3, 0.7, 1.5])
    s.decay(1e-3, lam, w_base=0.0, t_s=0.0)
    keep = s.weights()[0] / 0.3
    np.testing.assert_allclose(keep, np.exp(-lam), rtol=0.01)
    assert np.all(s.weights() == s.weights()[0])  # every cell alike


def test_a_habituated_sno_cell_forgets_less():
    """Potentiated and depressed many times, a cell keeps dopant in its slow reservoir; the
    column's leak, counted at the mean state, removes less of its weight than of a fresh
    cell's (the film's habituation), and that is what the physics gives, not exp(-lambda)."""
    w0 = np.full((8, 2), 0.2)
    s = store({"card": "sno_synapse", "max_pulses": 100000}, w0)
    t = 1e-3
    habituated = np.zeros((8, 2))
    habituated[:4] = 1.0  # half the rows of each column cycle
    for _ in range(30):
        s.update(0.3 * habituated, t_s=t)
        s.update(-0.3 * habituated, t_s=t + 1e-3)
        t += 2e-3
    before = s.weights().copy()
    np.testing.assert_allclose(before, 0.2, atol=0.02)  # programmed back near where they were
    state = s.kernel_state().cells
    x_slow = state["x1"].reshape(3, 8)  # (cols, rows)
    assert x_slow[0, :4].mean() > 1.5 * x_slow[0, 4:].mean()  # the slow reservoir loaded
    s.decay(1e-3, np.array([0.7, 0.7]), w_base=0.0, t_s=t)
    keep = s.weights() / before
    assert keep[:4].mean() > keep[4:].mean() + 0.05
    # the column's mean leak is near what was asked, the cells around it
    assert keep.mean() == pytest.approx(math.exp(-0.7), abs=0.1)


@pytest.mark.parametrize("card", ["rram", "spin_dw"])
def test_leak_pulses_take_non_volatile_weights_toward_zero(card):
    w0 = np.full((200, 2), 0.6)
    s = store({"card": card, "max_pulses": 1000}, w0)
    s.decay(0.15, np.array([0.0, 0.7]), w_base=0.0, t_s=0.0)
    w = s.weights()
    np.testing.assert_array_equal(w[:, 0], store({"card": card}, w0).weights()[:, 0])
    asked = 0.6 * (1 - math.exp(-0.7))
    moved = 0.6 - w[:, 1].mean()
    assert 0.7 * asked < moved < 1.3 * asked


def test_small_exponents_add_up_through_the_carry():
    """A column owed a fraction of a pulse keeps it: 100 decays of lambda/100 leak about as
    much as one of lambda, though each alone is less than one pulse."""
    w0 = np.full((8, 1), 0.3)
    one = store({"card": "sno_synapse", "max_pulses": 100000}, w0)
    one.decay(1e-3, np.array([0.5]), w_base=0.0, t_s=0.0)
    many = store({"card": "sno_synapse", "max_pulses": 100000}, w0)
    for k in range(100):
        many.decay(1e-5, np.array([0.005]), w_base=0.0, t_s=k * 1e-5)
    assert many.counters().pulses_decay > 0
    np.testing.assert_allclose(many.weights(), one.weights(), rtol=0.05)


def test_a_bad_decay_names_the_field():
    from xbar.errors import ConfigError

    with pytest.raises(ConfigError) as e:
        synapse_config({"card": "sno_synapse", "decay": "gate"}, source="t.toml", base_dir=None)
    assert "synapses.decay" in str(e.value)


@pytest.mark.parametrize("controller", ["model", "oracle"])
def test_leak_pulses_only_ever_go_toward_the_relaxed_state(controller):
    """With a spread of the window, a column's mean may sit on either side of the nominal
    zero (the G- cells of a differential pair at w = 0): the leak still only depresses RRAM
    cells, never potentiates them, and a column at its zero takes no train."""
    w0 = np.random.default_rng(2).uniform(0.1, 0.5, (16, 3))
    table = {
        "card": "rram",
        "mapping": "differential",
        "d2d_sigma": 0.1,
        "controller": controller,
        "record_pulses": True,
        "max_pulses": 10000,
    }
    s = store(table, w0)
    before = s.weights().copy()
    s.decay(1e-3, np.full(3, 0.5), w_base=0.0, t_s=0.0)
    rec = s.take_records()
    decay = rec[rec["phase"].astype(str) == "decay"]
    assert len(decay) > 0 and set(decay["polarity"]) == {-1}
    assert s.counters().capped == 0
    assert np.all(s.weights().mean(axis=0) < before.mean(axis=0))


@numba.njit
def _cell_by_cell(D, lam, t_s):
    """The reference decay: every cell through ``pulse_cell`` (the general path)."""
    S = D.settings[0]
    rows = S.rows
    bx0 = np.empty(rows)
    bx1 = np.empty(rows)
    mask = np.zeros(rows, dtype=np.bool_)
    for j in range(S.n_out):
        if lam[j] <= 0.0:
            continue
        for side in range(2 if S.differential else 1):
            col = j + side * S.n_out
            memo = C.NO_CELL_MEMO
            for rt in range(S.n_row_tiles):
                n, pol = K.leak_pulse_count(D, col, rt, lam[j], t_s, mask, True, bx0, bx1)
                for r in range(rt * S.tile_rows, min(rows, (rt + 1) * S.tile_rows)):
                    memo = C.pulse_cell(
                        D, r, col, t_s, n, pol, S.amplitude_V, S.width_s, PHASE_DECAY, memo
                    )


@pytest.mark.parametrize(
    "extra",
    [
        {},
        {"mapping": "differential"},
        {"controller": "oracle"},
        {"read": "nodal", "tile_rows": 8},
    ],
)
def test_a_clean_sno_column_train_equals_pulsing_cell_by_cell(extra):
    """The noiseless one-record SNO card's column trains (factors once per train) give the
    numbers of the general path bit for bit: cells, beliefs, weights, counters."""
    rng = np.random.default_rng(7)
    w0 = rng.uniform(0.05, 0.6, (20, 3))
    table = {"card": "sno_synapse", "max_pulses": 100000, **extra}
    fast, slow = store(table, w0), store(table, w0)
    dw = 0.2 * (rng.uniform(size=w0.shape) > 0.5)
    for s in (fast, slow):  # cells anchored at different times, so the relax differs per cell
        s.update(dw, t_s=1e-3)
    lam = np.array([0.4, 0.0, 1.3])
    fast.decay(1e-3, lam, w_base=0.0, t_s=2e-3)
    _cell_by_cell(slow.kernel_state(), lam, 3e-3)
    a, b = fast.kernel_state(), slow.kernel_state()
    for field in ("x0", "x1", "g_S", "t_anchor_s", "pulses"):
        np.testing.assert_array_equal(a.cells[field], b.cells[field], err_msg=field)
        np.testing.assert_array_equal(a.belief[field], b.belief[field], err_msg=field)
    np.testing.assert_array_equal(a.w, b.w)
    np.testing.assert_array_equal(a.w_belief, b.w_belief)
    assert fast.counters().pulses_decay == slow.counters().pulses_decay > 0
    assert fast.counters().e_program_J == slow.counters().e_program_J

"""RRAM and spin cells: window, nonlinearity, asymmetry, abrupt set, I-V, retention and
stochasticity."""

from __future__ import annotations

import numpy as np
import pytest
from helpers_devices import shipped_text, write_card

from xbar.devices import CellArray, load_card


def _rram(tmp_path, **edits) -> CellArray:
    text = shipped_text("rram")
    for key, value in edits.items():
        lines = [ln for ln in text.splitlines() if ln.split("=")[0].strip() == key]
        assert lines, key
        text = text.replace(lines[0], f"{key} = {value}")
    return CellArray.create(load_card(write_card(tmp_path, "r.toml", text)), (1,), rng=0)


def test_rram_stays_in_window_and_is_non_volatile():
    cells = CellArray.create("rram", (3,), rng=0)
    cells.apply_pulses(500, +1)
    np.testing.assert_allclose(cells.conductance(), cells.g_max_S, rtol=1e-9)
    cells.apply_pulses(500, -1)
    np.testing.assert_allclose(cells.conductance(), cells.g_min_S, rtol=1e-6)
    cells.apply_pulses(20, +1)
    g = cells.conductance().copy()
    cells.relax(3600.0)  # an hour; retention tau is ~10 years
    np.testing.assert_allclose(cells.conductance(), g, rtol=1e-4)


def test_rram_potentiation_step_shrinks_with_state_by_the_card_law(tmp_path):
    cells = _rram(tmp_path)
    p = cells.card.rram
    g = [cells.conductance()[0]]
    for _ in range(30):
        cells.apply_pulses(1, +1)
        g.append(cells.conductance()[0])
    steps = np.diff(g)
    assert np.all(steps > 0) and np.all(np.diff(steps) < 0), "state-dependent (saturating)"
    x = (np.array(g[:-1]) - p.g_min_S) / (p.g_max_S - p.g_min_S)
    np.testing.assert_allclose(steps, p.dg_pot_S * np.exp(-p.nl_pot * x), rtol=1e-12)


def test_rram_zero_nonlinearity_is_linear(tmp_path):
    cells = _rram(tmp_path, nl_pot=0.0)
    g0 = cells.conductance()[0]
    cells.apply_pulses(5, +1)
    np.testing.assert_allclose(
        cells.conductance()[0] - g0, 5 * cells.card.rram.dg_pot_S, rtol=1e-12
    )


def test_rram_potentiation_and_depression_are_asymmetric():
    card = load_card("rram")
    p = card.rram
    mid = 0.5 * (p.g_min_S + p.g_max_S)
    up, down = (CellArray.create(card, (1,), rng=0) for _ in range(2))
    for cells in (up, down):
        cells.state["g"][:] = mid
    up.apply_pulses(1, +1)
    down.apply_pulses(1, -1)
    step_up, step_down = up.conductance()[0] - mid, mid - down.conductance()[0]
    assert step_up == pytest.approx(p.dg_pot_S * np.exp(-p.nl_pot * 0.5), rel=1e-12)
    assert step_down == pytest.approx(p.dg_dep_S * np.exp(-p.nl_dep * 0.5), rel=1e-12)
    assert not np.isclose(step_up, step_down, rtol=0.05)


def test_rram_abrupt_set(tmp_path):
    cells = _rram(tmp_path, abrupt_set="true", v_set_V=1.1)
    cells.apply_pulses(1, +1, amplitude_V=1.2)
    assert cells.conductance()[0] == pytest.approx(cells.g_max_S)
    cells.apply_pulses(1, -1)
    assert cells.conductance()[0] < cells.g_max_S, "reset stays gradual"
    below = _rram(tmp_path, abrupt_set="true", v_set_V=1.5)
    below.apply_pulses(1, +1, amplitude_V=1.2)
    assert below.conductance()[0] < 0.2 * below.g_max_S


def test_rram_retention_loss(tmp_path):
    cells = _rram(tmp_path, retention_tau_s=100.0)
    cells.apply_pulses(50, +1)
    g1 = cells.conductance()[0]
    cells.relax(100.0)
    g_min = cells.g_min_S
    assert cells.conductance()[0] - g_min == pytest.approx((g1 - g_min) * np.exp(-1.0))


def test_sinh_iv_is_ohmic_at_low_voltage_and_superlinear_above(tmp_path):
    text = shipped_text("rram").replace('iv = "ohmic"', 'iv = "sinh"')
    cells = CellArray.create(load_card(write_card(tmp_path, "nl.toml", text)), (1,), rng=0)
    g = cells.conductance()[0]
    v_nl = cells.card.read.v_nl_V
    assert cells.current(1e-4 * v_nl)[0] == pytest.approx(g * 1e-4 * v_nl, rel=1e-8)
    assert cells.current(2 * v_nl)[0] == pytest.approx(g * v_nl * np.sinh(2.0))
    assert cells.current(-2 * v_nl)[0] == pytest.approx(-g * v_nl * np.sinh(2.0))
    h = 1e-6
    numeric = (cells.current(v_nl + h)[0] - cells.current(v_nl - h)[0]) / (2 * h)
    assert cells.didv(v_nl)[0] == pytest.approx(numeric, rel=1e-6)


def test_ohmic_current():
    cells = CellArray.create("rram", (2, 2), rng=0)
    v = np.array([[0.1, 0.2], [-0.1, 0.0]])
    np.testing.assert_array_equal(cells.current(v), cells.conductance() * v)


def test_spin_conductance_takes_only_wall_positions():
    cells = CellArray.create("spin_dw", (2000,), rng=1)
    cells.apply_pulses(8, +1)
    p = cells.card.spin
    pos = (cells.conductance() - p.g_ap_S) / (p.g_p_S - p.g_ap_S) * (p.positions - 1)
    np.testing.assert_allclose(pos, np.round(pos), atol=1e-9)
    assert np.all((pos >= 0) & (pos <= p.positions - 1))


def test_spin_steps_are_binomial_with_the_switching_probability():
    from xbar.devices.spin import switching_probability

    cells = CellArray.create("spin_dw", (20000,), rng=2)
    n = 5
    cells.apply_pulses(n, +1)
    p = cells.card.spin
    steps = (cells.conductance() - p.g_ap_S) / (p.g_p_S - p.g_ap_S) * (p.positions - 1)
    prob = float(
        switching_probability(
            cells.params, p_amp := cells.card.pulse.amplitude_V, cells.card.pulse.width_s
        )
    )
    assert 0.1 < prob < 0.9 and p_amp > 0
    assert steps.mean() == pytest.approx(n * prob, rel=0.02)
    assert steps.var() == pytest.approx(n * prob * (1 - prob), rel=0.05)


def test_spin_wall_stops_at_the_ends_and_moves_back():
    cells = CellArray.create("spin_dw", (10,), rng=0)
    cells.apply_pulses(200, +1)
    np.testing.assert_allclose(cells.conductance(), cells.g_max_S)
    cells.apply_pulses(200, -1)
    np.testing.assert_allclose(cells.conductance(), cells.g_min_S)


def test_binary_mtj_has_two_states(tmp_path):
    text = (
        shipped_text("spin_dw")
        .replace('mode = "domain_wall"', 'mode = "binary"')
        .replace("positions = 16", "positions = 2")
    )
    cells = CellArray.create(load_card(write_card(tmp_path, "b.toml", text)), (5000,), rng=0)
    cells.apply_pulses(1, +1)
    g = cells.conductance()
    assert set(np.unique(g)) <= {cells.g_min_S, cells.g_max_S}
    frac = np.mean(g == cells.g_max_S)
    assert frac == pytest.approx(1 - np.exp(-1.0), abs=0.03)

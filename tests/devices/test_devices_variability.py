"""Variability: each card field changes what it should and nothing else; seeds reproduce."""

from __future__ import annotations

import numpy as np
import pytest
from helpers_devices import shipped_text, write_card

from xbar.devices import CellArray, load_card


def _card(tmp_path, base: str, variability: str):
    text = shipped_text(base).replace("[variability]", "[variability]\n" + variability, 1)
    return load_card(write_card(tmp_path, f"{base}_var.toml", text))


def _program(cells: CellArray) -> None:
    cells.apply_pulses(np.arange(cells.size).reshape(cells.shape) % 7, +1)
    cells.apply_pulses(2, -1)


SPREAD = 'levels = 0\n[variability.spread."rram.dg_pot_S"]\nsigma = 0.2\ndistribution = "lognormal"'


def test_same_card_and_seed_give_identical_numbers(tmp_path):
    card = _card(
        tmp_path, "rram", "cycle_noise = 0.1\nread_noise = 0.05\nstuck_on_fraction = 0.1\n" + SPREAD
    )
    a, b = (CellArray.create(card, (8, 8), rng=42) for _ in range(2))
    _program(a)
    _program(b)
    np.testing.assert_array_equal(a.conductance(), b.conductance())
    np.testing.assert_array_equal(a.read_conductance(), b.read_conductance())
    c = CellArray.create(card, (8, 8), rng=43)
    _program(c)
    assert not np.array_equal(a.conductance(), c.conductance())


@pytest.mark.parametrize("base", ["rram", "sno_gated", "spin_dw"])
def test_zero_spread_reproduces_the_nominal_device_exactly(tmp_path, base):
    path = {"rram": "rram.g_max_S", "sno_gated": "sno.gate.k0_fast_per_s", "spin_dw": "spin.v_c_V"}[
        base
    ]
    zero = _card(tmp_path, base, f'[variability.spread."{path}"]\nsigma = 0.0')
    nominal = CellArray.create(base, (6,), rng=5)
    spread0 = CellArray.create(zero, (6,), rng=5)
    for cells in (nominal, spread0):
        cells.apply_pulses([0, 1, 2, 3, 4, 5], +1)
    np.testing.assert_array_equal(nominal.conductance(), spread0.conductance())


def test_spread_varies_the_named_parameter_only(tmp_path):
    card = _card(tmp_path, "rram", SPREAD)
    cells = CellArray.create(card, (20000,), rng=0)
    dg = cells.params["rram.dg_pot_S"]
    assert np.std(np.log(dg)) == pytest.approx(0.2, rel=0.03)
    assert np.median(dg) == pytest.approx(card.rram.dg_pot_S, rel=0.02)
    assert np.ndim(cells.params["rram.dg_dep_S"]) == 0
    np.testing.assert_array_equal(cells.conductance(), cells.g_min_S)  # initial state unchanged
    cells.apply_pulses(1, +1)
    steps = cells.conductance() - cells.g_min_S
    np.testing.assert_allclose(steps, dg, rtol=1e-9)


def test_spread_is_truncated_to_the_parameter_range(tmp_path):
    card = _card(
        tmp_path, "sno_gas", '[variability.spread."sno.conditions.h2.k_fast_per_s"]\nsigma = 2.0'
    )
    k = CellArray.create(card, (5000,), rng=0).params["sno.conditions.h2.k_fast_per_s"]
    nominal = card.sno.conditions["h2"].k_fast_per_s
    assert np.all(k > 0), "negative draws are redrawn, not kept"
    assert np.min(k) > 1e-4 * nominal, "and not clipped onto the bound"


def test_spread_of_an_infinite_parameter_is_refused(tmp_path):
    text = shipped_text("rram").replace("retention_tau_s = 3.15e8", "retention_tau_s = inf")
    text = text.replace("[variability]", '[variability.spread."rram.retention_tau_s"]\nsigma = 0.1')
    with pytest.raises(ValueError, match="retention_tau_s cannot spread .* inf"):
        load_card(write_card(tmp_path, "inf.toml", text))


def test_spread_that_empties_the_window_is_refused(tmp_path):
    card = _card(tmp_path, "sno_gas", '[variability.spread."sno.amp_fast"]\nsigma = 3.0')
    with pytest.raises(ValueError, match="spread is too large.*reduce the sigma"):
        CellArray.create(card, (5000,), rng=0)


def test_uniform_and_normal_spread_have_the_stated_sigma(tmp_path):
    for dist in ("normal", "uniform"):
        card = _card(
            tmp_path,
            "spin_dw",
            f'[variability.spread."spin.g_p_S"]\nsigma = 0.05\ndistribution = "{dist}"',
        )
        g_p = CellArray.create(card, (40000,), rng=1).params["spin.g_p_S"]
        assert np.std(g_p) / card.spin.g_p_S == pytest.approx(0.05, rel=0.03)


def test_cycle_noise_changes_pulse_updates_only(tmp_path):
    card = _card(tmp_path, "rram", "cycle_noise = 0.3")
    noisy = CellArray.create(card, (4000,), rng=0)
    clean = CellArray.create("rram", (4000,), rng=0)
    np.testing.assert_array_equal(noisy.conductance(), clean.conductance())
    for cells in (noisy, clean):
        cells.apply_pulses(1, +1)
    step_noisy = noisy.conductance() - noisy.g_min_S
    step_clean = clean.conductance() - clean.g_min_S
    assert np.std(step_clean) <= 1e-12 * np.mean(step_clean)
    assert np.std(step_noisy) / np.mean(step_clean) == pytest.approx(0.3, rel=0.06)
    noisy.relax(1.0)
    np.testing.assert_array_equal(noisy.read_conductance(), noisy.conductance())


def test_read_noise_changes_reads_not_state(tmp_path):
    card = _card(tmp_path, "rram", "read_noise = 0.02")
    cells = CellArray.create(card, (10000,), rng=0)
    cells.apply_pulses(10, +1)
    g = cells.conductance().copy()
    r1, r2 = cells.read_conductance(), cells.read_conductance()
    assert not np.array_equal(r1, r2)
    assert np.std(r1 / g - 1) == pytest.approx(0.02, rel=0.05)
    np.testing.assert_array_equal(cells.conductance(), g)
    assert np.std(cells.current(0.1) / (g * 0.1) - 1) == pytest.approx(0.02, rel=0.05)


def test_finite_levels_make_the_rram_state_discrete(tmp_path):
    card = _card(tmp_path, "rram", "levels = 8")
    grid = np.linspace(card.rram.g_min_S, card.rram.g_max_S, 8)
    cells = CellArray.create(card, (3,), rng=0)
    assert card.rram.dg_pot_S < (grid[1] - grid[0]) / 2
    cells.apply_pulses(20, +1)
    np.testing.assert_array_equal(cells.conductance(), grid[0]), "sub-level steps are lost"
    cells.apply_pulses([1, 2, 3], +1, amplitude_V=1.6)
    g = cells.conductance()
    assert np.min(np.abs(g[:, None] - grid[None, :]), axis=1).max() < 1e-18
    assert len(np.unique(g)) == 3 and np.all(g > grid[0])


def test_finite_levels_round_what_an_analog_cell_presents(tmp_path):
    card = _card(tmp_path, "sno_gated", "levels = 5")
    cells = CellArray.create(card, (40,), rng=0)
    cells.apply_pulses(np.arange(40), -1)
    g = cells.conductance()
    grid = np.linspace(cells.g_min_S, cells.g_max_S, 5)
    assert set(np.round(g / grid[-1], 12)) <= set(np.round(grid / grid[-1], 12))
    analog = CellArray.create("sno_gated", (40,), rng=0)
    analog.apply_pulses(np.arange(40), -1)
    assert np.max(np.abs(analog.conductance() - g)) <= (grid[1] - grid[0]) / 2 * (1 + 1e-9)


def test_stuck_cells_do_not_move_and_others_do(tmp_path):
    card = _card(tmp_path, "rram", "stuck_on_fraction = 0.1\nstuck_off_fraction = 0.2")
    cells = CellArray.create(card, (20000,), rng=0)
    on, off = cells.stuck_on, cells.stuck_off
    assert on.mean() == pytest.approx(0.1, abs=0.01) and off.mean() == pytest.approx(0.2, abs=0.01)
    assert not np.any(on & off)
    cells.apply_pulses(10, +1)
    g = cells.conductance()
    assert np.all(g[on] == cells.g_max_S) and np.all(g[off] == cells.g_min_S)
    free = ~(on | off)
    ref = CellArray.create("rram", (1,), rng=0)
    ref.apply_pulses(10, +1)
    np.testing.assert_allclose(g[free], ref.conductance()[0])


def test_drift_decays_the_presented_conductance_since_the_last_pulse(tmp_path):
    card = _card(tmp_path, "rram", "drift_nu = 0.05\ndrift_t0_s = 1.0")
    cells = CellArray.create(card, (2,), rng=0)
    cells.apply_pulses(20, +1)
    g0 = cells.conductance().copy()
    cells.relax(99.0)
    np.testing.assert_allclose(cells.conductance(), g0 * 100.0**-0.05, rtol=1e-6)
    cells.apply_pulses([1, 0], +1)
    g = cells.conductance()
    assert g[0] > g0[0] and g[1] == pytest.approx(g0[1] * 100.0**-0.05, rel=1e-6)


def test_bad_pulse_arguments_are_clear_errors():
    cells = CellArray.create("rram", (2, 3), rng=0)
    with pytest.raises(ValueError, match="count must be non-negative integers"):
        cells.apply_pulses(-1, +1)
    with pytest.raises(ValueError, match="count must be non-negative integers"):
        cells.apply_pulses(1.5, +1)
    with pytest.raises(ValueError, match="polarity must be"):
        cells.apply_pulses(1, 2)
    with pytest.raises(ValueError, match=r"shape \(4,\).*\(2, 3\)"):
        cells.apply_pulses(np.ones(4), +1)
    with pytest.raises(ValueError, match="amplitude_V must be finite and > 0"):
        cells.apply_pulses(1, 1, amplitude_V=-1.0)
    with pytest.raises(ValueError, match="condition 'h2' is not defined"):
        cells.relax(1.0, "h2")
    with pytest.raises(ValueError, match="dt_s must be a finite duration"):
        cells.relax(-1.0)


SPIN_NOISY = "cycle_noise = 0.2"


def test_stuck_faults_leave_the_other_cells_trajectories_unchanged(tmp_path):
    clean = CellArray.create(_card(tmp_path, "spin_dw", SPIN_NOISY), (3000,), rng=7)
    faulty = CellArray.create(
        _card(tmp_path, "spin_dw", SPIN_NOISY + "\nstuck_on_fraction = 0.05"), (3000,), rng=7
    )
    for cells in (clean, faulty):
        cells.apply_pulses(6, +1)
        cells.apply_pulses(2, -1)
    free = ~faulty.stuck_on
    assert 0 < (~free).sum() < 300
    np.testing.assert_array_equal(faulty.conductance()[free], clean.conductance()[free])


def test_an_extra_read_does_not_change_later_pulses(tmp_path):
    card = _card(tmp_path, "spin_dw", SPIN_NOISY + "\nread_noise = 0.01")
    a, b = (CellArray.create(card, (2000,), rng=3) for _ in range(2))
    a.read_conductance()
    for cells in (a, b):
        cells.apply_pulses(5, +1)
    np.testing.assert_array_equal(a.conductance(), b.conductance())


def test_a_spread_on_one_parameter_does_not_change_another(tmp_path):
    one = _card(tmp_path, "rram", '[variability.spread."rram.g_max_S"]\nsigma = 0.05')
    two = _card(
        tmp_path,
        "rram",
        '[variability.spread."rram.g_max_S"]\nsigma = 0.05\n'
        '[variability.spread."rram.dg_pot_S"]\nsigma = 0.1',
    )
    g1 = CellArray.create(one, (100,), rng=1).params["rram.g_max_S"]
    g2 = CellArray.create(two, (100,), rng=1).params["rram.g_max_S"]
    np.testing.assert_array_equal(g1, g2)


def test_cycle_noise_does_not_touch_the_abrupt_set(tmp_path):
    text = (
        shipped_text("rram")
        .replace("abrupt_set = false", "abrupt_set = true")
        .replace("[variability]", "[variability]\ncycle_noise = 0.2")
    )
    cells = CellArray.create(load_card(write_card(tmp_path, "set.toml", text)), (500,), rng=0)
    cells.apply_pulses(1, +1, amplitude_V=1.6)
    np.testing.assert_array_equal(cells.conductance(), cells.g_max_S)


def test_drift_stays_in_the_window(tmp_path):
    cells = CellArray.create(_card(tmp_path, "rram", "drift_nu = 0.1"), (2,), rng=0)
    cells.relax(1e6)
    assert np.all(cells.conductance() >= cells.g_min_S)

"""Tiles: a weight matrix split over several crossbars, each with its own wires, reference
column, read and calibration; column normalisation as a digital gain."""

from __future__ import annotations

import numpy as np
import pytest

from xbar.array import CrossbarSolver
from xbar.cli import main
from xbar.errors import ConfigError
from xbar.synapses import DeviceSynapses, synapse_config
from xbar.synapses.tiles import TileGrid

WIRES = {"r_wire_row": 2.5, "r_wire_col": 2.5, "r_driver": 1.0, "r_sense": 1.0}


def store(table: dict, w0: np.ndarray, *, seed: int = 3) -> DeviceSynapses:
    cfg = synapse_config(table, source="test.toml", base_dir=None)
    return DeviceSynapses(cfg, w0, w_max=1.0, w_base=0.0, rng=seed)


def w_init(rows=20, cols=7, seed=0):
    return (np.random.default_rng(seed).random((rows, cols)) + 0.01) * 0.3


def exercise(s: DeviceSynapses, seed: int = 5, *, decay: bool = True) -> np.ndarray:
    """Updates, a decay (a leak train per column and tile), a normalisation and reads;
    returns the reads."""
    rng = np.random.default_rng(seed)
    n_in, n = s.n_inputs, s.n_outputs
    out = []
    t = 0.0
    for _ in range(4):
        s.begin_image(t, learn=True, image=int(t * 2))
        s.update(rng.normal(0, 0.03, (n_in, n)), t_s=t)
        lam = rng.uniform(0, 0.3, n)
        if decay:
            s.decay(0.1, lam, w_base=0.0, t_s=t + 0.2)
        s.normalise(0.12 * n_in, t_s=t + 0.3)
        spikes = (rng.random((3, n_in)) < 0.3).astype(float)
        out.append(s.forward(spikes))
        t += 0.5
    return np.concatenate(out)


# -- the grid --------------------------------------------------------------------------------
@pytest.mark.parametrize("differential", [False, True])
def test_grid_maps_cells_to_tiles_and_back(differential):
    g = TileGrid.create(10, 7, differential=differential, tile_rows=4, tile_cols=3)
    assert (g.n_row_tiles, g.n_col_tiles, g.n_tiles) == (3, 3, 9)
    assert g.n_cols == (14 if differential else 10)
    rows, cols = np.meshgrid(np.arange(10), np.arange(g.n_cols), indexing="ij")
    tile, lr, lc = g.to_local(rows.ravel(), cols.ravel())
    assert g.local_in_range(tile, lr, lc).all()
    back = g.to_global(tile, lr, lc)
    assert np.array_equal(back[0], rows.ravel()) and np.array_equal(back[1], cols.ravel())
    for k in range(g.n_tiles):  # every tile's own columns, in its order
        sel = tile == k
        assert sorted(set(zip(lr[sel], lc[sel], strict=True))) == [
            (r, c) for r in range(g.shape_of(k)[0]) for c in range(g.shape_of(k)[1])
        ]
        assert np.array_equal(np.unique(cols.ravel()[sel]), np.sort(g.cols_of(k)))
    assert not g.local_in_range([9], [0], [0]).any()
    assert not g.local_in_range([8], [2], [0]).any()  # the last row tile has 2 rows


def test_tiles_larger_than_the_matrix_are_one_tile():
    g = TileGrid.create(10, 7, differential=False, tile_rows=64, tile_cols=100)
    assert g.n_tiles == 1 and (g.tile_rows, g.tile_cols) == (10, 7)
    assert g == TileGrid.create(10, 7, differential=False)


# -- a one-tile store is the untiled store -------------------------------------------------
@pytest.mark.parametrize(
    "extra",
    [
        {},
        {"read": "nodal", **WIRES},
        {"scheme": "v_half", "mapping": "differential"},
        {"read": "nodal", **WIRES, "adc_bits": 6, "adc_full_scale": 2.0},
    ],
)
def test_a_one_tile_store_equals_the_untiled_store_bit_for_bit(extra):
    w0 = w_init()
    base = {"card": "sno_synapse", **extra}
    a = store(base, w0)
    b = store({**base, "tile_rows": 20, "tile_cols": 50}, w0)
    ra, rb = exercise(a), exercise(b)
    assert np.array_equal(ra, rb)
    assert np.array_equal(a.conductances(), b.conductances())
    assert a.counters() == b.counters()
    pa, pb = a.take_records(), b.take_records()
    assert (pb["tile"] == 0).all()
    assert pa.equals(pb)


# -- a tiled ideal read is the untiled one --------------------------------------------------
@pytest.mark.parametrize("mapping", ["reference", "differential"])
def test_a_tiled_ideal_read_equals_the_untiled_ideal_read(mapping):
    w0 = w_init()
    a = store({"card": "sno_synapse", "mapping": mapping}, w0)
    b = store({"card": "sno_synapse", "mapping": mapping, "tile_rows": 6, "tile_cols": 3}, w0)
    assert b.tiles.n_tiles == 12
    reads_b, reads_a = exercise(b, decay=False), exercise(a, decay=False)
    np.testing.assert_allclose(reads_b, reads_a, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.weights(), a.weights(), rtol=1e-12, atol=1e-12)


# -- each tile reads through its own wires ----------------------------------------------------
def test_each_tiles_nodal_read_after_a_change_equals_a_fresh_solve():
    w0 = w_init(20, 7)
    s = store(
        {
            "card": "sno_synapse",
            "read": "nodal",
            "refresh": "update",
            **WIRES,
            "tile_rows": 8,
            "tile_cols": 3,
        },
        w0,
    )
    dw = np.zeros((20, 7))
    dw[:, 4] = 0.08
    dw[3, :] = -0.05
    s.update(dw, t_s=0.0)
    g = s.conductances()
    grid = s.tiles
    w_read = s.read_weights()
    for k in range(grid.n_tiles):
        rows, cols, wcols = grid.rows_of(k), grid.cols_of(k), grid.weight_cols_of(k)
        params = s.config.crossbar(*grid.shape_of(k))
        T = CrossbarSolver(params, g[rows][:, cols]).transfer_matrix()
        fresh = (T[:, : wcols.size] - T[:, [wcols.size]]) / s.scale_S
        np.testing.assert_allclose(w_read[rows][:, wcols], fresh, rtol=1e-12, atol=1e-15)
    # smaller tiles lose less to the wires than one array of the same cells
    one = store({"card": "sno_synapse", "read": "nodal", **WIRES}, w0)
    err_tiled = np.abs(
        store({"card": "sno_synapse", "read": "nodal", **WIRES, "tile_rows": 5}, w0)
        .read_weights()
        .sum(0)
        - w0.sum(0)
    )
    err_one = np.abs(one.read_weights().sum(0) - w0.sum(0))
    assert np.all(err_tiled < err_one)


@pytest.mark.ngspice
def test_a_tiles_netlist_in_ngspice_matches_its_nodal_read():
    from xbar.spice import available, solve_ngspice

    if not available():
        pytest.skip("ngspice is not available")
    w0 = w_init(20, 7)
    s = store({"card": "sno_synapse", "read": "nodal", **WIRES, "tile_rows": 8, "tile_cols": 3}, w0)
    grid = s.tiles
    k = 4  # row tile 1, column tile 1
    rows, cols, wcols = grid.rows_of(k), grid.cols_of(k), grid.weight_cols_of(k)
    spikes = np.zeros(20)
    spikes[[8, 10, 15]] = 1.0
    v = spikes[rows] * 1.0
    res = solve_ngspice(s.config.crossbar(*grid.shape_of(k)), s.conductances()[rows][:, cols], v)
    i = res.currents_A[0]
    spice = (i[: wcols.size] - i[wcols.size]) / s.scale_S
    np.testing.assert_allclose(s.forward(spikes)[wcols], spice, rtol=1e-9, atol=1e-18)


# -- the periphery: calibration and a normalisation by gain ---------------------------------
def test_calibration_corrects_a_tiles_column_sums():
    w0 = w_init(64, 4)
    heavy = {"card": "sno_synapse", "read": "nodal", "r_wire_row": 40.0, "r_wire_col": 40.0}
    raw = store(heavy, w0)
    cal = store({**heavy, "calibrate": "once"}, w0)
    assert cal.calibration_count == 1
    err_raw = np.abs(raw.read_weights().sum(0) / w0.sum(0) - 1)
    err_cal = np.abs(cal.read_weights().sum(0) / w0.sum(0) - 1)
    assert err_raw.min() > 0.02  # the wires cost percents ...
    assert err_cal.max() < 0.25 * err_raw.min()  # ... which the calibration mostly recovers
    # the same through noise and an ADC: the digital correction follows the conversion
    adc = store({**heavy, "calibrate": "once", "adc_bits": 12, "adc_full_scale": 40.0}, w0)
    ones = np.ones(64)
    assert abs(adc.forward(ones) - cal.forward(ones)).max() < 40.0 / 4095


def test_calibrate_every_recalibrates_with_the_images():
    w0 = w_init(16, 3)
    s = store(
        {
            "card": "sno_synapse",
            "read": "nodal",
            **WIRES,
            "calibrate": "every",
            "calibrate_images": 2,
        },
        w0,
    )
    for image in range(6):
        s.begin_image(0.1 * image, learn=True, image=image)
        s.kernel_state()
    assert s.calibration_count == 1 + 3
    ideal = store({"card": "sno_synapse", "calibrate": "every"}, w0)  # nothing to calibrate
    ideal.begin_image(0.0, learn=True, image=0)
    assert ideal.calibration_count == 0


def test_normalise_by_gain_programs_nothing_and_scales_the_reads():
    w0 = w_init(16, 3)
    prog = store({"card": "sno_synapse"}, w0)
    gain = store({"card": "sno_synapse", "normalise": "gain"}, w0)
    total = 0.1 * 16
    prog.normalise(total)
    gain.normalise(total)
    assert gain.counters().pulses_program == 0 and prog.counters().pulses_program > 0
    np.testing.assert_allclose(gain.believed_weights().sum(0), total, rtol=1e-12)
    np.testing.assert_allclose(gain.column_gains(), total / w0.sum(0), rtol=1e-12)
    ones = np.ones(16)
    np.testing.assert_allclose(gain.forward(ones), total, rtol=1e-12)
    # an update asks for effective weights: the cells move by dw / gain
    g0 = gain.conductances()
    dw = np.zeros((16, 3))
    dw[2, 1] = 0.05
    gain.update(dw)
    dg = gain.conductances() - g0
    np.testing.assert_allclose(
        gain.weights()[2, 1], w0[2, 1] * total / w0[:, 1].sum() + 0.05, rtol=0.05
    )
    assert np.count_nonzero(dg) == 1


# -- records and replay ----------------------------------------------------------------------
def test_tiled_records_name_their_tile_and_replay_exactly():
    w0 = w_init()
    table = {"card": "sno_synapse", "scheme": "v_half", "tile_rows": 8, "tile_cols": 3}
    a = store(table, w0)
    exercise(a)
    rec = a.take_records()
    assert set(rec["tile"]) == set(range(a.tiles.n_tiles))
    ok = a.tiles.local_in_range(rec["tile"], rec["row"], rec["col"])
    assert ok.all()
    b = store(table, w0)
    b.replay(rec)
    assert np.array_equal(a.conductances(5.0), b.conductances(5.0))
    bad = rec.copy()
    bad.loc[bad.index[0], "tile"] = 99
    with pytest.raises(Exception, match="tile"):
        store(table, w0).replay(bad)


def test_write_disturb_stays_within_a_tile():
    w0 = w_init(16, 4)
    s = store({"card": "sno_synapse", "scheme": "v_half", "tile_rows": 8, "tile_cols": 2}, w0)
    dw = np.zeros((16, 4))
    dw[:8, 0] = 0.05  # column 0 in row tile 0 only
    s.update(dw)
    pulses = s.pulse_counts()
    grid = s.tiles
    touched = {k for k in range(grid.n_tiles) if pulses[grid.rows_of(k)][:, grid.cols_of(k)].any()}
    assert touched == {0}
    assert pulses[:8, grid.cols_of(0)].all()  # every cell of the programmed tile is disturbed


# -- bad settings ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "table, field",
    [
        ({"tile_rows": -4}, "synapses.tile_rows"),
        ({"tile_rows": 1}, "synapses.tile_rows"),
        ({"tile_rows": 2.5}, "synapses.tile_rows"),
        ({"tile_cols": "ten"}, "synapses.tile_cols"),
        ({"tile_cols": -1}, "synapses.tile_cols"),
        ({"calibrate": "always"}, "synapses.calibrate"),
        ({"normalise": "cells"}, "synapses.normalise"),
        ({"calibrate_images": 0}, "synapses.calibrate_images"),
    ],
)
def test_bad_tile_settings_name_the_field(table, field):
    with pytest.raises(ConfigError) as err:
        synapse_config({"card": "sno_synapse", **table}, source="cfg.toml", base_dir=None)
    assert field in str(err.value)


def test_bad_tile_settings_exit_2_from_the_command_line(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        '[experiment]\nrules = ["stdp"]\nseeds = [0]\n[[tasks]]\nclasses = [0]\ncount = 2\n'
        '[synapses]\ncard = "sno_synapse"\ntile_rows = 1\n'
    )
    assert main(["config", "check", str(cfg)]) == 2
    assert "synapses.tile_rows" in capsys.readouterr().err

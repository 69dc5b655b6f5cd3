"""Array configs split over tiles: ``[array] tile_rows``/``tile_cols`` for ``xbar array solve``,
``xbar array irdrop`` and ``xbar netlist --tile K``."""

from __future__ import annotations

import csv
import os

import numpy as np
import pytest

from xbar.array import CrossbarParams, CrossbarSolver
from xbar.cli import main
from xbar.spice import available

TILED = """\
[array]
rows = 7
cols = 5
tile_rows = 3
tile_cols = 2
r_wire_row = 2.5
r_wire_col = 2.5
r_driver = 1.0
r_sense = 1.0
[cells]
conductance_file = "g.csv"
[read]
voltages_file = "v.csv"
"""


@pytest.fixture()
def tiled(tmp_path):
    rng = np.random.default_rng(3)
    g = rng.uniform(1e-6, 1e-3, (7, 5))
    v = rng.uniform(0, 0.2, (2, 7))
    np.savetxt(tmp_path / "g.csv", g, delimiter=",", fmt="%.17g")
    np.savetxt(tmp_path / "v.csv", v, delimiter=",", fmt="%.17g")
    path = tmp_path / "array.toml"
    path.write_text(TILED)
    return path, g, v


def _blocks():
    """The tiles of a 7 x 5 array in 3-row, 2-column tiles, row by row."""
    return [
        (slice(r, min(7, r + 3)), slice(c, min(5, c + 2))) for r in (0, 3, 6) for c in (0, 2, 4)
    ]


def _expected(g, v):
    """Each column's output: the sum over its tiles of each tile's own nodal read."""
    out = np.zeros((v.shape[0], 5))
    for rows, cols in _blocks():
        sub = g[rows, cols]
        p = CrossbarParams(*sub.shape, "1R", 2.5, 2.5, 1.0, 1.0)
        out[:, cols] += CrossbarSolver(p, sub).read(v[:, rows])
    return out


def _currents(path):
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    out = np.zeros((1 + max(int(r["read"]) for r in rows), 1 + max(int(r["col"]) for r in rows)))
    for r in rows:
        out[int(r["read"]), int(r["col"])] = float(r["current_A"])
    return out


def test_tiled_solve_is_the_sum_of_each_tiles_own_read(tiled, tmp_path):
    path, g, v = tiled
    assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 0
    got = _currents(tmp_path / "o" / "currents.csv")
    np.testing.assert_allclose(got, _expected(g, v), rtol=1e-13)
    # less IR drop than one 7 x 5 array: every tile is closer to ideal
    whole = CrossbarSolver(CrossbarParams(7, 5, "1R", 2.5, 2.5, 1.0, 1.0), g).read(v)
    assert np.all(np.abs(got - v @ g) < np.abs(whole - v @ g))
    assert "tile_rows = 3" in (tmp_path / "o" / "config.toml").read_text()


def test_tiles_larger_than_the_array_are_one_array(tiled, tmp_path):
    path, g, v = tiled
    path.write_text(TILED.replace("tile_rows = 3", "tile_rows = 70").replace("tile_cols = 2", ""))
    assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 0
    whole = CrossbarSolver(CrossbarParams(7, 5, "1R", 2.5, 2.5, 1.0, 1.0), g).read(v)
    np.testing.assert_array_equal(_currents(tmp_path / "o" / "currents.csv"), whole)
    assert main(["netlist", str(path), "--out", str(tmp_path / "a.cir")]) == 0


def test_tiled_irdrop_sums_tiles(tiled, tmp_path):
    path, g, v = tiled
    out = tmp_path / "ir"
    assert main(["array", "irdrop", str(path), "--out", str(out), "--read", "1"]) == 0
    with open(out / "irdrop.csv") as fh:
        actual = np.array([float(r["actual_A"]) for r in csv.DictReader(fh)])
    np.testing.assert_allclose(actual, _expected(g, v)[1], rtol=1e-13)


def test_netlist_tile_k_is_that_tiles_array(tiled, tmp_path, capsys):
    path, g, v = tiled
    out = tmp_path / "t4.cir"
    assert main(["netlist", str(path), "--out", str(out), "--read", "1", "--tile", "4"]) == 0
    assert "tile 4: rows 3..5, columns 2..3" in capsys.readouterr().out
    text = out.read_text()
    # tile 4 = rows 3..5, columns 2..3: two bit lines, three word lines driven by read 1
    assert "vsense_1 " in text and "vsense_2 " not in text
    assert f"vin_2 drv_2 0 dc {float(v[1, 5])!r}" in text and "vin_3 " not in text
    if not available():
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail("XBAR_REQUIRE_NGSPICE=1 but ngspice is not available")
        pytest.skip("ngspice is not available")
    from xbar.spice import solve_ngspice

    p = CrossbarParams(3, 2, "1R", 2.5, 2.5, 1.0, 1.0)
    sub = g[3:6, 2:4]
    spice = solve_ngspice(p, sub, v[1:2, 3:6]).currents_A
    nodal = CrossbarSolver(p, sub).read(v[1:2, 3:6])
    assert np.max(np.abs(spice - nodal) / np.abs(nodal)) <= 1e-9


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        ([], "xbar: error: array.toml: --tile the array is split over 9 tiles: give --tile K"),
        (["--tile", "9"], "--tile 9 does not exist: this array has 9 tile(s), 0 .. 8"),
        (["--tile", "-1"], "--tile -1 does not exist"),
    ],
)
def test_netlist_tile_errors_exit_2(tiled, tmp_path, capsys, argv, message):
    path, _, _ = tiled
    assert main(["netlist", str(path), "--out", str(tmp_path / "x.cir"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err
    assert not (tmp_path / "x.cir").exists()


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ("tile_rows = 1", "array.tile_rows a tile needs at least 2 rows"),
        ("tile_rows = -3", "array.tile_rows must be an integer >= 0"),
        ("tile_rows = 2.5", "array.tile_rows must be an integer"),
        ('tile_cols = "two"', "array.tile_cols must be an integer"),
    ],
)
def test_bad_tile_settings_exit_2_naming_the_field(tiled, tmp_path, capsys, edit, message):
    path, _, _ = tiled
    key = edit.split(" = ")[0]
    text = TILED.replace(f"{key} = 3" if key == "tile_rows" else f"{key} = 2", edit)
    path.write_text(text)
    assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and message in err


def test_an_array_sweep_point_reads_its_tiles(tiled):
    """A sweep of kind array reads a tiled config as xbar array solve does."""
    from xbar.sweeps.jobs import _array_rows
    from xbar.tomlread import read_toml

    path, g, v = tiled
    doc = read_toml(path)
    row = _array_rows(doc, path.parent)[0]
    assert row["mean_current_A"] == pytest.approx(float(np.mean(_expected(g, v))), rel=1e-12)
    doc["array"]["tile_rows"] = 0
    doc["array"]["tile_cols"] = 0
    whole = CrossbarSolver(CrossbarParams(7, 5, "1R", 2.5, 2.5, 1.0, 1.0), g).read(v)
    row = _array_rows(doc, path.parent)[0]
    assert row["mean_current_A"] == pytest.approx(float(np.mean(whole)), rel=1e-12)


def test_tiled_solve_through_ngspice_matches_the_nodal_tiles(tiled, tmp_path):
    if not available():
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail("XBAR_REQUIRE_NGSPICE=1 but ngspice is not available")
        pytest.skip("ngspice is not available")
    path, g, v = tiled
    out = tmp_path / "o"
    assert main(["array", "solve", str(path), "--backend", "ngspice", "--out", str(out)]) == 0
    got = _currents(out / "currents.csv")
    expected = _expected(g, v)
    assert np.max(np.abs(got - expected) / np.abs(expected)) <= 1e-9

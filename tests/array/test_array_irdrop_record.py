"""``xbar array irdrop`` maps V_in - V_cell; array commands leave config.toml + run.json."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from xbar.array.irdrop import ir_drop_V
from xbar.cli import main
from xbar.records import config_hash


def _config(
    folder: Path, g: np.ndarray, v: np.ndarray, *, r_wire: float, r_driver: float, r_sense: float
) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    np.savetxt(folder / "g.csv", np.atleast_2d(g), delimiter=",", fmt="%.17g")
    np.savetxt(folder / "v.csv", np.atleast_2d(v), delimiter=",", fmt="%.17g")
    path = folder / "array.toml"
    rows, cols = np.atleast_2d(g).shape
    path.write_text(f"""\
[array]
rows = {rows}
cols = {cols}
topology = "1R"
r_wire_row = {r_wire!r}
r_wire_col = {r_wire!r}
r_driver = {r_driver!r}
r_sense = {r_sense!r}
[cells]
conductance_file = "g.csv"
[read]
voltages_file = "v.csv"
""")
    return path


def _drops(out: Path) -> dict[str, np.ndarray]:
    with open(out / "ir_drop.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["row", "col", "v_in_V", "v_cell_V", "drop_V"]
    shape = (max(int(r["row"]) for r in rows) + 1, max(int(r["col"]) for r in rows) + 1)
    table = {k: np.empty(shape) for k in ("v_in_V", "v_cell_V", "drop_V")}
    for r in rows:
        for k in table:
            table[k][int(r["row"]), int(r["col"])] = float(r[k])
    return table


def test_zero_wire_driver_and_sense_resistance_gives_zero_drop(tmp_path):
    rng = np.random.default_rng(1)
    g = rng.uniform(1e-6, 1e-4, (4, 3))
    v = rng.uniform(0.05, 0.3, (1, 4))
    path = _config(tmp_path / "c", g, v, r_wire=0.0, r_driver=0.0, r_sense=0.0)
    assert main(["array", "irdrop", str(path), "--out", str(tmp_path / "o")]) == 0
    t = _drops(tmp_path / "o")
    np.testing.assert_allclose(t["v_in_V"], np.repeat(v.T, 3, axis=1), rtol=1e-15)
    np.testing.assert_allclose(t["drop_V"], 0.0, atol=1e-12)


def test_one_cell_drop_is_the_divider_formula(tmp_path):
    """1x1: driver, cell and sense in series, V_cell = V R/(R + r_d + r_s)."""
    g_S, v_V, r_d, r_s = 1e-2, 0.2, 5.0, 7.0
    path = _config(
        tmp_path / "c", np.array([[g_S]]), np.array([[v_V]]), r_wire=2.0, r_driver=r_d, r_sense=r_s
    )
    assert main(["array", "irdrop", str(path), "--out", str(tmp_path / "o")]) == 0
    t = _drops(tmp_path / "o")
    r_cell = 1 / g_S
    assert t["v_cell_V"][0, 0] == pytest.approx(v_V * r_cell / (r_cell + r_d + r_s), rel=1e-12)
    assert t["drop_V"][0, 0] == pytest.approx(v_V * (r_d + r_s) / (r_cell + r_d + r_s), rel=1e-12)


def test_drop_grows_along_the_lines_not_with_the_input(tmp_path):
    """Equal inputs on every row: the drop (not the input pattern) grows away from the
    driver along a word line and toward the far end of a bit line from the sense amp."""
    g = np.full((4, 4), 1e-3)
    path = _config(tmp_path / "c", g, np.full((1, 4), 0.1), r_wire=5.0, r_driver=0.0, r_sense=0.0)
    assert main(["array", "irdrop", str(path), "--out", str(tmp_path / "o")]) == 0
    drop = _drops(tmp_path / "o")["drop_V"]
    assert np.all(drop > 0)
    assert np.all(np.diff(drop, axis=1) > 0), "farther from the driver, more drop"
    assert (tmp_path / "o" / "ir_drop.png").read_bytes()[:4] == b"\x89PNG"
    assert not (tmp_path / "o" / "cell_voltage.png").exists()


def test_ir_drop_checks_shapes():
    with pytest.raises(ValueError, match=r"\(3,\) and \(2, 2\)"):
        ir_drop_V(np.zeros(3), np.zeros((2, 2)))


def test_array_record_is_the_resolved_config_and_runs_again(tmp_path, monkeypatch):
    rng = np.random.default_rng(2)
    path = _config(
        tmp_path / "c",
        rng.uniform(1e-6, 1e-4, (3, 2)),
        rng.uniform(0, 0.2, (2, 3)),
        r_wire=2.5,
        r_driver=1.0,
        r_sense=1.0,
    )
    monkeypatch.chdir(tmp_path)
    assert main(["array", "solve", str(path), "--out", "a"]) == 0
    info = json.loads((tmp_path / "a" / "run.json").read_text())
    assert info["command"].startswith("xbar array solve ")
    assert info["config"]["array"]["r_wire_row"] == 2.5
    assert info["config_hash"] == config_hash(info["config"])
    assert info["config_file"] == str(path.resolve()) and info["backend"] == "nodal"
    assert not (tmp_path / "a" / "config.resolved.toml").exists()
    # the record's config.toml is an array config that reproduces the result
    assert main(["array", "solve", str(tmp_path / "a" / "config.toml"), "--out", "b"]) == 0
    assert (tmp_path / "a" / "currents.csv").read_text() == (
        tmp_path / "b" / "currents.csv"
    ).read_text()
    again = json.loads((tmp_path / "b" / "run.json").read_text())
    assert again["config_hash"] == info["config_hash"]
    assert main(["array", "irdrop", str(path), "--out", "i", "--read", "1"]) == 0
    assert json.loads((tmp_path / "i" / "run.json").read_text())["read"] == 1

"""``xbar array solve``, ``xbar array irdrop``, ``xbar netlist``, bad configs, and the examples."""

from __future__ import annotations

import csv
import os
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from xbar.array import CrossbarParams, CrossbarSolver
from xbar.cli import main
from xbar.spice import available

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "arrays"

BASE = """\
[array]
rows = 3
cols = 2
topology = "1R"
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
def cfg(tmp_path):
    rng = np.random.default_rng(0)
    g = rng.uniform(1e-6, 1e-4, (3, 2))
    v = rng.uniform(0, 0.2, (2, 3))
    sub = tmp_path / "conf"
    sub.mkdir()
    np.savetxt(sub / "g.csv", g, delimiter=",", fmt="%.17g")
    np.save(sub / "v.npy", v)
    np.savetxt(sub / "v.csv", v, delimiter=",", fmt="%.17g")
    path = sub / "array.toml"
    path.write_text(BASE)
    return path, g, v


def _currents(path: Path) -> np.ndarray:
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["read", "col", "current_A"]
    n = max(int(r["read"]) for r in rows) + 1
    c = max(int(r["col"]) for r in rows) + 1
    out = np.empty((n, c))
    for r in rows:
        out[int(r["read"]), int(r["col"])] = float(r["current_A"])
    return out


def test_solve_nodal_and_ideal(cfg, tmp_path, capsys, monkeypatch):
    path, g, v = cfg
    monkeypatch.chdir(tmp_path)  # relative paths resolve against the config's folder, not here
    assert main(["array", "solve", str(path), "--out", "out_nodal"]) == 0
    assert " s; wrote " in capsys.readouterr().out
    p = CrossbarParams(3, 2, "1R", 2.5, 2.5, 1.0, 1.0)
    np.testing.assert_allclose(
        _currents(tmp_path / "out_nodal" / "currents.csv"), CrossbarSolver(p, g).read(v), rtol=1e-15
    )
    import json

    resolved = (tmp_path / "out_nodal" / "config.toml").read_text()
    assert str(path.parent / "g.csv") in resolved
    info = json.loads((tmp_path / "out_nodal" / "run.json").read_text())
    assert info["xbar_version"] and info["backend"] == "nodal"
    assert main(["array", "solve", str(path), "--backend", "ideal", "--out", "out_ideal"]) == 0
    np.testing.assert_allclose(
        _currents(tmp_path / "out_ideal" / "currents.csv"), v @ g, rtol=1e-15
    )


@pytest.mark.ngspice
def test_solve_ngspice_backend(cfg, tmp_path):
    if not available():
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail("XBAR_REQUIRE_NGSPICE=1 but ngspice is not available")
        pytest.skip("ngspice is not available")
    path, g, v = cfg
    assert (
        main(["array", "solve", str(path), "--backend", "ngspice", "--out", str(tmp_path / "o")])
        == 0
    )
    p = CrossbarParams(3, 2, "1R", 2.5, 2.5, 1.0, 1.0)
    got = _currents(tmp_path / "o" / "currents.csv")
    assert np.max(np.abs(got - CrossbarSolver(p, g).read(v)) / np.abs(got)) <= 1e-9


@pytest.mark.slow
def test_irdrop_writes_csv_and_heatmaps(cfg, tmp_path):
    path, g, v = cfg
    out = tmp_path / "ir"
    assert main(["array", "irdrop", str(path), "--out", str(out), "--read", "1"]) == 0
    with open(out / "irdrop.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["col", "ideal_A", "actual_A", "rel_error"]
    ideal = v[1] @ g
    for j, r in enumerate(rows):
        assert float(r["ideal_A"]) == pytest.approx(ideal[j], rel=1e-14)
        assert -0.2 < float(r["rel_error"]) < 0
    for png in ("ir_drop.png", "column_error.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_irdrop_solves_only_read_k(cfg, tmp_path, monkeypatch):
    path, _, _ = cfg
    seen = []
    solve = CrossbarSolver.solve

    def spy(self, v_V, *a, **kw):
        seen.append(np.shape(v_V))
        return solve(self, v_V, *a, **kw)

    monkeypatch.setattr(CrossbarSolver, "solve", spy)
    assert main(["array", "irdrop", str(path), "--out", str(tmp_path / "ir"), "--read", "1"]) == 0
    assert seen == [(1, 3)]


def test_netlist_command(cfg, tmp_path):
    path, g, v = cfg
    out = tmp_path / "n" / "read1.cir"
    assert main(["netlist", str(path), "--out", str(out), "--read", "1"]) == 0
    text = out.read_bytes().decode()
    assert "\r" not in text and "vsense_1 sa_1 tin_1 dc 0" in text
    assert f"vin_2 drv_2 0 dc {float(v[1, 2])!r}" in text


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda s: s.replace('conductance_file = "g.csv"', 'conductance_file = "nope.csv"'),
            "cells.conductance_file file not found",
        ),
        (
            lambda s: s.replace("rows = 3", "rows = 4"),
            "cells.conductance_file must be rows x cols = 4 x 2",
        ),
        (lambda s: s.replace("r_sense = 1.0", "r_sense = -1.0"), "array.r_sense must be >= 0 ohm"),
        (lambda s: s.replace("r_driver = 1.0", "r_driver = nan"), "array.r_driver must be finite"),
        (
            lambda s: s.replace("r_wire_col", "r_wire_coll"),
            "array.r_wire_coll unknown field; did you mean 'r_wire_col'?",
        ),
        (lambda s: s.replace("[read]", "[reed]"), "reed unknown table; did you mean 'read'?"),
        (lambda s: s.replace('"1R"', '"2R"'), "array.topology must be one of"),
        (lambda s: s.replace("rows = 3", "rows = 0"), "array.rows must be an integer >= 1"),
        (
            lambda s: s.replace('voltages_file = "v.csv"', 'voltages_file = "g.csv"'),
            "read.voltages_file must be reads x rows with rows = 3",
        ),
        (lambda s: s.replace("[array]", "[array"), "is not valid TOML"),
    ],
)
def test_bad_configs_exit_2_with_one_line(cfg, capsys, edit, message, tmp_path):
    path, _, _ = cfg
    path.write_text(edit(BASE))
    assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err
    assert err.startswith("xbar: error: array.toml: ")
    assert message in err


def test_nan_in_data_file_and_missing_config(cfg, capsys, tmp_path):
    path, g, _ = cfg
    g = g.copy()
    g[1, 1] = np.nan
    np.savetxt(path.parent / "g.csv", g, delimiter=",")
    assert main(["netlist", str(path), "--out", str(tmp_path / "x.cir")]) == 2
    assert "not finite" in capsys.readouterr().err
    assert main(["array", "irdrop", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == 2
    assert "config file not found" in capsys.readouterr().err


def test_read_index_out_of_range(cfg, capsys, tmp_path):
    path, _, _ = cfg
    assert main(["netlist", str(path), "--out", str(tmp_path / "x.cir"), "--read", "5"]) == 2
    assert "--read 5 is out of range" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("example", sorted(p.name for p in EXAMPLES.glob("*.toml")))
def test_examples_run(example, tmp_path):
    work = tmp_path / "ex"
    shutil.copytree(EXAMPLES, work)
    assert main(["array", "solve", str(work / example), "--out", str(tmp_path / "s")]) == 0
    assert main(["array", "irdrop", str(work / example), "--out", str(tmp_path / "i")]) == 0
    assert main(["netlist", str(work / example), "--out", str(tmp_path / "e.cir")]) == 0


def _card_config(tmp_path, *, iv: str) -> Path:
    repo = Path(__file__).resolve().parents[2]
    cards = tmp_path / "cards"
    cards.mkdir()
    text = (repo / "device_models" / "rram.toml").read_text()
    text = text.replace('iv = "ohmic"', f'iv = "{iv}"')
    (cards / "my_rram.toml").write_text(text)
    conf = tmp_path / "conf"
    conf.mkdir()
    np.savetxt(conf / "v.csv", np.full((2, 6), 0.5), delimiter=",")
    path = conf / "array.toml"
    path.write_text(
        BASE.replace("rows = 3", "rows = 6")
        .replace("cols = 2", "cols = 5")
        .replace(
            'conductance_file = "g.csv"',
            'card = "../cards/my_rram.toml"\nstate = "random"\nseed = 3',
        )
    )
    return path


def test_card_state_is_seeded_and_relative_to_the_config(tmp_path):
    path = _card_config(tmp_path, iv="ohmic")
    from xbar.array.config import load_array_config

    a, b = load_array_config(path), load_array_config(path)
    np.testing.assert_array_equal(a.g_S, b.g_S)
    assert a.g_S.shape == (6, 5) and a.g_S.min() >= 1e-6 and a.g_S.max() <= 1e-4
    assert a.seed == 3 and a.resolved["cells"]["card"].endswith("cards/my_rram.toml")


@pytest.mark.ngspice
def test_nonlinear_card_solves_with_newton_and_agrees_with_ngspice(tmp_path):
    if not available():
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail("XBAR_REQUIRE_NGSPICE=1 but ngspice is not available")
        pytest.skip("ngspice is not available")
    path = _card_config(tmp_path, iv="sinh")
    assert main(["array", "solve", str(path), "--out", str(tmp_path / "n")]) == 0
    assert (
        main(["array", "solve", str(path), "--backend", "ngspice", "--out", str(tmp_path / "s")])
        == 0
    )
    assert (
        main(["array", "solve", str(path), "--backend", "ideal", "--out", str(tmp_path / "i")]) == 0
    )
    nodal = _currents(tmp_path / "n" / "currents.csv")
    spice = _currents(tmp_path / "s" / "currents.csv")
    ideal = _currents(tmp_path / "i" / "currents.csv")
    assert np.max(np.abs(nodal - spice) / np.abs(spice)) <= 1e-9
    assert np.all(nodal < ideal)


def test_bad_card_exits_2(tmp_path, capsys):
    path = _card_config(tmp_path, iv="quadratic")
    assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "read.iv" in err


def test_missing_ngspice_exits_1_naming_the_package(cfg, tmp_path, capsys, monkeypatch):
    from xbar.spice import ngspice

    monkeypatch.setattr(ngspice, "find_program", lambda: None)
    monkeypatch.setattr(ngspice, "_shared", lambda: None)
    path, _, _ = cfg
    assert main(["array", "solve", str(path), "--backend", "ngspice", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "apt-get install ngspice" in err


def test_array_without_subcommand_shows_help(capsys):
    assert main(["array"]) == 2
    assert "solve" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (np.array(["a", "b"]), "must hold real numbers (got dtype <U1"),
        (np.array([[1e-5 + 1e-6j, 1e-5], [1e-5, 1e-5], [1e-5, 1e-5]]), "must hold real numbers"),
        (np.zeros((0, 2)), "holds no numbers"),
    ],
)
def test_bad_npy_exits_2_with_one_line(cfg, capsys, tmp_path, data, message):
    path, _, _ = cfg
    np.save(path.parent / "bad.npy", data)
    path.write_text(BASE.replace('"g.csv"', '"bad.npy"'))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning or other warning on the way
        assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cells.conductance_file" in err and message in err


def test_empty_csv_exits_2_without_a_numpy_warning(cfg, capsys, tmp_path):
    path, _, _ = cfg
    (path.parent / "g.csv").write_text("")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cells.conductance_file holds no numbers" in err


def test_missing_card_is_reported_against_the_array_config(tmp_path, capsys):
    path = _card_config(tmp_path, iv="ohmic")
    for ref in ("../cards/nope.toml", "no_such_card"):
        text = path.read_text().replace("../cards/my_rram.toml", ref)
        path.write_text(text)
        assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("xbar: error: array.toml: cells.card ")
        path = _reset_card(path, ref)


def _reset_card(path: Path, ref: str) -> Path:
    path.write_text(path.read_text().replace(ref, "../cards/my_rram.toml"))
    return path


def test_random_card_state_uses_its_own_stream(tmp_path):
    from xbar.array.config import load_array_config

    a = load_array_config(_card_config(tmp_path, iv="ohmic"))
    # the uniform state is not drawn from the stream that seeded the device spread
    reused = np.random.default_rng(3).uniform(1e-6, 1e-4, (6, 5))
    assert not np.allclose(a.g_S, reused, rtol=1e-3)


def test_r_access_on_with_1r_warns_naming_the_field(cfg, capsys, tmp_path):
    path, _, _ = cfg
    path.write_text(BASE.replace("r_sense = 1.0", "r_sense = 1.0\nr_access_on = 1000.0"))
    assert main(["array", "solve", str(path), "--out", str(tmp_path / "o")]) == 0
    err = capsys.readouterr().err
    assert "xbar: warning: array.toml: array.r_access_on = 1000.0 is ignored" in err

"""The device commands' everyday workflow: the card table, pulse trains that act
(mid-window start, pulse interval), fitting a multi-cell trace, and the run record."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from helpers_devices import run_cli, shipped_text, write_card

from xbar.commands.device import devices_table, nominal
from xbar.devices import CellArray, load_card, shipped_cards
from xbar.devices.simulate import drive_to_mid, pulse_train
from xbar.errors import CardError, InputError
from xbar.schema import to_mapping


def test_devices_table_lists_conditions_and_pulses_of_each_card(capsys):
    assert run_cli("devices") == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["CARD", "MODEL", "CONDITIONS", "PULSES", "DESCRIPTION"]
    start = {h: lines[0].index(h) for h in ("CONDITIONS", "PULSES", "DESCRIPTION")}
    rows = {line.split()[0]: line for line in lines[1:]}
    assert len(rows) == len(shipped_cards())
    for path in shipped_cards():
        card = load_card(path)
        cells = CellArray.create(nominal(card), (1,), rng=0)
        line = rows[card.name]
        conds = line[start["CONDITIONS"] : start["PULSES"]].strip()
        assert conds == ", ".join(cells.conditions)
        try:
            cells.require_pulses()
            takes = "yes"
        except CardError:
            takes = "no"
        assert line[start["PULSES"] : start["DESCRIPTION"]].strip() == takes, card.name
    assert rows["sno_gas"].split()[4] == "no" and rows["sno_gated"].split()[4] == "yes"


def test_devices_table_marks_an_invalid_card(tmp_path):
    bad = write_card(tmp_path, "bad.toml", shipped_text("rram").replace("[card]", "[crad]"))
    lines = devices_table([bad])
    assert lines[1].startswith("bad") and "INVALID" in lines[1]


# ------------------------------------------------------------------ pulses


def _pulses(tmp_path, name, *args) -> pd.DataFrame:
    out = tmp_path / name
    assert run_cli("device", "pulses", "sno_gated", "--out", out, *args) == 0
    return pd.read_csv(out / "pulses.csv")


@pytest.mark.slow
def test_sno_gated_train_starts_mid_window_and_acts_both_ways(tmp_path):
    cells = CellArray.create("sno_gated", (1,), rng=0)
    g_lo, g_hi = cells.g_min_S, cells.g_max_S
    assert cells.conductance()[0] == pytest.approx(g_hi), "a pristine cell sits at the top"
    t = _pulses(tmp_path, "p", "--potentiate", "10", "--depress", "10")
    g = t.conductance_S.to_numpy()
    assert abs(g[0] - 0.5 * (g_lo + g_hi)) < 0.05 * (g_hi - g_lo), "starts mid-window"
    assert np.all(np.diff(g[:11]) > 0), "potentiating pulses raise the conductance"
    assert np.all(np.diff(g[10:]) < 0), "depressing pulses lower it"
    # from the initial (pristine) state potentiating pulses cannot act: the old behaviour
    t0 = _pulses(tmp_path, "p0", "--potentiate", "5", "--depress", "5", "--start", "initial")
    g0 = t0.conductance_S.to_numpy()
    np.testing.assert_allclose(g0[:6], g_hi, rtol=1e-12)
    assert np.all(np.diff(g0[5:]) < 0)
    info = json.loads((tmp_path / "p" / "run.json").read_text())
    assert info["start"] == "mid" and info["interval_s"] is None


def test_rram_starts_where_its_card_says(tmp_path):
    out = tmp_path / "r"
    assert (
        run_cli("device", "pulses", "rram", "--potentiate", "3", "--depress", "0", "--out", out)
        == 0
    )
    g0 = pd.read_csv(out / "pulses.csv").conductance_S.iloc[0]
    assert g0 == pytest.approx(CellArray.create("rram", (1,), rng=0).conductance()[0])
    assert json.loads((out / "run.json").read_text())["start"] == "initial"


def test_drive_to_mid_crosses_the_middle_by_at_most_one_pulse():
    for name in ("sno_gated", "rram", "spin_dw"):
        cells = CellArray.create(nominal(load_card(name)), (3,), rng=0)
        mid = 0.5 * (cells.g_min_S + cells.g_max_S)
        before = cells.conductance().copy()
        count = drive_to_mid(cells)
        after = cells.conductance()
        assert np.all(count > 0), name
        assert np.all(np.sign(after - mid) != np.sign(before - mid)) or np.allclose(after, mid)


def _gated_closed_form(n_pulses: int, interval_s: float) -> np.ndarray:
    """Depressing pulses on a pristine sno_gated cell, by hand: each pulse moves each
    reservoir ``1 - exp(-k0 w)`` of the way to 1, each rest multiplies it by
    ``exp(-k_rest dt)`` (target 0); G = g0 (1 - a_f x_f - a_s x_s)."""
    s = load_card("sno_gated").sno
    w = load_card("sno_gated").pulse.width_s
    k0 = {"fast": s.gate.k0_fast_per_s, "slow": s.gate.k0_slow_per_s}
    k_rest = {"fast": s.conditions["rest"].k_fast_per_s, "slow": s.conditions["rest"].k_slow_per_s}
    x = {"fast": 0.0, "slow": 0.0}
    g = [s.g_pristine_S]
    for k in range(n_pulses):
        for r in x:
            if k:
                x[r] *= math.exp(-k_rest[r] * interval_s)
            x[r] += (1 - x[r]) * (1 - math.exp(-k0[r] * w))
        g.append(s.g_pristine_S * (1 - s.amp_fast * x["fast"] - s.amp_slow * x["slow"]))
    return np.array(g)


@pytest.mark.parametrize("interval_s", [1e-4, 2e-3, 0.05])
def test_pulse_interval_relaxes_as_the_rest_kinetics_say(interval_s):
    cells = CellArray.create(nominal(load_card("sno_gated")), (1,), rng=0)
    table = pulse_train(cells, 0, 6, interval_s=interval_s)
    np.testing.assert_allclose(table.conductance_S, _gated_closed_form(6, interval_s), rtol=1e-12)


@pytest.mark.slow
def test_a_longer_interval_leaves_a_depressed_gated_cell_higher(tmp_path):
    """Between pulses the protons drift back out (rest): the longer the rest, the less a
    depressing train achieves; the interval's unit form equals its seconds form."""
    ends = []
    for i, interval in enumerate(("0.0001", "1ms", "0.01")):
        t = _pulses(
            tmp_path,
            f"i{i}",
            "--potentiate",
            "0",
            "--depress",
            "20",
            "--interval",
            interval,
            "--start",
            "initial",
        )
        ends.append(t.conductance_S.iloc[-1])
    assert ends[0] < ends[1] < ends[2]
    back_to_back = _pulses(
        tmp_path, "b", "--potentiate", "0", "--depress", "20", "--start", "initial"
    ).conductance_S.iloc[-1]
    assert back_to_back < ends[0]
    assert (
        _pulses(
            tmp_path,
            "u",
            "--potentiate",
            "0",
            "--depress",
            "20",
            "--interval",
            "0.001",
            "--start",
            "initial",
        ).conductance_S.iloc[-1]
        == ends[1]
    )


@pytest.mark.parametrize("bad", ["0", "-1e-3", "nan", "inf", "abc", "3 weeks"])
def test_interval_must_be_a_positive_duration(tmp_path, capsys, bad):
    with pytest.raises(SystemExit) as exc:
        run_cli(
            "device",
            "pulses",
            "sno_gated",
            "--potentiate",
            "1",
            "--depress",
            "1",
            "--out",
            tmp_path / "o",
            "--interval",
            bad,
        )
    assert exc.value.code == 2
    assert "--interval" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_pulse_train_checks_its_arguments():
    cells = CellArray.create("sno_gated", (1,), rng=0)
    with pytest.raises(InputError, match="interval_s"):
        pulse_train(cells, 1, 1, interval_s=0.0)
    with pytest.raises(InputError, match="start"):
        pulse_train(cells, 1, 1, start="top")


# ------------------------------------------------------------------ fit


@pytest.mark.slow
def test_fit_takes_the_trace_of_simulate_cells_3_and_fits_each_cell(tmp_path, capsys):
    text = shipped_text("sno_gas").replace(
        "[variability]", '[variability.spread."sno.conditions.h2.k_slow_per_s"]\nsigma = 0.2', 1
    )
    card = write_card(tmp_path, "spread.toml", text)
    sim = tmp_path / "sim"
    assert (
        run_cli(
            "device",
            "simulate",
            card,
            "--protocol",
            "h2:2h,air:12h",
            "--cells",
            "3",
            "--seed",
            "3",
            "--out",
            sim,
        )
        == 0
    )
    out = tmp_path / "fit" / "f.toml"
    assert run_cli("device", "fit", sim / "trace.csv", "--out", out) == 0
    assert "3 cells fitted one by one" in capsys.readouterr().out
    truth = CellArray.create(card, (3,), rng=3).params["sno.conditions.h2.k_slow_per_s"]
    assert len(set(np.round(truth, 12))) == 3, "the cells differ"
    table = pd.read_csv(out.with_name("f.cells.csv"))
    assert table.cell.tolist() == [0, 1, 2]
    np.testing.assert_allclose(table["h2.k_slow_per_s"], truth, rtol=1e-4)
    for k in range(3):
        fitted = load_card(out.with_name(f"f.cell{k}.toml"))
        assert fitted.sno.conditions["h2"].k_slow_per_s == pytest.approx(truth[k], rel=1e-4)
        assert fitted.sno.conditions["air"].k_slow_per_s == pytest.approx(
            load_card("sno_gas").sno.conditions["air"].k_slow_per_s, rel=1e-4
        )
        assert out.with_name(f"f.cell{k}.fit.csv").exists()
    assert not out.exists(), "per-cell data give per-cell cards, not one card"


def test_fit_names_the_cell_whose_data_are_unusable(tmp_path, capsys):
    rows = ["time_s,condition,conductance_S,cell"]
    for t in range(12):
        rows.append(f"{t},h2,1e-4,0")
        rows.append(f"{t},h2,{1e-4 * (1 - 0.01 * t)},1")
    data = tmp_path / "two.csv"
    data.write_text("\n".join(rows) + "\n")
    assert run_cli("device", "fit", data, "--out", tmp_path / "c.toml") == 2
    err = capsys.readouterr().err
    assert "two.csv, cell 0: conductance_S shows no conductance change" in err
    assert err.count("\n") == 1


def test_fit_refuses_a_cell_column_that_is_not_integers(tmp_path, capsys):
    data = tmp_path / "c.csv"
    data.write_text(
        "time_s,condition,conductance_S,cell\n"
        + "".join(f"{t},h2,{1e-4 - t * 1e-7},{'a' if t == 4 else 0}\n" for t in range(10))
    )
    assert run_cli("device", "fit", data, "--out", tmp_path / "c.toml") == 2
    assert "cell must be integers >= 0 (row 6 has 'a')" in capsys.readouterr().err


# ------------------------------------------------------------------ run record


@pytest.mark.slow
@pytest.mark.parametrize(
    "command",
    [
        ("simulate", "--protocol", "dope:2ms,rest:3ms", "--cells", "2", "--seed", "4"),
        ("pulses", "--potentiate", "4", "--depress", "3", "--interval", "1ms", "--cells", "2"),
    ],
)
def test_device_run_record_is_the_card_and_the_options(tmp_path, command):
    action, *opts = command
    a = tmp_path / "a"
    assert run_cli("device", action, "sno_gated", "--out", a, *opts) == 0
    assert {p.name for p in a.iterdir()} & {"run.toml", "card.toml"} == set()
    record = json.loads((a / "run.json").read_text())
    assert record["command"].startswith(f"xbar device {action} sno_gated ")
    assert record["card"] == str(load_card("sno_gated").source)
    assert record["cells"] == 2
    again = load_card(a / "config.toml")
    assert to_mapping(again) == to_mapping(load_card("sno_gated"))
    assert record["config"] == json.loads(json.dumps(to_mapping(again)))
    # the record's card gives the run back
    b = tmp_path / "b"
    assert run_cli("device", action, a / "config.toml", "--out", b, *opts) == 0
    table = "trace.csv" if action == "simulate" else "pulses.csv"
    assert (a / table).read_text() == (b / table).read_text()
    assert json.loads((b / "run.json").read_text())["config_hash"] == record["config_hash"]


@pytest.mark.slow
def test_overwrite_replaces_a_device_run_but_never_another_commands_record(tmp_path, capsys):
    out = tmp_path / "o"
    args = ("device", "pulses", "rram", "--potentiate", "2", "--depress", "2", "--out", out)
    assert run_cli(*args) == 0
    assert run_cli(*args) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert run_cli(*args, "--overwrite") == 0
    other = tmp_path / "x"
    other.mkdir()
    (other / "config.toml").write_text("[experiment]\n")
    (other / "run.json").write_text(json.dumps({"command": "xbar run exp.toml --out x"}))
    assert (
        run_cli(
            "device",
            "pulses",
            "rram",
            "--potentiate",
            "1",
            "--depress",
            "1",
            "--out",
            other,
            "--overwrite",
        )
        == 2
    )
    assert "`xbar run exp.toml --out x`" in capsys.readouterr().err
    assert (other / "config.toml").read_text() == "[experiment]\n"

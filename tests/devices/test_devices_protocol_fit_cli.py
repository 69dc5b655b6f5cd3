"""Protocols, fitting and the device commands' files."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from helpers_devices import run_cli

from xbar.devices import CellArray, load_card, shipped_cards
from xbar.devices.fit import fit_relaxation
from xbar.devices.protocol import parse_protocol
from xbar.devices.simulate import simulate_protocol
from xbar.errors import InputError


def test_protocol_expands_nested_repetitions_and_units():
    phases = parse_protocol("2*(h2:30min, 2*(air:1.5h)), air:350ms, h2:2s")
    assert [(p.condition, p.duration_s) for p in phases] == [
        ("h2", 1800.0),
        ("air", 5400.0),
        ("air", 5400.0),
        ("h2", 1800.0),
        ("air", 5400.0),
        ("air", 5400.0),
        ("air", 0.35),
        ("h2", 2.0),
    ]


@pytest.mark.parametrize(
    "spec",
    [
        "",
        "h2",
        "h2:30",
        "h2:30min,",
        "3*(h2:1s",
        "h2:1s)",
        "0*(h2:1s)",
        "h2:0s",
        "h2:3 weeks",
        "h2:1s air:1s",
        "*(h2:1s)",
    ],
)
def test_malformed_protocol_is_an_input_error(spec):
    with pytest.raises(InputError):
        parse_protocol(spec)


def test_cli_malformed_or_unknown_condition_exits_2(tmp_path, capsys):
    for spec, words in (
        ("15*(h2:30min,air:10min", "missing ')'"),
        ("h2:30min,argon:1h", "'argon', which the card does not define"),
    ):
        assert (
            run_cli("device", "simulate", "sno_gas", "--protocol", spec, "--out", tmp_path / "o")
            == 2
        )
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1


def test_simulate_writes_the_three_files_with_the_exact_columns(tmp_path):
    out = tmp_path / "o"
    assert (
        run_cli(
            "device", "simulate", "sno_gas", "--protocol", "2*(h2:30min,air:10min)", "--out", out
        )
        == 0
    )
    trace = pd.read_csv(out / "trace.csv")
    assert list(trace.columns) == ["time_s", "condition", "conductance_S", "response"]
    assert trace.time_s.is_monotonic_increasing and trace.time_s.iloc[-1] == 4800
    cycles = pd.read_csv(out / "cycles.csv")
    assert list(cycles.columns) == ["phase", "start_s", "response_start", "response_end", "delta"]
    assert cycles.phase.tolist() == [0, 2] and cycles.start_s.tolist() == [0, 2400]
    np.testing.assert_allclose(cycles.delta, cycles.response_end - cycles.response_start)
    assert (out / "trace.png").stat().st_size > 10_000
    assert "seed" in (out / "run.json").read_text() and (out / "config.toml").exists()


def test_simulate_with_cells_samples_variability(tmp_path):
    from helpers_devices import shipped_text, write_card

    text = shipped_text("sno_gas").replace(
        "[variability]", '[variability.spread."sno.conditions.h2.k_slow_per_s"]\nsigma = 0.2', 1
    )
    card = write_card(tmp_path, "spread.toml", text)
    out = tmp_path / "o"
    assert (
        run_cli(
            "device",
            "simulate",
            card,
            "--protocol",
            "h2:30min,air:10min",
            "--out",
            out,
            "--cells",
            "4",
            "--seed",
            "3",
        )
        == 0
    )
    trace = pd.read_csv(out / "trace.csv")
    assert list(trace.columns) == ["time_s", "condition", "conductance_S", "response", "cell"]
    assert sorted(trace.cell.unique()) == [0, 1, 2, 3]
    ends = trace[trace.time_s == trace.time_s.max()].conductance_S
    assert ends.nunique() == 4, "sampled cells differ"
    assert "cell" in pd.read_csv(out / "cycles.csv").columns


def test_pulses_writes_ltp_ltd_table(tmp_path):
    out = tmp_path / "p"
    assert (
        run_cli("device", "pulses", "rram", "--potentiate", "20", "--depress", "10", "--out", out)
        == 0
    )
    table = pd.read_csv(out / "pulses.csv")
    assert list(table.columns) == ["pulse", "polarity", "conductance_S"]
    assert table.pulse.tolist() == list(range(31))
    assert table.polarity.tolist() == [0] + [1] * 20 + [-1] * 10
    g = table.conductance_S.to_numpy()
    assert np.all(np.diff(g[:21]) > 0) and np.all(np.diff(g[20:]) < 0)
    assert (out / "pulses.png").exists()
    out2 = tmp_path / "p2"
    assert (
        run_cli(
            "device",
            "pulses",
            "spin_dw",
            "--potentiate",
            "5",
            "--depress",
            "5",
            "--out",
            out2,
            "--cells",
            "3",
        )
        == 0
    )
    assert "cell" in pd.read_csv(out2 / "pulses.csv").columns


def test_devices_lists_one_line_per_card(capsys):
    assert run_cli("devices") == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1 + len(shipped_cards()) and lines[0].split()[0] == "CARD"
    assert lines[1].split()[0] == "rram"


@pytest.mark.slow
def test_console_script_runs():
    done = subprocess.run(
        [sys.executable, "-m", "xbar.cli", "devices"], capture_output=True, text=True, check=True
    )
    assert "sno_gas" in done.stdout


def _noisy_measurement(protocol: str, seed: int) -> pd.DataFrame:
    cells = CellArray.create("sno_gas", (1,), rng=0)
    trace, _ = simulate_protocol(cells, parse_protocol(protocol))
    rng = np.random.default_rng(seed)
    df = trace[["time_s", "condition", "conductance_S"]].copy()
    df["conductance_S"] *= 1 + 0.01 * rng.standard_normal(len(df))
    return df


@pytest.mark.parametrize("seed", [0, 1])
def test_fit_recovers_the_rates_within_10_percent_with_1_percent_noise(tmp_path, seed):
    truth = load_card("sno_gas").sno
    data = tmp_path / "meas.csv"
    _noisy_measurement("h2:3h,air:24h,2*(h2:30min,air:10min)", seed).to_csv(data, index=False)
    out = tmp_path / "fitted.toml"
    assert run_cli("device", "fit", data, "--out", out) == 0
    card = load_card(out)
    for cond in ("h2", "air"):
        for k in ("k_fast_per_s", "k_slow_per_s"):
            got, want = getattr(card.sno.conditions[cond], k), getattr(truth.conditions[cond], k)
            assert got == pytest.approx(want, rel=0.10), (cond, k)
    assert card.sno.amp_fast == pytest.approx(truth.amp_fast, rel=0.05)
    table = pd.read_csv(tmp_path / "fitted.fit.csv")
    assert list(table.columns) == [
        "phase",
        "condition",
        "C",
        "A1",
        "k1_per_s",
        "A2",
        "k2_per_s",
        "r2",
    ]
    assert len(table) == 6 and np.all(table.k1_per_s > table.k2_per_s)
    first = table.iloc[0]
    assert first.k1_per_s == pytest.approx(truth.conditions["h2"].k_fast_per_s, rel=0.10)
    assert first.k2_per_s == pytest.approx(truth.conditions["h2"].k_slow_per_s, rel=0.10)
    assert first.r2 > 0.99
    assert "fitted by" in out.read_text().lower()


def test_fitted_card_reproduces_noise_free_data_exactly():
    clean = simulate_protocol(
        CellArray.create("sno_gas", (1,), rng=0), parse_protocol("h2:2h,air:12h")
    )[0]
    res = fit_relaxation(clean[["time_s", "condition", "conductance_S"]])
    assert res.rms_residual < 1e-8
    for cond, c in load_card("sno_gas").sno.conditions.items():
        assert res.card.sno.conditions[cond].k_slow_per_s == pytest.approx(c.k_slow_per_s, rel=1e-5)


BAD_DATA = [
    ("time_s,condition,conductance_S\n0,h2,1e-4\n1,h2,9e-5\n", "need at least 8"),
    (
        "time_s,condition,conductance_S\n"
        + "".join(f"{t},h2,{1e-4 - t * 1e-7}\n" for t in [0, 1, 2, 2, 3, 4, 5, 6, 7]),
        "time_s must increase strictly",
    ),
    (
        "time_s,condition,conductance_S\n"
        + "".join(f"{t},argon,{1e-4 - t * 1e-7}\n" for t in range(10)),
        "'argon'",
    ),
    ("time,condition,G\n1,h2,1\n", "lacks column(s) time_s, conductance_S"),
    (
        "time_s,condition,conductance_S\n"
        + "".join(f"{t},h2,{'x' if t == 3 else 1e-4}\n" for t in range(10)),
        "conductance_S must be",
    ),
    (
        "time_s,condition,conductance_S\n" + "".join(f"{t},h2,1e-4\n" for t in range(20)),
        "shows no conductance change",
    ),
]


@pytest.mark.parametrize("text,words", BAD_DATA)
def test_unusable_data_exits_2_with_a_clear_line(tmp_path, capsys, text, words):
    data = tmp_path / "bad.csv"
    data.write_text(text)
    assert run_cli("device", "fit", data, "--out", tmp_path / "c.toml") == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "c.toml").exists()


def test_a_fit_that_does_not_converge_is_a_clear_error(tmp_path, capsys, monkeypatch):
    import xbar.devices.fit as fit_module

    real = fit_module.least_squares

    def failing(*args, **kwargs):
        sol = real(*args, **{**kwargs, "max_nfev": 1})
        sol.success, sol.message = False, "iteration limit"
        return sol

    monkeypatch.setattr(fit_module, "least_squares", failing)
    data = tmp_path / "m.csv"
    _noisy_measurement("h2:1h", 0).to_csv(data, index=False)
    assert run_cli("device", "fit", data, "--out", tmp_path / "c.toml") == 2
    assert "did not converge (iteration limit)" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fit_recovers_rates_from_the_habituation_protocol_itself(tmp_path, seed):
    """The 15-cycle protocol of Fig. S2a, 1% noise: every rate within 10%."""
    truth = load_card("sno_gas").sno
    res = fit_relaxation(_noisy_measurement("15*(h2:30min,air:10min)", seed))
    for cond, c in truth.conditions.items():
        got = res.card.sno.conditions[cond]
        assert got.k_fast_per_s == pytest.approx(c.k_fast_per_s, rel=0.10)
        assert got.k_slow_per_s == pytest.approx(c.k_slow_per_s, rel=0.10)
    assert res.poorly_determined == {}


@pytest.mark.slow
def test_fit_reports_a_rate_the_data_cannot_pin_down(tmp_path, capsys):
    """1 ms rests cannot show a 500 ms slow rate: the fit says so instead of pretending."""
    cells = CellArray.create("sno_gated", (1,), rng=0)
    trace, _ = simulate_protocol(cells, parse_protocol("10*(dope:3ms,rest:1ms)"))
    data = tmp_path / "gated.csv"
    trace[["time_s", "condition", "conductance_S"]].assign(
        conductance_S=lambda d: (
            d.conductance_S * (1 + 0.01 * np.random.default_rng(0).standard_normal(len(d)))
        )
    ).to_csv(data, index=False)
    assert (
        run_cli("device", "fit", data, "--out", tmp_path / "g.toml", "--template", "sno_gated") == 0
    )
    out = capsys.readouterr().out
    assert "rest.k_slow_per_s is poorly determined" in out
    assert "dope.k_fast_per_s is poorly" not in out


def test_data_that_do_not_follow_the_kinetics_are_refused(tmp_path, capsys):
    t = np.linspace(0, 3600, 200)
    rising = pd.DataFrame(
        {"time_s": t, "condition": "h2", "conductance_S": 1e-4 * (1 + 0.5 * (1 - np.exp(-t / 600)))}
    )
    data = tmp_path / "rising.csv"
    rising.to_csv(data, index=False)
    assert run_cli("device", "fit", data, "--out", tmp_path / "c.toml") == 2
    assert "do not follow the template's two-reservoir kinetics" in capsys.readouterr().err


def test_fit_checks_a_dataframe_like_a_file():
    df = _noisy_measurement("h2:1h", 0).assign(condition="argon")
    with pytest.raises(InputError, match="'argon'"):
        fit_relaxation(df)


def test_run_record_holds_the_exact_command(tmp_path):
    out = tmp_path / "with space"
    assert (
        run_cli(
            "device", "simulate", "sno_gas", "--protocol", "h2:1min", "--out", out, "--seed", "7"
        )
        == 0
    )
    import json

    info = json.loads((out / "run.json").read_text())
    assert "--out '" in info["command"] and info["seed"] == 7

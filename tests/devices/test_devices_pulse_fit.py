"""Fitting pulse-response data: `xbar device pulses` from a card with a device-to-device
spread, fitted back by `xbar device fit`, gives the card's nominal values and spread."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from xbar.cli import main
from xbar.devices.cards import load_card, parameter_table
from xbar.devices.pulsefit import fit_pulses

RRAM_RATES = ("dg_pot_S", "dg_dep_S", "nl_pot", "nl_dep")
SNO_RATES = tuple(
    f"conditions.{c}.k_{r}_per_s" for c in ("dope", "undope") for r in ("fast", "slow")
)


def _spread(model: str, paths: tuple[str, ...]) -> str:
    """``[variability.spread]`` tables of a 10 % lognormal spread on ``paths``."""
    return "".join(
        f'[variability.spread."{model}.{path}"]\nsigma = 0.1\ndistribution = "lognormal"\n'
        for path in paths
    )


RRAM_SPREAD = _spread("rram", RRAM_RATES)
SNO_SPREAD = _spread("sno", SNO_RATES)


def _card_with_spread(tmp: Path, shipped: str, spread: str, **pulse) -> Path:
    """The shipped card with ``spread`` appended (its [variability] table empty of spread)."""
    from xbar.resources import device_models_dir

    text = (device_models_dir() / f"{shipped}.toml").read_text()
    for key, value in pulse.items():
        text = text.replace(f"{key} = ", f"{key} = {value!r}  # was ", 1)
    path = tmp / f"{shipped}_spread.toml"
    path.write_text(text + spread)
    load_card(path)
    return path


def _pulses(card: Path, out: Path, n: int, cells: int) -> Path:
    args = ["device", "pulses", str(card), "--potentiate", str(n), "--depress", str(n)]
    assert main([*args, "--cells", str(cells), "--seed", "3", "--out", str(out)]) == 0
    return out / "pulses.csv"


@pytest.mark.parametrize(
    "shipped,spread,paths,n",
    [
        ("rram", RRAM_SPREAD, RRAM_RATES, 40),
        ("sno_synapse", SNO_SPREAD, SNO_RATES, 400),
    ],
)
def test_pulses_of_a_card_with_spread_fit_back_to_its_nominal_and_spread(
    tmp_path, capsys, shipped, spread, paths, n
):
    card = _card_with_spread(tmp_path, shipped, spread)
    data = _pulses(card, tmp_path / "p", n, 40)
    out = tmp_path / "fit.toml"
    assert main(["device", "fit", str(data), "--template", str(card), "--out", str(out)]) == 0
    assert "40 cells" in capsys.readouterr().out
    fitted = load_card(out)
    truth = load_card(card)
    model = truth.model
    got, want = parameter_table(fitted), parameter_table(truth)
    for path in paths:
        full = f"{model}.{path}"
        assert got[full] == pytest.approx(want[full], rel=0.10), path
        sigma = fitted.variability.spread[f"{model}.{path}"].sigma
        assert sigma == pytest.approx(0.1, rel=0.30), path
    cells = pd.read_csv(tmp_path / "fit.cells.csv")
    assert len(cells) == 40 and (tmp_path / "fit.png").stat().st_size > 1000


def test_nominal_spin_cells_fit_their_attempt_time(tmp_path):
    """A cell shows its switching probability only over the ~2 x 15 pulses that move its wall
    from end to end (the binomial error of one cell's P is ~0.07); the median of 30 cells
    pins the card's attempt time."""
    data = _pulses(Path("spin_dw"), tmp_path / "p", 40, 30)
    frame = pd.read_csv(data)
    fit = fit_pulses(frame, load_card("spin_dw"), source=str(data))
    assert fit.nominal["spin.tau0_s"] == pytest.approx(1e-9, rel=0.15)


def test_a_noisy_rram_cell_shows_its_cycle_noise(tmp_path):
    card = _card_with_spread(tmp_path, "rram", "")
    text = card.read_text().replace("[variability]\n", "[variability]\ncycle_noise = 0.05\n", 1)
    card.write_text(text)
    data = _pulses(card, tmp_path / "p", 60, 10)
    fit = fit_pulses(pd.read_csv(data), load_card(card), source=str(data))
    assert fit.cycle_noise == pytest.approx(0.05, rel=0.3)


def _write(tmp: Path, rows: list[tuple]) -> Path:
    path = tmp / "bad.csv"
    pd.DataFrame(rows, columns=["pulse", "polarity", "conductance_S"]).to_csv(path, index=False)
    return path


GOOD_UP = [(k, 1 if k else 0, 1e-6 + 5e-6 * k) for k in range(12)]
GOOD_DOWN = [(12 + k, -1, 6e-5 - 4e-6 * k) for k in range(12)]


@pytest.mark.parametrize(
    "rows,fragment",
    [
        ([(0, 0, 1e-6), (2, 1, 2e-6), (1, 1, 3e-6)], "pulse index is not increasing"),
        (GOOD_UP, "usable depressing step"),
        ([(0, 0, 1e-6), (1, 1, 5e-3)], "outside the template's window"),
        ([(0, 0, 1e-6), (1, 7, 2e-6)], "must be -1, 0 or +1"),
        ([(0, 0, 1e-6), (1, 1, 2e-6), (2, -1, 1.5e-6)], "usable potentiating step"),
    ],
)
def test_bad_pulse_data_exit_2_naming_the_problem(tmp_path, capsys, rows, fragment):
    path = _write(tmp_path, rows)
    assert (
        main(["device", "fit", str(path), "--template", "rram", "--out", str(tmp_path / "f.toml")])
        == 2
    )
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1


def test_linear_steps_fit_as_a_linear_law(tmp_path, capsys):
    path = _write(tmp_path, GOOD_UP + GOOD_DOWN)
    out = tmp_path / "f.toml"
    assert main(["device", "fit", str(path), "--template", "rram", "--out", str(out)]) == 0
    r = load_card(out).rram  # the template's pulse is its reference pulse: strength 1
    assert r.dg_pot_S == pytest.approx(5e-6) and r.dg_dep_S == pytest.approx(4e-6)
    assert r.nl_pot == pytest.approx(0.0, abs=1e-9) and r.nl_dep == pytest.approx(0.0, abs=1e-9)


def test_pulse_data_need_a_template_with_a_pulse_law(tmp_path, capsys):
    path = _write(tmp_path, GOOD_UP + GOOD_DOWN)
    assert main(["device", "fit", str(path), "--out", str(tmp_path / "f.toml")]) == 2
    assert "no [sno.gate] table" in capsys.readouterr().err

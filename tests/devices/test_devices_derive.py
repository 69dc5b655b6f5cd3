"""A synapse card derived from the H2/air film card (`xbar device derive`)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xbar.cli import main
from xbar.devices.cards import card_from_mapping, load_card
from xbar.devices.derive import SynapseAssumptions, derive_synapse, habituation
from xbar.errors import CardError, InputError
from xbar.schema import to_mapping

#: The shipped synapse's time scale: a 10 us pulse is 3.6 s of gas exposure.
F_SHIPPED = 1.0 / 360000.0


def test_rates_divided_by_time_scale_targets_and_amplitudes_kept():
    film = load_card("sno_gas")
    syn = derive_synapse(film, 1e-4)
    for mine, theirs in (("dope", "h2"), ("undope", "air")):
        a, b = syn.sno.conditions[mine], film.sno.conditions[theirs]
        assert a.k_fast_per_s == pytest.approx(b.k_fast_per_s / 1e-4, rel=1e-12)
        assert a.k_slow_per_s == pytest.approx(b.k_slow_per_s / 1e-4, rel=1e-12)
        assert (a.target_fast, a.target_slow) == (b.target_fast, b.target_slow)
    assert (syn.sno.amp_fast, syn.sno.amp_slow) == (film.sno.amp_fast, film.sno.amp_slow)
    assert syn.sno.gate.dope == "dope" and syn.sno.gate.undope == "undope"
    assert syn.card.derived_from == "sno_gas" and syn.card.time_scale == 1e-4
    # the gate floating: the undoping kinetics slowed to the stated retention, ratio kept
    hold, air = syn.sno.conditions["hold"], film.sno.conditions["air"]
    assert 1.0 / hold.k_fast_per_s == pytest.approx(SynapseAssumptions().retention_s)
    assert hold.k_slow_per_s / hold.k_fast_per_s == pytest.approx(
        air.k_slow_per_s / air.k_fast_per_s
    )
    for text in (
        syn.card.assumptions.retention,
        syn.card.assumptions.pulse_width,
        syn.card.assumptions.amplitude_law,
        syn.card.assumptions.conductance,
    ):
        assert text


def test_shipped_synapse_card_is_derived_from_the_film():
    shipped = load_card("sno_synapse")
    assert shipped.card.derived_from == "sno_gas"
    again = derive_synapse(
        load_card("sno_gas"),
        shipped.card.time_scale,
        assumptions=SynapseAssumptions(g_pristine_S=shipped.sno.g_pristine_S),
    )
    mine, theirs = to_mapping(shipped), to_mapping(again)
    assert mine["sno"] == theirs["sno"]
    assert mine["pulse"] == theirs["pulse"]
    assert shipped.card.time_scale == pytest.approx(F_SHIPPED, rel=1e-12)


def test_synapse_habituates_as_the_film_does():
    film = load_card("sno_gas")
    syn = load_card("sno_synapse")
    r_film, r_syn = habituation(film, syn, cycles=15)
    # back-to-back pulses are the film's exposure, time-compressed: the same responses
    np.testing.assert_allclose(r_syn, r_film, rtol=1e-9)
    # and they habituate: each cycle responds less than the one before
    assert np.all(np.diff(r_film) < 0)
    assert r_film[-1] / r_film[0] < 0.6


def test_pulse_law_of_a_derived_card_per_polarity():
    from xbar.devices.cells import CellArray

    syn = load_card("sno_synapse")
    cells = CellArray.create(syn, (1,))
    cells.apply_pulses(1, -1)  # one doping pulse from pristine: the fast reservoir's step
    q_f = math.exp(-syn.sno.conditions["dope"].k_fast_per_s * syn.pulse.width_s)
    q_s = math.exp(-syn.sno.conditions["dope"].k_slow_per_s * syn.pulse.width_s)
    assert cells.state["x_fast"][0] == pytest.approx(1.0 - q_f, rel=1e-12)
    assert cells.state["x_slow"][0] == pytest.approx(1.0 - q_s, rel=1e-12)
    x_f = cells.state["x_fast"][0]
    cells.apply_pulses(1, 1)  # one undoping pulse: toward the air targets at the air rates
    q_air = math.exp(-syn.sno.conditions["undope"].k_fast_per_s * syn.pulse.width_s)
    assert cells.state["x_fast"][0] == pytest.approx(x_f * q_air, rel=1e-12)


def test_cli_writes_a_card_that_loads_back(tmp_path, capsys):
    out = tmp_path / "syn.toml"
    assert main(["device", "derive", "sno_gas", "--time-scale", "1e-5", "--out", str(out)]) == 0
    card = load_card(out)
    assert card.name == "syn" and card.card.derived_from == "sno_gas"
    assert card.card.time_scale == 1e-5
    assert "derived from sno_gas" in capsys.readouterr().out
    # refuses to replace a file without --overwrite
    assert main(["device", "derive", "sno_gas", "--time-scale", "1e-5", "--out", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["sno_gas", "--time-scale", "0"], "--time-scale"),
        (["sno_gas", "--time-scale", "-1"], "--time-scale"),
        (["sno_gas", "--time-scale", "nan"], "--time-scale"),
        (["rram", "--time-scale", "1e-5"], "card.model"),
        (["sno_gas", "--time-scale", "1e-5", "--width-s", "0"], "--width-s"),
    ],
)
def test_cli_bad_input_exits_2_naming_the_field(tmp_path, capsys, argv, named):
    out = tmp_path / "syn.toml"
    assert main(["device", "derive", *argv, "--out", str(out)]) == 2
    assert named in capsys.readouterr().err
    assert not out.exists()


def test_a_film_without_an_undoping_condition_is_refused():
    m = to_mapping(load_card("sno_gas"))
    m["sno"]["rest_condition"] = ""
    film = card_from_mapping(m, source="film.toml")
    with pytest.raises(CardError, match="undoping") as e:
        derive_synapse(film, 1e-5)
    assert e.value.field == "sno.rest_condition"
    with pytest.raises(InputError):
        derive_synapse(load_card("sno_gas"), math.inf)


def test_a_gate_naming_one_condition_only_is_refused():
    m = to_mapping(load_card("sno_synapse"))
    m["sno"]["gate"]["undope"] = ""
    with pytest.raises(CardError) as e:
        card_from_mapping(m, source="syn.toml")
    assert e.value.field == "sno.gate.undope"
    m["sno"]["gate"]["undope"] = "nowhere"
    with pytest.raises(CardError, match="must name a condition"):
        card_from_mapping(m, source="syn.toml")


def test_derive_never_replaces_its_input(tmp_path, capsys):
    from xbar.resources import device_models_dir

    film = tmp_path / "film.toml"
    film.write_text((device_models_dir() / "sno_gas.toml").read_text())
    before = film.read_text()
    argv = ["device", "derive", str(film), "--time-scale", "1e-5", "--out", str(film)]
    assert main([*argv, "--overwrite"]) == 2
    assert "would overwrite an input" in capsys.readouterr().err
    assert film.read_text() == before

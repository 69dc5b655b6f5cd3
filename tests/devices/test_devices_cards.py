"""Model cards: every shipped card is valid; every kind of bad card is one clear error."""

from __future__ import annotations

import re

import pytest
from helpers_devices import run_cli, shipped_text, write_card

from xbar.devices import CellArray, load_card, shipped_cards
from xbar.errors import CardError

SHIPPED = [p.stem for p in shipped_cards()]


def test_the_four_cards_are_shipped():
    assert {"sno_gas", "sno_gated", "rram", "spin_dw"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_card_loads_builds_and_says_it_is_representative(name):
    card = load_card(name)
    assert card.name == name
    cells = CellArray.create(card, (4, 5), rng=0)
    g = cells.conductance()
    assert g.shape == (4, 5)
    assert (g >= cells.g_min_S).all() and (g <= cells.g_max_S).all()
    assert re.search(r"representative", shipped_text(name), re.I)
    assert re.search(r"not fitted", shipped_text(name), re.I)


def test_card_by_path_and_by_name_are_equal(tmp_path):
    path = write_card(tmp_path, "copy.toml", shipped_text("rram"))
    assert load_card(path) == load_card("rram")


BAD_CARDS = [
    # (edit of sno_gas text, expected field path in the message, expected rule words)
    (("k_fast_per_s = 2.778e-3", "k_fast_per_s = -0.01"), "sno.conditions.h2.k_fast_per_s", "> 0"),
    (("amp_fast = 0.20", "amp_fast = 1.5"), "sno.amp_fast", "in [0, 1]"),
    (("amp_fast = 0.20", 'amp_fast = "big"'), "sno.amp_fast", "must be a number"),
    (("amp_fast = 0.20", "amp_fsat = 0.20"), "sno.amp_fsat", "did you mean 'amp_fast'"),
    (("g_pristine_S = 1.0e-4", ""), "sno.g_pristine_S", "is required"),
    (('stimulus = "h2"', 'stimulus = "h3"'), "sno.stimulus", "must name a condition"),
    (('model = "sno"', 'model = "pcm"'), "card.model", "one of"),
    (
        ("[variability]", "[variability]\nstuck_on_fraction = 1.5"),
        "variability.stuck_on_fraction",
        "in [0, 1]",
    ),
    (("[variability]", "[variability]\nlevels = 1"), "variability.levels", ">= 2"),
    (
        ("[variability]", '[variability.spread."sno.conditions.h2.k_fats_per_s"]\nsigma = 0.1'),
        "variability.spread.sno.conditions.h2.k_fats_per_s",
        "did you mean",
    ),
    (
        ("[variability]", '[variability.spread."sno.g_pristine_S"]\nsigma = -1'),
        "variability.spread.sno.g_pristine_S.sigma",
        ">= 0",
    ),
    (("k_fast_per_s = 2.778e-3", "k_fast_per_s = nan"), "sno.conditions.h2.k_fast_per_s", "finite"),
]


@pytest.mark.parametrize("edit,field,rule", BAD_CARDS, ids=[b[1] for b in BAD_CARDS])
def test_bad_card_names_file_field_and_rule(tmp_path, edit, field, rule):
    old, new = edit
    text = shipped_text("sno_gas")
    assert old in text
    path = write_card(tmp_path, "bad.toml", text.replace(old, new, 1))
    with pytest.raises(CardError) as err:
        load_card(path)
    msg = str(err.value)
    assert msg.startswith("bad.toml: ")
    assert field in msg
    assert rule in msg


def test_rram_window_order_is_checked(tmp_path):
    text = shipped_text("rram").replace("g_min_S = 1.0e-6", "g_min_S = 2.0e-4")
    with pytest.raises(CardError, match=r"rram\.g_min_S g_min_S must be < g_max_S"):
        load_card(write_card(tmp_path, "r.toml", text))


def test_spin_binary_needs_two_positions(tmp_path):
    text = shipped_text("spin_dw").replace('mode = "domain_wall"', 'mode = "binary"')
    with pytest.raises(CardError, match=r"spin\.positions must be 2"):
        load_card(write_card(tmp_path, "s.toml", text))


def test_model_section_must_match_model(tmp_path):
    text = shipped_text("rram").replace('model = "rram"', 'model = "spin"')
    with pytest.raises(CardError, match=r"spin is required"):
        load_card(write_card(tmp_path, "m.toml", text))


def test_toml_syntax_error_is_a_card_error(tmp_path):
    with pytest.raises(CardError, match=r"x.toml: is not valid TOML"):
        load_card(write_card(tmp_path, "x.toml", "[card\nname = 1"))


def test_missing_card_lists_shipped_ones():
    with pytest.raises(CardError, match=r"shipped: .*rram"):
        load_card("no_such_card")


def test_cli_bad_card_exits_2_with_one_line(tmp_path, capsys):
    text = shipped_text("sno_gas").replace("k_slow_per_s = 4.630e-5", "k_slow_per_s = -1.0")
    path = write_card(tmp_path, "neg.toml", text)
    code = run_cli("device", "simulate", path, "--protocol", "h2:1min", "--out", tmp_path / "o")
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1
    assert "neg.toml" in err[0] and "sno.conditions.air.k_slow_per_s" in err[0]
    assert "> 0" in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "o").exists(), "no work may start before the card is validated"

"""The rule registry: named places in each rule's constant vector, and rule tables
checked through the one schema (field path, hint, range and unit in every message)."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from xbar.errors import ConfigError
from xbar.learning import asp, powerlaw, stdp
from xbar.learning.rules import (
    REGISTRY,
    RULE_CODES,
    RULE_NAMES,
    RULE_NONE,
    kernel_rule,
    rule_from_dict,
)
from xbar.learning.terms import NetworkTerms

NET = NetworkTerms(w_flat=0.123, v_th_rel_V=0.013)
MODULES = {"stdp": stdp, "powerlaw": powerlaw, "asp": asp}

# field -> its named place, for every float field of every rule
PLACES = {
    "stdp": {
        "tau_pre_s": stdp.RC_TAU_PRE,
        "tau_post1_s": stdp.RC_TAU_POST1,
        "tau_post2_s": stdp.RC_TAU_POST2,
        "eta_pre": stdp.RC_ETA_PRE,
        "eta_post": stdp.RC_ETA_POST,
        "w_max": stdp.RC_W_MAX,
    },
    "powerlaw": {
        "tau_pre_s": powerlaw.RC_TAU_PRE,
        "eta_post": powerlaw.RC_ETA_POST,
        "x_tar": powerlaw.RC_X_TAR,
        "mu": powerlaw.RC_MU,
        "w_max": powerlaw.RC_W_MAX,
    },
    "asp": {
        "tau_rec_s": asp.RC_TAU_REC,
        "eta0": asp.RC_ETA0,
        "offset": asp.RC_OFFSET,
        "k_const": asp.RC_K_CONST,
        "alpha": asp.RC_ALPHA,
        "tau_leak_s": asp.RC_TAU_LEAK,
        "post_eps": asp.RC_POST_EPS,
        "w_base": asp.RC_W_BASE,
        "w_max": asp.RC_W_MAX,
        "tau_recency_s": asp.RC_TAU_RECENCY,
    },
}


def _distinct_values(name):
    """Every float field of rule ``name`` set to its own in-range value (0.1, 0.2, ...)."""
    return {f: round(0.1 * (k + 1), 10) for k, f in enumerate(PLACES[name])}


@pytest.mark.parametrize("name", RULE_NAMES)
def test_named_places_cover_the_vector_once(name):
    mod = MODULES[name]
    places = {k: v for k, v in vars(mod).items() if k.startswith("RC_")}
    assert sorted(places.values()) == list(range(mod.N_RC))


@pytest.mark.parametrize("name", RULE_NAMES)
def test_constants_put_each_parameter_at_its_named_place(name):
    values = _distinct_values(name)
    if name == "asp":
        values["w_max"] = 2.0  # w_base (0.8) must not exceed it
    params = rule_from_dict(name, values, source="t.toml")
    code, rc = kernel_rule(params, NET)
    assert code == RULE_CODES[name] == REGISTRY[name].code
    assert rc.shape == (MODULES[name].N_RC,)
    for f, place in PLACES[name].items():
        assert rc[place] == values[f], f
    if name == "asp":
        assert rc[asp.RC_TAU_ACC] == 10.0 * values["tau_rec_s"]
        assert rc[asp.RC_TAU_POST] == 20.0 * values["tau_rec_s"]
        assert rc[asp.RC_V_TH_REL] == NET.v_th_rel_V
        # the defaults: recency "slow", significance "none", forget_theta true
        assert (rc[asp.RC_SLOW], rc[asp.RC_THETA_SIG], rc[asp.RC_FORGET_THETA]) == (1, 0, 1)


def test_asp_flags_and_baseline_from_the_network():
    rc = asp.asp_constants(
        asp.ASPParams(recency="post", significance="theta", forget_theta=False), NET
    )
    assert (rc[asp.RC_SLOW], rc[asp.RC_THETA_SIG], rc[asp.RC_FORGET_THETA]) == (0, 1, 0)
    assert rc[asp.RC_W_BASE] == NET.w_flat  # w_base absent: the flat weight


def test_no_rule_and_an_unregistered_one():
    code, rc = kernel_rule(None, NET)
    assert code == RULE_NONE and rc.shape == (1,)

    @dataclasses.dataclass(frozen=True)
    class Other:
        name = "other"

    with pytest.raises(ConfigError, match="unknown rule parameters Other"):
        kernel_rule(Other(), NET)


def test_rules_built_in_python_keep_working_and_are_checked_before_a_run():
    assert asp.ASPParams(tau_leak_s=10.0) == rule_from_dict("asp", {"tau_leak_s": 10})
    assert stdp.STDPParams(eta_pre=0.0).eta_pre == 0.0
    with pytest.raises(ConfigError, match=r"stdp\.tau_pre_s must be > 0 s"):
        kernel_rule(stdp.STDPParams(tau_pre_s=-1.0), NET)
    with pytest.raises(ConfigError, match=r"asp\.w_base must be <= w_max"):
        kernel_rule(asp.ASPParams(w_base=1.5), NET)


@pytest.mark.parametrize(
    ("name", "typo", "hint"),
    [
        ("stdp", "tau_pre", "tau_pre_s"),
        ("powerlaw", "x_tarr", "x_tar"),
        ("asp", "tau_leek_s", "tau_leak_s"),
    ],
)
def test_a_typo_in_a_rule_table_names_the_field_and_the_hint(name, typo, hint):
    doc = tomllib.loads(f"[{name}]\n{typo} = 0.5\n")
    with pytest.raises(ConfigError) as err:
        rule_from_dict(name, doc[name], source="/some/dir/run.toml")
    msg = str(err.value)
    assert msg.startswith(f"run.toml: {name}.{typo} unknown field")
    assert f"did you mean '{hint}'?" in msg
    assert err.value.field == f"{name}.{typo}"


@pytest.mark.parametrize(
    ("name", "field", "value", "rule"),
    [
        ("stdp", "tau_post2_s", "0.0", "> 0 s"),
        ("stdp", "eta_pre", "-1e-4", ">= 0"),
        ("powerlaw", "tau_pre_s", "-0.02", "> 0 s"),
        ("powerlaw", "mu", "-0.2", ">= 0"),
        ("asp", "offset", "1.5", "in [0, 1]"),
        ("asp", "tau_recency_s", "0", "> 0 s"),
        ("asp", "w_base", "-0.1", ">= 0"),
    ],
)
def test_an_out_of_range_value_names_the_range_and_the_unit(name, field, value, rule):
    doc = tomllib.loads(f"[{name}]\n{field} = {value}\n")
    with pytest.raises(ConfigError) as err:
        rule_from_dict(name, doc[name], source="run.toml")
    got = float(value)
    assert str(err.value) == f"run.toml: {name}.{field} must be {rule} (got {got!r})"
    assert err.value.field == f"{name}.{field}"


def test_asp_baseline_above_the_bound_names_both():
    doc = tomllib.loads("[asp]\nw_base = 0.9\nw_max = 0.5\n")
    with pytest.raises(
        ConfigError,
        match=r"run\.toml: asp\.w_base must be <= w_max = 0\.5 "
        r"\(got 0\.9\)",
    ):
        rule_from_dict("asp", doc["asp"], source="run.toml")


@pytest.mark.parametrize("name", RULE_NAMES)
def test_every_rule_field_is_documented_with_a_rule(name):
    for f in dataclasses.fields(REGISTRY[name].params):
        assert f.metadata.get("doc"), f"{name}.{f.name} has no doc"
        assert "rule" in f.metadata, f"{name}.{f.name} has no allowed range"
        if f.name.endswith("_s"):
            assert f.metadata["unit"] == "s", f"{name}.{f.name}"

"""The rule registry: each rule's constants come from its parameter record, its hooks are
registered, and rule tables are checked through the one schema (field path, hint, range and
unit in every message)."""

from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest

from xbar.errors import ConfigError
from xbar.learning import asp, hooks, powerlaw, stdp
from xbar.learning.rules import REGISTRY, RULE_NAMES, kernel_rule, rule_from_dict
from xbar.learning.terms import NetworkTerms

NET = NetworkTerms(w_flat=0.123, v_th_rel_V=0.013)
MODULES = {"stdp": stdp, "powerlaw": powerlaw, "asp": asp}


def _distinct_values(name):
    """Every float field of rule ``name`` set to its own in-range value (0.1, 0.2, ...)."""
    floats = [
        f.name
        for f in dataclasses.fields(REGISTRY[name].params)
        if f.type in ("float", "float | None")
    ]
    return {f: round(0.1 * (k + 1), 10) for k, f in enumerate(floats)}


@pytest.mark.parametrize("name", RULE_NAMES)
def test_constants_carry_each_parameter_under_its_own_name(name):
    values = _distinct_values(name)
    if name == "asp":
        values["w_max"] = 2.0  # w_base (0.8) must not exceed it
    params = rule_from_dict(name, values, source="t.toml")
    rc, traces = kernel_rule(params, NET)
    assert type(rc) is REGISTRY[name].constants_class
    for f, value in values.items():
        assert getattr(rc, f) == value, f
    assert all(type(v) in (float, bool, int) for v in rc)
    if name == "asp":
        assert rc.tau_acc_s == 10.0 * values["tau_rec_s"]
        assert rc.tau_post_s == 20.0 * values["tau_rec_s"]
        assert rc.v_th_rel_V == NET.v_th_rel_V
        # the defaults, the paper's: recency "post", significance "theta", no theta forgetting
        assert (rc.slow, rc.theta_significance, rc.forget_theta) == (False, True, False)
    t = traces(5, 3)
    assert all(isinstance(a, np.ndarray) and a.shape in ((5,), (3,)) for a in t)


@pytest.mark.parametrize("name", RULE_NAMES)
def test_every_rule_registers_its_pre_and_post_hooks(name):
    cls = REGISTRY[name].constants_class
    assert cls in hooks.on_pre.implementations and cls in hooks.on_post.implementations
    assert (cls in hooks.rest_leak.implementations) == (name == "asp")


def test_asp_flags_and_baseline_from_the_network():
    rc = asp.asp_constants(
        asp.ASPParams(recency="post", significance="theta", forget_theta=False), NET
    )
    assert (rc.slow, rc.theta_significance, rc.forget_theta) == (False, True, False)
    assert rc.w_base == NET.w_flat  # w_base absent: the flat weight
    assert hooks.decay_baseline(rc) == NET.w_flat


def test_an_int_given_for_a_float_is_a_float_in_compiled_code():
    rc = asp.asp_constants(asp.ASPParams(tau_leak_s=20), NET)
    assert type(rc.tau_leak_s) is float


def test_no_rule_and_an_unregistered_one():
    rc, traces = kernel_rule(None, NET)
    assert isinstance(rc, hooks.NoRule)
    assert not hooks.on_pre(rc, traces(4, 2), 0, 0, 1e-3, np.zeros(2))
    assert not hooks.has_decay_phase(rc)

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

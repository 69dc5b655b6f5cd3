"""ASP's presets: ``paper`` (Supplementary III as written, the default) and ``tuned``; keys
beside a preset override it; bad presets and other rules' keys exit 2 naming the field."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from xbar.cli import main
from xbar.errors import ConfigError
from xbar.experiments.config import config_from_dict
from xbar.learning import ASPParams
from xbar.learning.asp import PAPER_TAU_THETA_S, PAPER_THETA_PLUS_V
from xbar.learning.rules import rule_from_dict
from xbar.snn import Network, NetworkParams

DOC = {
    "experiment": {"rules": ["asp"]},
    "network": {"n_exc": 3},
    "tasks": [{"classes": [0], "count": 2}],
}


def _cfg(asp: dict):
    return config_from_dict({**DOC, "asp": asp}, source="run.toml")


def test_the_default_asp_is_the_papers():
    rule = ASPParams()
    assert rule == _cfg({}).rule_params["asp"] == ASPParams.from_preset("paper")
    assert (rule.preset, rule.recency, rule.significance) == ("paper", "post", "theta")
    assert rule.forget_theta is False and rule.homeostasis == "paper"
    assert rule.network_overrides() == {
        "theta_plus_V": PAPER_THETA_PLUS_V,
        "tau_theta_s": PAPER_TAU_THETA_S,
    }
    assert PAPER_THETA_PLUS_V == 0.1e-3 and PAPER_TAU_THETA_S == 1e8 * 1e-3


def test_tuned_is_the_earlier_defaults_and_keys_override_it():
    tuned = _cfg({"preset": "tuned"}).rule_params["asp"]
    assert (tuned.recency, tuned.significance, tuned.forget_theta) == ("slow", "none", True)
    assert tuned.homeostasis == "network" and tuned.network_overrides() == {}
    mixed = _cfg({"preset": "tuned", "recency": "post", "alpha": 0.25}).rule_params["asp"]
    assert (mixed.recency, mixed.alpha, mixed.significance) == ("post", 0.25, "none")
    assert mixed == ASPParams.from_preset("tuned", recency="post", alpha=0.25)
    # the values paper and tuned share (those the paper does not give) are the same
    paper = ASPParams()
    shared = [f.name for f in dataclasses.fields(ASPParams)]
    for name in ("tau_rec_s", "eta0", "offset", "k_const", "alpha", "tau_leak_s", "post_eps"):
        assert name in shared and getattr(paper, name) == getattr(tuned, name), name


def test_a_resolved_config_gives_back_the_same_rule():
    cfg = _cfg({"preset": "tuned", "alpha": 0.5})
    again = config_from_dict(cfg.to_dict(), source="config.toml")
    assert again.rule_params["asp"] == cfg.rule_params["asp"]


@pytest.mark.parametrize(
    ("asp", "message"),
    [
        ({"preset": "papr"}, "asp.preset must be one of 'paper', 'tuned' (got 'papr')"),
        ({"preset": "paper", "eta_pre": 0.1}, "asp.eta_pre is a key of [stdp], not of [asp]"),
        ({"preset": "tuned", "mu": 0.9}, "asp.mu is a key of [powerlaw], not of [asp]"),
        ({"homeostasis": "brain"}, "asp.homeostasis must be one of 'paper', 'network'"),
        ({"preset": 3}, "asp.preset"),
    ],
)
def test_bad_presets_name_the_field(asp, message):
    with pytest.raises(ConfigError, match=None) as err:
        _cfg(asp)
    assert message in str(err.value)


def test_a_bad_preset_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "run.toml"
    path.write_text(
        '[experiment]\nrules = ["asp"]\n[asp]\npreset = "papers"\n[[tasks]]\nclasses = [0]\n'
        "count = 2\n"
    )
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "asp.preset must be one of 'paper', 'tuned'" in err
    assert "did you mean 'paper'?" in err and not (tmp_path / "o").exists()


def test_other_rules_have_no_preset():
    with pytest.raises(ConfigError, match=r"stdp\.preset is a key of \[asp\], not of \[stdp\]"):
        rule_from_dict("stdp", {"preset": "paper"}, source="run.toml")


def test_the_paper_homeostasis_is_the_asp_networks_own():
    params = NetworkParams(n_exc=3)
    rng = np.random.default_rng(0)
    paper = Network(params, 64, 16.0, ASPParams(), rng=rng)
    assert (paper.params.theta_plus_V, paper.params.tau_theta_s) == (1e-4, 1e5)
    tuned = Network(params, 64, 16.0, ASPParams.from_preset("tuned"), rng=rng)
    assert (tuned.params.theta_plus_V, tuned.params.tau_theta_s) == (
        params.theta_plus_V,
        params.tau_theta_s,
    )
    # the threshold grows by the paper's 0.1 mV per spike
    from xbar.data import load_dataset

    ds = load_dataset("digits")
    paper.train(ds.images[:3], rng=np.random.default_rng(1))
    spikes = paper.state.theta / 1e-4
    assert spikes.sum() > 0
    np.testing.assert_allclose(spikes, np.round(spikes), atol=0.05)  # whole spikes, barely decayed


@pytest.mark.parametrize("values", ["tuned", 5, [("alpha", 0.5)]])
def test_a_rule_table_that_is_not_a_table_is_refused(values):
    with pytest.raises(ConfigError, match="asp must be a table"):
        rule_from_dict("asp", values, source="run.toml")

"""Each rule learns: on a two-class task its accuracy beats what chance could reach."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest
from scipy import stats

from xbar.experiments.config import config_from_dict
from xbar.experiments.sequential import run_experiment

TASK = """
[experiment]
name = "learns"
rules = ["RULE"]
seeds = [0]
[data]
source = "digits"
assign_per_class = 30
test_per_class = 30
[network]
n_exc = 6
[[tasks]]
classes = [0, 1]
count = 80
order = "shuffle"
"""


@pytest.mark.parametrize("rule", ["stdp", "powerlaw", "asp"])
def test_each_rule_beats_chance_on_two_digits(tmp_path, rule):
    cfg = config_from_dict(tomllib.loads(TASK.replace("RULE", rule)))
    cfg = dataclasses.replace(cfg, figures=False)
    (row,) = run_experiment(cfg, tmp_path, progress=False)
    n_test = 2 * 30  # the digits hold >= 34 test images of each class
    # a guessing readout scores Binomial(n, 1/2) / n: the bound it passes with p < 1e-4
    bound = stats.binom.ppf(1 - 1e-4, n_test, 0.5) / n_test
    assert row["acc_seen"] > bound, (rule, row["acc_seen"], bound)

"""A cheap version of benchmarks/asp_vs_stdp.py (the ASP-vs-STDP check on 5 seeds).

It runs the same script on one seed, a few images per task, and checks the
table and verdict it prints; the full check (5 seeds, digits and MNIST) is
``python benchmarks/asp_vs_stdp.py``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location("asp_vs_stdp",
                                                  REPO / "benchmarks" / "asp_vs_stdp.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_asp_vs_stdp_script_small(tmp_path, capsys):
    import tomllib

    from xbar.tomlwrite import dumps

    doc = tomllib.loads((REPO / "examples" / "sequential_digits.toml").read_text())
    for t in doc["tasks"]:
        t["count"] = 30
    cfg = tmp_path / "small.toml"
    cfg.write_text(dumps(doc))
    rc = _script().main(["--config", str(cfg), "--data", "digits", "--seeds", "0", "1"])
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[1].split() == ["seed", "powerlaw", "stdp", "asp", "asp-powerlaw", "asp-stdp"]
    # one row per seed whose margins are the differences of its accuracies
    for k in (0, 1):
        seed, pl, st, asp, d_pl, d_st = lines[2 + k].split()
        assert int(seed) == k
        assert float(d_pl) == pytest.approx(float(asp) - float(pl), abs=1.5e-3)
        assert float(d_st) == pytest.approx(float(asp) - float(st), abs=1.5e-3)
    # a paired summary and a verdict per baseline; the exit status agrees with the verdicts
    assert sum("mean margin asp-" in ln and "95% CI" in ln for ln in lines) == 2
    verdicts = [ln for ln in lines if " ASP beats " in ln]
    assert [v.split()[3] for v in verdicts] == ["powerlaw", "stdp"]
    assert rc == (0 if all(v.startswith("PASS") for v in verdicts) else 1)


def test_paired_summary_matches_a_hand_computed_interval():
    from scipy import stats

    margins = [0.1, 0.2, -0.05, 0.15]
    text = _script()._paired_summary(margins, "stdp")
    mean = sum(margins) / 4
    sd = (sum((m - mean) ** 2 for m in margins) / 3) ** 0.5
    half = stats.t.ppf(0.975, 3) * sd / 2
    assert f"{mean:+.3f}, 95% CI [{mean - half:+.3f}, {mean + half:+.3f}]" in text
    assert "wins 3, losses 1" in text and "p = 0.625" in text   # two-sided sign test, 3 of 4


def test_paired_summary_of_identical_margins_is_a_zero_width_interval():
    text = _script()._paired_summary([0.05, 0.05, 0.05], "powerlaw")
    assert "+0.050, 95% CI [+0.050, +0.050] over 3 seeds" in text
    assert "wins 3, losses 0" in text

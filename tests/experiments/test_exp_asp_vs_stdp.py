"""A cheap version of benchmarks/asp_vs_stdp.py (ASP against STDP and against itself without
its decay phase, on both readouts).

It runs the same script on three seeds, a few images per task, and checks the table and
verdicts it prints; the full check (40 seeds, digits and MNIST) is
``python benchmarks/asp_vs_stdp.py``.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _script():
    spec = importlib.util.spec_from_file_location(
        "asp_vs_stdp", REPO / "benchmarks" / "asp_vs_stdp.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_asp_vs_stdp_script_small(tmp_path, capsys):
    import csv
    import tomllib

    from xbar.tomlwrite import dumps

    doc = tomllib.loads((REPO / "examples" / "sequential_digits.toml").read_text())
    for t in doc["tasks"]:
        t["count"] = 30
    cfg = tmp_path / "small.toml"
    cfg.write_text(dumps(doc))
    table = tmp_path / "acc.csv"
    rc = _script().main(
        [
            "--config",
            str(cfg),
            "--data",
            "digits",
            "--seeds",
            "0",
            "1",
            "2",
            "--held-out-from",
            "2",
            "--workers",
            "1",
            "--csv",
            str(table),
        ]
    )
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[1].split() == ["seed", "asp", "asp_a0", "powerlaw", "stdp"]
    with open(table, newline="") as fh:
        acc = {
            (r["run"], int(r["seed"])): (float(r["acc_seen"]), float(r["acc_seen_cl"]))
            for r in csv.DictReader(fh)
        }
    assert len(acc) == 4 * 3
    # one row per seed, refitted/continual accuracies as in the table file
    for k in (0, 1, 2):
        cells = lines[2 + k].split()
        assert int(cells[0]) == k
        for name, cell in zip(["asp", "asp_a0", "powerlaw", "stdp"], cells[1:], strict=True):
            x, y = map(float, cell.split("/"))
            assert (x, y) == pytest.approx(acc[(name, k)], abs=6e-4)
    # the tuning seeds and the held-out seed are summarised apart, on both readouts
    i = lines.index("-- seeds 0-1")
    j = lines.index("-- seeds 2-2 (held out)")
    kinds = [ln.split(":")[0].strip() for ln in lines[i + 1 : j]]
    assert kinds == ["refit"] * 3 + ["cl"] * 3 + ["pattern"] * 4
    block = lines[i + 1 : j]
    # the pattern-class summary: 0-neurons after task 1 split into what they are after task 2
    for ln in block[6:]:
        held0 = float(ln.split("after task 1 ")[1].split()[0])
        to2 = float(ln.split("after task 2 ")[1].split()[0])
        still0 = float(ln.split("are 2s, ")[1].split()[0])
        assert to2 + still0 <= held0 + 1e-9
    m = [acc[("asp", s)][1] - acc[("asp_a0", s)][1] for s in (0, 1)]
    assert f"mean margin asp-asp_a0 {sum(m) / 2:+.3f}" in block[5]
    verdicts = [ln for ln in lines if ln.startswith(("PASS", "FAIL"))]
    assert len(verdicts) == 1  # one seed held out: no interval, no verdict
    assert rc == (0 if verdicts[0].startswith("PASS") else 1)


def test_paired_summary_matches_a_hand_computed_interval():
    from scipy import stats

    margins = [0.1, 0.2, -0.05, 0.15]
    text = _script()._paired_summary(margins, "stdp")
    mean = sum(margins) / 4
    sd = (sum((m - mean) ** 2 for m in margins) / 3) ** 0.5
    half = stats.t.ppf(0.975, 3) * sd / 2
    assert f"{mean:+.3f}, 95% CI [{mean - half:+.3f}, {mean + half:+.3f}]" in text
    assert "wins 3, losses 1" in text and "p = 0.625" in text  # two-sided sign test, 3 of 4


def test_paired_summary_of_identical_margins_is_a_zero_width_interval():
    text = _script()._paired_summary([0.05, 0.05, 0.05], "powerlaw")
    assert "+0.050, 95% CI [+0.050, +0.050] over 3 seeds" in text
    assert "wins 3, losses 0" in text

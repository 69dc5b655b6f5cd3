"""Does ASP beat STDP on acc_seen after the last task, seed by seed?

    python benchmarks/asp_vs_stdp.py [--config examples/sequential_digits.toml]
        [--data digits] [--data mnist:../shared/data/mnist] [--seeds 0 1 2 3 4]
        [--set asp.tau_leak_s=1000 ...] [--baseline powerlaw] [--baseline stdp]

Runs the config (figures off) for each data set and seed with ASP and each
baseline rule (default: the power-law STDP that the paper's Methods name as
its STDP, and Diehl & Cook's trace STDP) and prints acc_seen after the last
task per seed, the margins, the mean margin with its 95% confidence interval
(paired t over the seeds), the two-sided sign-test p-value of the wins, and a
verdict line per data set and baseline.  Exit status 0 if ASP wins on every
seed of every data set against every baseline, 1 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from xbar.experiments.config import load_config  # noqa: E402
from xbar.experiments.sequential import run_experiment  # noqa: E402


def _apply(cfg, sets):
    rp = dict(cfg.rule_params)
    net = cfg.network
    for s in sets:
        key, _, val = s.partition("=")
        table, _, field = key.partition(".")
        v = None if val == "none" else float(val)
        if table == "network":
            net = dataclasses.replace(net, **{field: int(v) if field == "n_exc" else v})
        else:
            rp[table] = dataclasses.replace(rp[table], **{field: v})
    return dataclasses.replace(cfg, rule_params=rp, network=net)


def _paired_summary(margins: list[float], baseline: str = "stdp") -> str:
    """Mean margin, its 95% paired-t interval and the sign test of the wins (ties dropped)."""
    import numpy as np
    from scipy import stats

    d = np.asarray(margins, dtype=float)
    n = d.size
    mean = float(d.mean())
    if n > 1:
        half = float(stats.t.ppf(0.975, n - 1) * d.std(ddof=1) / np.sqrt(n))  # 0 if all equal
    else:
        half = float("nan")                                                  # one seed: none
    won, lost = int((d > 0).sum()), int((d < 0).sum())
    p = stats.binomtest(won, won + lost).pvalue if won + lost else float("nan")
    return (f"mean margin asp-{baseline} {mean:+.3f}, "
            f"95% CI [{mean - half:+.3f}, {mean + half:+.3f}] over {n} seeds; "
            f"wins {won}, losses {lost}, sign test p = {p:.3g}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", type=Path, default=REPO / "examples" / "sequential_digits.toml")
    ap.add_argument("--data", action="append", default=None)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.FIELD=VALUE")
    ap.add_argument("--baseline", action="append", choices=("stdp", "powerlaw"), default=None,
                    help="rule(s) ASP is compared with (default both; the paper's Methods name "
                         "the power-law rule as its STDP)")
    a = ap.parse_args(argv)
    baselines = tuple(dict.fromkeys(a.baseline or ["powerlaw", "stdp"]))
    datas = a.data or ["digits", "mnist:" + str(REPO.parent / "shared" / "data" / "mnist")]
    base = _apply(load_config(a.config), a.set)
    all_ok = True
    verdicts = []
    for data in datas:
        cfg = dataclasses.replace(base.with_overrides(data=data, rules=baselines + ("asp",)),
                                  seeds=tuple(a.seeds), figures=False)
        with tempfile.TemporaryDirectory() as tmp:
            rows = run_experiment(cfg, tmp, progress=False)
        last = len(cfg.tasks) - 1
        acc = {(r["rule"], r["seed"]): r["acc_seen"] for r in rows if r["task"] == last}
        print(f"{cfg.name} on {data}: acc_seen after task {last}")
        print("seed " + " ".join(f"{r:>8}" for r in baselines + ("asp",))
              + " " + " ".join(f"asp-{b:<8}" for b in baselines))
        for s in a.seeds:
            print(f"{s:>4} " + " ".join(f"{acc[(r, s)]:8.3f}" for r in baselines + ("asp",)) + " "
                  + " ".join(f"{acc[('asp', s)] - acc[(b, s)]:+12.3f}" for b in baselines))
        ma = sum(acc[("asp", s)] for s in a.seeds) / len(a.seeds)
        for b in baselines:
            margins = [acc[("asp", s)] - acc[(b, s)] for s in a.seeds]
            wins = sum(d > 0 for d in margins)
            mb = sum(acc[(b, s)] for s in a.seeds) / len(a.seeds)
            print(_paired_summary(margins, b))
            ok = wins == len(a.seeds)
            all_ok &= ok
            verdicts.append(f"{'PASS' if ok else 'FAIL'}: ASP beats {b} on {wins}/{len(a.seeds)} "
                            f"seeds (mean {b} {mb:.3f}, asp {ma:.3f}) on {data}")
        print()
    print("\n".join(verdicts))
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())

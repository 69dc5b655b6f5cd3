"""What ASP's learning and forgetting are worth, seed by seed, on both readouts.

    python benchmarks/asp_vs_stdp.py [--config examples/sequential_digits.toml]
        [--data digits] [--data mnist:../shared/data/mnist] [--seeds 0 1 ... 39]
        [--held-out-from 20] [--set asp.tau_leak_s=1000 ...] [--workers 2] [--csv FILE]

Runs the config (figures off) on each data set and seed with ASP, with ASP
without its decay phase (``alpha = 0``), with the power-law STDP of the paper's
Supplementary III and with Diehl & Cook's trace STDP, and prints ``acc_seen``
after the last task on the refitted readout (labels from every seen class's
images, Diehl & Cook's) and on the continual-learning readout (``acc_seen_cl``:
no task's images after it ended), then the paired margins ASP - power law,
ASP - trace STDP and ASP - ASP(alpha=0) with their 95 % confidence intervals
(paired t over the seeds) and sign tests, separately for the seeds below
``--held-out-from`` (where defaults are chosen) and the held-out seeds from it.
Exit status 0 when, on every data set and seed group, the decay phase's
contribution has a CI above zero on the continual-learning readout and ASP's
lead over power-law STDP has a CI above zero on the refitted readout; 1 otherwise.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from xbar.experiments.config import config_from_dict  # noqa: E402
from xbar.experiments.sequential import run_experiment  # noqa: E402

#: run name -> (rule, overrides of that rule's parameters)
RUNS = {
    "asp": ("asp", {}),
    "asp_a0": ("asp", {"alpha": 0.0}),
    "powerlaw": ("powerlaw", {}),
    "stdp": ("stdp", {}),
}
COMPARISONS = (("asp", "powerlaw"), ("asp", "stdp"), ("asp", "asp_a0"))
READOUTS = (("refit", "acc_seen"), ("cl", "acc_seen_cl"))


def _value(text: str):
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    if low == "none":
        return None
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _apply(path: Path, sets):
    """The config at ``path`` with each ``TABLE.FIELD=VALUE`` of ``sets`` written into its
    document before it is validated (so ``asp.preset=tuned`` brings the preset's values)."""
    from xbar.tomlread import read_toml

    doc = read_toml(path)
    for s in sets:
        key, _, val = s.partition("=")
        table, _, field = key.partition(".")
        doc.setdefault(table, {})[field] = _value(val)
    return config_from_dict(doc, source=str(path), base_dir=path.parent)


def _run(job):
    """One (data set, run, seeds) job: ``{(run, seed): (acc_seen, acc_seen_cl)}`` and the
    rows of its ``neurons.csv`` (``rule`` set to the run's name)."""
    import pandas as pd

    base, data, name, seeds = job
    rule, over = RUNS[name]
    cfg = base.with_overrides(data=data, rules=(rule,))
    rp = dict(cfg.rule_params)
    if over:
        rp[rule] = dataclasses.replace(rp[rule], **over)
    cfg = dataclasses.replace(cfg, rule_params=rp, seeds=tuple(seeds), figures=False)
    with tempfile.TemporaryDirectory() as tmp:
        rows = run_experiment(cfg, tmp, progress=False)
        neurons = pd.read_csv(Path(tmp) / "neurons.csv").assign(rule=name)
    last = len(cfg.tasks) - 1
    return (
        data,
        {(name, r["seed"]): (r["acc_seen"], r["acc_seen_cl"]) for r in rows if r["task"] == last},
        neurons,
    )


def _paired(margins: list[float]) -> tuple[float, float, float]:
    """Mean and 95 % paired-t interval of the margins."""
    from xbar.sweeps.report import mean_ci

    mean, half, _ = mean_ci(margins)
    return mean, mean - half, mean + half


def _paired_summary(margins: list[float], baseline: str = "stdp", name: str = "asp") -> str:
    """Mean margin, its 95% paired-t interval and the sign test of the wins (ties dropped)."""
    from scipy import stats

    mean, lo, hi = _paired(margins)
    won, lost = sum(d > 0 for d in margins), sum(d < 0 for d in margins)
    p = stats.binomtest(won, won + lost).pvalue if won + lost else float("nan")
    return (
        f"mean margin {name}-{baseline} {mean:+.3f}, "
        f"95% CI [{lo:+.3f}, {hi:+.3f}] over {len(margins)} seeds; "
        f"wins {won}, losses {lost}, sign test p = {p:.3g}"
    )


def _fig3_summary(neurons, cfg) -> str:
    """Per run: how the pattern classes of the first two tasks fare over the last task
    change (neurons per seed, mean over the seeds), from the neurons' pattern classes."""
    from xbar.experiments.retention import transition_table

    if len(cfg.tasks) < 3:
        return ""
    k1, k2 = len(cfg.tasks) - 2, len(cfg.tasks) - 1
    (c0,), (c1,), (c2,) = (tuple(t.classes)[:1] for t in cfg.tasks[-3:])
    table = transition_table(neurons)
    out = []
    for name in RUNS:
        t = table[(table.rule == name) & (table.from_task == k1) & (table.to_task == k2)]
        if t.empty:
            continue
        m = {(r.from_class, r.to_class): r.mean_count for r in t.itertuples()}
        held = {c: sum(v for (a, _), v in m.items() if a == c) for c in (c0, c1)}
        out.append(
            f"{'pattern':>5}: {name}: after task {k1} {held[c0]:.2f} {c0}-neurons and "
            f"{held[c1]:.2f} {c1}-neurons; after task {k2} {m.get((c0, c2), 0.0):.2f} "
            f"of the {c0}s are {c2}s, {m.get((c0, c0), 0.0):.2f} still {c0}s; "
            f"{m.get((c1, c1), 0.0):.2f} of the {c1}s still {c1}s, "
            f"{m.get((c1, c2), 0.0):.2f} {c2}s"
        )
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", type=Path, default=REPO / "examples" / "sequential_digits.toml")
    ap.add_argument(
        "--data",
        action="append",
        default=None,
        help="data set (repeatable; default: digits and ../shared's MNIST)",
    )
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(40)))
    ap.add_argument(
        "--held-out-from",
        type=int,
        default=20,
        help="seeds from this one on are reported apart, as held out (default 20)",
    )
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.FIELD=VALUE")
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--csv", type=Path, default=None, help="write every accuracy to this file")
    a = ap.parse_args(argv)
    datas = a.data or ["digits", "mnist:" + str(REPO.parent / "shared" / "data" / "mnist")]
    base = _apply(a.config, a.set)
    chunk = max(1, len(a.seeds) // max(1, a.workers))
    jobs = [
        (base, d, name, a.seeds[i : i + chunk])
        for d in datas
        for name in RUNS
        for i in range(0, len(a.seeds), chunk)
    ]
    import pandas as pd

    acc: dict[str, dict] = {d: {} for d in datas}
    neurons: dict[str, list] = {d: [] for d in datas}
    if a.workers > 1:
        with ProcessPoolExecutor(a.workers) as ex:
            results = list(ex.map(_run, jobs))
    else:
        results = [_run(j) for j in jobs]
    for d, res, nb in results:
        acc[d].update(res)
        neurons[d].append(nb)
    if a.csv is not None:
        with open(a.csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["data", "run", "seed", "acc_seen", "acc_seen_cl"])
            for d in datas:
                for (name, s), (x, y) in sorted(
                    acc[d].items(), key=lambda kv: (kv[0][1], kv[0][0])
                ):
                    w.writerow([d, name, s, x, y])
    groups = [
        ("seeds " + f"{min(g)}-{max(g)}" + (" (held out)" if g[0] >= a.held_out_from else ""), g)
        for g in (
            [s for s in a.seeds if s < a.held_out_from],
            [s for s in a.seeds if s >= a.held_out_from],
        )
        if g
    ]
    ok_all = True
    verdicts = []
    for d in datas:
        A = acc[d]
        print(
            f"{base.name} on {d}: acc_seen after the last task (refitted readout / "
            "continual-learning readout)"
        )
        print("seed " + " ".join(f"{n:>15}" for n in RUNS))
        for s in a.seeds:
            print(
                f"{s:>4} "
                + " ".join(f"{f'{A[(n, s)][0]:.3f}/{A[(n, s)][1]:.3f}':>15}" for n in RUNS)
            )
        for label, seeds in groups:
            print(f"-- {label}")
            for k, (readout, _) in enumerate(READOUTS):
                for x, y in COMPARISONS:
                    m = [A[(x, s)][k] - A[(y, s)][k] for s in seeds]
                    print(f"{readout:>5}: " + _paired_summary(m, y, x))
            nb = pd.concat(neurons[d])
            print(_fig3_summary(nb[nb.seed.isin(seeds)], base))
            if len(seeds) > 1:
                _, lo_decay, _ = _paired([A[("asp", s)][1] - A[("asp_a0", s)][1] for s in seeds])
                _, lo_pl, _ = _paired([A[("asp", s)][0] - A[("powerlaw", s)][0] for s in seeds])
                ok = lo_decay > 0 and lo_pl > 0
                ok_all &= ok
                verdicts.append(
                    f"{'PASS' if ok else 'FAIL'}: {d}, {label}: decay phase on the continual-"
                    f"learning readout CI lower end {lo_decay:+.3f}, ASP - power law on the "
                    f"refitted readout CI lower end {lo_pl:+.3f} (both must be > 0)"
                )
        print()
    print("\n".join(verdicts))
    return 0 if ok_all else 1


if __name__ == "__main__":
    sys.exit(main())

"""``xbar run CONFIG --out DIR``: run an experiment config (continual learning with STDP/ASP)."""

from __future__ import annotations

import argparse
import difflib
import sys
import time
from pathlib import Path

import numpy as np

from xbar.commands.argtypes import non_negative_int
from xbar.errors import ConfigError
from xbar.learning.rules import RULE_NAMES


def _rules(text: str) -> tuple[str, ...]:
    rules = tuple(r.strip() for r in text.split(",") if r.strip())
    if not rules:
        raise argparse.ArgumentTypeError("give at least one rule, e.g. 'stdp,asp'")
    return rules


def _label(row: dict) -> str:
    """A row's rule, with its synapses when the run has device synapses."""
    kind = row.get("synapses", "")
    return f"{row['rule']}/{kind}" if kind else row["rule"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``run`` to the ``xbar`` parser."""
    p = subparsers.add_parser(
        "run",
        help="run an experiment config (SNN training and continual-learning metrics)",
        description="Train the spiking network of CONFIG task after task with each rule and "
        "seed; write DIR/metrics.csv (a row per rule, seed and task, as each task "
        "finishes), DIR/weights_<rule>_task<k>.png and DIR/config.toml.",
    )
    p.add_argument(
        "config",
        type=Path,
        metavar="CONFIG",
        help="experiment TOML, e.g. examples/sequential_digits.toml",
    )
    p.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    p.add_argument(
        "--data",
        metavar="SPEC",
        help="data set: 'digits' (embedded) or 'mnist:DIR' (IDX files); overrides [data].source",
    )
    p.add_argument("--seed", type=non_negative_int, metavar="S", help="run this one seed only")
    p.add_argument(
        "--rules",
        type=_rules,
        metavar="R1,R2",
        help=f"comma-separated rules ({', '.join(RULE_NAMES)}); overrides [experiment].rules",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the (rule, seed) runs already complete in DIR/metrics.csv",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="remove an earlier run's results from DIR first (without --resume or --overwrite "
        "a folder holding a run is refused)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)


def _all_rows(cfg, out) -> list[dict]:
    """Every row of ``OUT/metrics.csv``, numbers as numbers."""
    from xbar.experiments.sequential import metric_columns, read_metrics

    rows = read_metrics(out / "metrics.csv", metric_columns(cfg), len(cfg.tasks))
    for r in rows:
        for k, v in r.items():
            if k in ("seed", "task"):
                r[k] = int(v)
            elif k not in ("rule", "synapses", "classes_seen") and v != "":
                try:
                    r[k] = float(v)
                except ValueError:
                    pass
    return rows


def read_transitions(out):
    """``OUT/transitions.csv`` as a table, or ``None`` when the run wrote none."""
    import pandas as pd

    path = out / "transitions.csv"
    return pd.read_csv(path) if path.is_file() else None


def cmd_run(args: argparse.Namespace) -> int:
    """Handler of ``xbar run``."""
    from xbar.experiments.config import load_config
    from xbar.experiments.retention import format_transitions
    from xbar.experiments.sequential import run_experiment

    cfg = load_config(args.config)
    if args.rules:
        for r in args.rules:
            if r not in RULE_NAMES:
                hint = difflib.get_close_matches(r, RULE_NAMES, n=1)
                raise ConfigError(
                    f"unknown rule {r!r}; choose from {', '.join(RULE_NAMES)}"
                    + (f" (did you mean {hint[0]!r}?)" if hint else ""),
                    source="--rules",
                    value=r,
                )
    cfg = cfg.with_overrides(data=args.data, seed=args.seed, rules=args.rules)
    print(
        f"{cfg.name}: rules {','.join(cfg.rules)}, seeds {' '.join(map(str, cfg.seeds))}, "
        f"{len(cfg.tasks)} tasks, data {cfg.data} -> {args.out}",
        flush=True,
    )
    t0 = time.perf_counter()
    run_experiment(
        cfg,
        args.out,
        resume=args.resume,
        overwrite=args.overwrite,
        progress=not args.no_progress and sys.stderr.isatty(),
    )
    rows = _all_rows(cfg, args.out)   # every row of the run, a resume's kept ones too
    last = len(cfg.tasks) - 1
    device = cfg.synapses is not None
    name_w = max([9] + [len(_label(r)) + 1 for r in rows])
    print(
        f"{'rule':<{name_w}}{'seed':>5}  {'acc_seen':>8}  {'acc_latest':>10}  {'forgetting':>10}  "
        f"{'acc_seen_cl':>11}  per class" + ("   pulses/image  energy/image" if device else "")
    )
    counts = {k: t.count for k, t in enumerate(cfg.tasks)}
    for r in rows:
        if r["task"] == last:
            per = " ".join(f"{c}:{r[f'acc_{c}']:.2f}" for c in sorted(cfg.classes))
            line = (
                f"{_label(r):<{name_w}}{r['seed']:>5}  {r['acc_seen']:>8.3f}  "
                f"{r['acc_latest']:>10.3f}  {r['forgetting']:>10.3f}  {r['acc_seen_cl']:>11.3f}  "
                f"{per}"
            )
            if device and r.get("pulses_program", "") != "":
                group = [
                    x
                    for x in rows
                    if (x["rule"], x["seed"], x.get("synapses"))
                    == (r["rule"], r["seed"], r.get("synapses"))
                ]
                n_img = sum(counts[x["task"]] for x in group)
                pulses = sum(x["pulses_program"] + x["pulses_decay"] for x in group)
                energy = sum(float(x["e_program_J"]) + float(x["e_read_J"]) for x in group)
                line += f"   {pulses / n_img:12.0f}  {energy / n_img:10.3g} J"
            print(line)
    labels = list(dict.fromkeys(_label(r) for r in rows))
    for lab in labels:
        vals = [r["acc_seen"] for r in rows if _label(r) == lab and r["task"] == last]
        cl = [r["acc_seen_cl"] for r in rows if _label(r) == lab and r["task"] == last]
        if vals:
            print(
                f"mean acc_seen after the last task: {lab} {np.mean(vals):.3f} "
                f"(min {np.min(vals):.3f}, {len(vals)} seeds); continual-learning readout "
                f"{np.mean(cl):.3f}"
            )
    table = read_transitions(args.out)
    if table is not None and len(table):
        print(format_transitions(table))
    print(f"wrote {args.out / 'metrics.csv'} ({time.perf_counter() - t0:.1f} s)")
    return 0

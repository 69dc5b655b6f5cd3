"""``xbar run CONFIG --out DIR``: run an experiment config (continual learning with STDP/ASP)."""

from __future__ import annotations

import argparse
import sys
import textwrap
import time
from pathlib import Path

import numpy as np

from xbar.commands.argtypes import DefaultsFormatter, add_out, non_negative_int
from xbar.learning.rules import RULE_NAMES, rule_from_dict

#: What the columns ``xbar run`` prints and writes mean (the help's epilog).
METRICS_HELP = """\
metrics (DIR/metrics.csv holds a row per rule, seed and task; the summary
printed at the end shows the last task's):
  acc_seen       fraction of the test images of every class seen so far
                 classified right; the neurons' labels are assigned again
                 after each task from training images of all those classes
  acc_seen after task 0
                 only task 0's classes are seen yet; with one class per task
                 every answered image gets that class, so it is 1 unless no
                 labelled neuron answers: it says that the network responds,
                 not what it learnt
  acc_latest     the same on the test images of the latest task's classes
                 only
  forgetting     mean over the classes seen before this task of (best
                 accuracy on the class after an earlier task - accuracy now);
                 0 after task 0, negative when a class got better
  acc_seen_cl    acc_seen with the continual-learning readout: each neuron's
                 label is given at the end of a task from that task's
                 training images only and kept, so no finished task's images
                 are shown again
  forgetting_cl  forgetting on the continual-learning readout
  acc_<c>, acc_cl_<c>
                 per class, on the two readouts (empty before class c is
                 seen)
  n_pattern_<c>  neurons whose weight map looks most like class c's mean
                 image
  pulses/image, energy/image (device runs)
                 programming and decay pulses, and programming and read
                 energy, per training image of the whole run
"""


class _RunHelp(DefaultsFormatter):
    """States defaults like every ``xbar`` command; keeps the lines of a text that has them
    (the metrics epilog) and wraps the others."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if "\n" not in text:
            return super()._fill_text(text, width, indent)
        return textwrap.indent(text, indent)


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
        "seed; write DIR/metrics.csv (a row per rule, seed and task, as each task finishes), "
        "DIR/neurons.csv, DIR/transitions.csv, the first seed's DIR/weights_<rule>_task<k>.png "
        "and the run record DIR/config.toml and DIR/run.json; then print the last task's "
        "metrics.",
        epilog=METRICS_HELP,
        formatter_class=_RunHelp,
    )
    p.add_argument(
        "config",
        type=Path,
        metavar="CONFIG",
        help="experiment TOML, e.g. examples/sequential_digits.toml, or a run's DIR/config.toml",
    )
    add_out(p)
    p.add_argument(
        "--data",
        metavar="SPEC",
        help="data set: 'digits' (embedded 8x8 digits) or 'mnist:DIR' (IDX files in DIR) "
        "(default: CONFIG's [data].source, itself 'digits' when not given)",
    )
    p.add_argument(
        "--seed",
        type=non_negative_int,
        metavar="SEED",
        help="run this one seed only, an integer >= 0 (default: every seed of "
        "CONFIG's [experiment].seeds)",
    )
    p.add_argument(
        "--rules",
        type=_rules,
        metavar="RULES",
        help=f"comma-separated learning rules, of {', '.join(RULE_NAMES)}, e.g. 'stdp,asp' "
        "(default: CONFIG's [experiment].rules)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the (rule, seed) runs already complete in DIR/metrics.csv and run the "
        "others; the earlier run's config must be CONFIG's, seeds and rules aside (default: "
        "off)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="remove an earlier run's results from DIR first (default: off; without --resume "
        "or --overwrite a folder holding a run is refused)",
    )
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress bar (default: a bar on stderr when it is a terminal)",
    )
    p.set_defaults(func=cmd_run)


def _all_rows(cfg, out) -> list[dict]:
    """Every row of ``OUT/metrics.csv``, numbers as numbers."""
    from xbar.experiments.results import metric_columns, read_metrics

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
    for r in args.rules or ():
        rule_from_dict(r, source="--rules")  # an unknown name: ConfigError with a close match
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
        argv=getattr(args, "argv", None),
    )
    rows = _all_rows(cfg, args.out)  # every row of the run, a resume's kept ones too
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

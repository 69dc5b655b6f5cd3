"""What device synapses cost (or gain) in the Fig. 3 experiment, over many seeds.

    python benchmarks/device_accuracy.py [--seeds 0-19] [--seeds 20-39] [--workers 2]
        [--data digits] [--out results/device_accuracy.csv]

Runs ``examples/sequential_digits.toml`` (9 neurons, digits 0, 1, 2 one after another;
figures and pulse records off) for every rule and seed on these synapses:

* ``ideal`` -- floating-point weights;
* ``ideal_w0`` -- the same with ASP's decay toward ``w = 0`` (``[asp] w_base = 0``; the paper's
  Eq. 5), the target a device's leak pulses take its cells to;
* ``sno`` -- ``sno_synapse`` cells, ideal read, noiseless card, open-loop programming
  (``examples/sequential_digits_sno.toml``);
* ``sno_commanded`` -- the same with ``decay = "commanded"`` (every weight shrunk by exactly
  ``exp(-lambda)`` toward the rule's baseline: the idealisation leak pulses replace);
* ``rram``, ``spin`` -- ``examples/sequential_digits_rram.toml``, ``..._spin.toml``;
* ``sno_variable`` -- the variable card (spread, cycle and read noise, stuck cells) with an
  ideal read: the cost of variability alone;
* ``sno_wires`` -- the noiseless card read by nodal analysis with 2.5 ohm wires: the cost of
  wire resistance alone;
* ``sno_variable_wires`` -- both (``examples/sequential_digits_sno_variable.toml``);
* ``sno_gain`` -- ``sno`` with the column normalisation as each column's digital gain
  (``normalise = "gain"``) in place of reprogramming the cells;
* ``sno_wires_calibrated`` -- ``sno_wires`` with each column's read calibrated once
  (``calibrate = "once"``);
* ``<kind>_oracle`` -- ``rram``, ``spin``, ``sno_variable`` and ``sno_variable_wires``
  programmed by the oracle controller (each cell's hidden state: an upper bound) in place of
  the model controller (the nominal card and the pulses applied).

and prints, per seed set, the mean ``acc_seen`` after the last task and paired comparisons
(mean difference, 95 % paired-t confidence interval, wins/losses): each device against ideal
synapses with the same rule (and, for ASP, against ``ideal_w0``, the same leak target), ASP
against power-law STDP on each device, and the variable and wired SNO arrays against the
noiseless SNO array. Every row goes to ``--out`` (CSV: ``synapses,rule,seed,acc_seen``) as it
finishes; a rerun with the same ``--out`` skips the rows already there.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

EXAMPLES = REPO / "examples"
RULES = ("stdp", "powerlaw", "asp")
VARIABLE_CARD = str(EXAMPLES / "devices" / "sno_synapse_variable.toml")
WIRES = {
    "read": "nodal",
    "r_wire_row": 2.5,
    "r_wire_col": 2.5,
    "r_driver": 1.0,
    "r_sense": 1.0,
    "refresh": "image",
}
SYNAPSES: dict[str, tuple[str, dict]] = {
    "ideal": ("sequential_digits.toml", {}),
    "ideal_w0": ("sequential_digits.toml", {}),
    "sno": ("sequential_digits_sno.toml", {}),
    "sno_commanded": ("sequential_digits_sno.toml", {"decay": "commanded"}),
    "rram": ("sequential_digits_rram.toml", {}),
    "spin": ("sequential_digits_spin.toml", {}),
    "sno_variable": ("sequential_digits_sno.toml", {"card": VARIABLE_CARD}),
    "sno_wires": ("sequential_digits_sno.toml", WIRES),
    "sno_gain": ("sequential_digits_sno.toml", {"normalise": "gain"}),
    "sno_wires_calibrated": ("sequential_digits_sno.toml", {**WIRES, "calibrate": "once"}),
    "sno_variable_wires": ("sequential_digits_sno_variable.toml", {}),
}
#: Changes to the rules' tables, per kind.
RULE_CHANGES: dict[str, dict] = {"ideal_w0": {"asp": {"w_base": 0.0}}}
#: The same arrays programmed by the oracle controller (it reads each cell's hidden state: an
#: upper bound) instead of the model controller of the configs.
ORACLE = {"controller": "oracle"}
for _kind in ("rram", "spin", "sno_variable", "sno_variable_wires"):
    _name, _changes = SYNAPSES[_kind]
    SYNAPSES[f"{_kind}_oracle"] = (_name, {**_changes, **ORACLE})


def _config(kind: str, rule: str, seed: int, data: str, count: int | None = None):
    from xbar.experiments.config import config_from_dict, load_config

    name, changes = SYNAPSES[kind]
    cfg = load_config(EXAMPLES / name).with_overrides(data=data, seed=seed, rules=(rule,))
    cfg = dataclasses.replace(cfg, figures=False)
    if count is not None:
        cfg = dataclasses.replace(
            cfg, tasks=tuple(dataclasses.replace(t, count=count) for t in cfg.tasks)
        )
    if cfg.synapses is not None or kind in RULE_CHANGES:
        doc = cfg.to_dict()
        if cfg.synapses is not None:
            table = cfg.synapses.to_dict()
            table.update(changes, record_pulses=False, compare_ideal=False)
            doc["synapses"] = table
        for section, values in RULE_CHANGES.get(kind, {}).items():
            doc.setdefault(section, {}).update(values)
        cfg = config_from_dict(doc, source=str(EXAMPLES / name), base_dir=EXAMPLES)
    return cfg


def run_one(job: tuple) -> tuple[str, str, int, float]:
    """acc_seen after the last task of one (synapses, rule, seed, data, count)."""
    from xbar.experiments.sequential import run_experiment

    kind, rule, seed, data, count = job
    cfg = _config(kind, rule, seed, data, count)
    with tempfile.TemporaryDirectory() as tmp:
        rows = run_experiment(cfg, tmp, progress=False)
    last = max(int(r["task"]) for r in rows)
    return kind, rule, seed, float([r for r in rows if int(r["task"]) == last][0]["acc_seen"])


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi) + 1)) if hi else [int(lo)]


def paired(a: np.ndarray, b: np.ndarray) -> str:
    """Mean of ``a - b`` with its 95 % paired-t interval and the wins / losses."""
    from xbar.sweeps.report import mean_ci

    d = np.asarray(a) - np.asarray(b)
    m, half, _ = mean_ci(d)
    return (
        f"{m:+.3f} [{m - half:+.3f}, {m + half:+.3f}], wins {int((d > 0).sum())}, "
        f"losses {int((d < 0).sum())}"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--seeds",
        action="append",
        type=_seeds,
        default=None,
        help="a seed set, e.g. 0-19 (repeatable; default 0-19 and 20-39)",
    )
    ap.add_argument("--synapses", nargs="+", default=list(SYNAPSES), choices=list(SYNAPSES))
    ap.add_argument("--rules", nargs="+", default=list(RULES), choices=list(RULES))
    ap.add_argument("--data", default="digits")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument(
        "--count",
        type=int,
        default=None,
        help="images per task (default: the config's 140; for a quick look)",
    )
    ap.add_argument("--out", type=Path, default=REPO / "results" / "device_accuracy.csv")
    a = ap.parse_args(argv)
    seed_sets = a.seeds or [_seeds("0-19"), _seeds("20-39")]
    all_seeds = sorted({s for ss in seed_sets for s in ss})
    a.out.parent.mkdir(parents=True, exist_ok=True)
    done: dict[tuple[str, str, int], float] = {}
    if a.out.is_file():
        with open(a.out, newline="") as fh:
            for r in csv.DictReader(fh):
                done[(r["synapses"], r["rule"], int(r["seed"]))] = float(r["acc_seen"])
    jobs = [
        (k, r, s, a.data, a.count)
        for k in a.synapses
        for r in a.rules
        for s in all_seeds
        if (k, r, s) not in done
    ]
    new = not a.out.is_file()
    with open(a.out, "a", newline="") as fh:
        writer = csv.writer(fh)
        if new:
            writer.writerow(["synapses", "rule", "seed", "acc_seen"])
        pool = ProcessPoolExecutor(max_workers=a.workers) if a.workers > 1 else None
        try:
            for kind, rule, seed, acc in (pool.map if pool else map)(run_one, jobs):
                done[(kind, rule, seed)] = acc
                writer.writerow([kind, rule, seed, f"{acc:.6f}"])
                fh.flush()
        finally:
            if pool is not None:
                pool.shutdown()
    for seeds in seed_sets:
        print(
            f"\nseeds {seeds[0]}-{seeds[-1]} ({len(seeds)}), data {a.data}, acc_seen after "
            "the last task"
        )

        def acc(k, r, seeds=seeds):
            return np.array([done[(k, r, s)] for s in seeds])

        for k in a.synapses:
            print(f"  {k:<20}" + "  ".join(f"{r} {acc(k, r).mean():.3f}" for r in a.rules))
        for k in a.synapses:
            if k == "ideal":
                continue
            for r in a.rules:
                print(f"  {k} - ideal, {r}: {paired(acc(k, r), acc('ideal', r))}")
            if "asp" in a.rules and "ideal_w0" in a.synapses and k != "ideal_w0":
                print(f"  {k} - ideal_w0, asp: {paired(acc(k, 'asp'), acc('ideal_w0', 'asp'))}")
        if "asp" in a.rules and "powerlaw" in a.rules:
            for k in a.synapses:
                print(f"  asp - powerlaw on {k}: {paired(acc(k, 'asp'), acc(k, 'powerlaw'))}")
        for k in a.synapses:
            if f"{k}_oracle" in a.synapses:
                for r in a.rules:
                    print(f"  {k} model - oracle, {r}: {paired(acc(k, r), acc(f'{k}_oracle', r))}")
        for k in (
            "sno_commanded",
            "sno_variable",
            "sno_wires",
            "sno_variable_wires",
            "sno_gain",
            "sno_wires_calibrated",
        ):
            if k in a.synapses and "sno" in a.synapses:
                for r in a.rules:
                    print(f"  {k} - sno, {r}: {paired(acc(k, r), acc('sno', r))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

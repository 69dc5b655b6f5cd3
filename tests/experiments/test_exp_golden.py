"""The ideal-synapse engine reproduces a stored run bit for bit.

``tests/golden/ideal_run.toml`` was run once and its ``metrics.csv`` and final weight
matrices stored beside it.  Any change to the weight-store seam, the compiled loop or the
runner must leave those numbers exactly as they were (not merely close).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from xbar.experiments.config import load_config
from xbar.experiments.sequential import run_experiment

GOLDEN = Path(__file__).resolve().parents[1] / "golden"


def test_ideal_run_is_bit_identical_to_the_stored_one(tmp_path):
    cfg = load_config(GOLDEN / "ideal_run.toml")
    run_experiment(cfg, tmp_path, progress=False)
    # the stored columns, to the last digit (the retention columns were added after it was made)
    stored_text = (GOLDEN / "ideal_run_metrics.csv").read_text().splitlines()
    columns = stored_text[0].split(",")
    with open(tmp_path / "metrics.csv", newline="") as fh:
        got = [[row[c] for c in columns] for row in csv.DictReader(fh)]
    assert [",".join(r) for r in got] == stored_text[1:]
    stored = np.load(GOLDEN / "ideal_run_weights.npz")
    for name in stored.files:
        got = np.load(tmp_path / f"{name}.npy")
        assert np.array_equal(got, stored[name]), name

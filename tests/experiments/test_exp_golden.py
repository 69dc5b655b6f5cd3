"""The ideal-synapse engine reproduces a stored run bit for bit.

``tests/golden/ideal_run.toml`` was run once and its ``metrics.csv`` and final weight
matrices stored beside it.  Any change to the weight-store seam, the compiled loop or the
runner must leave those numbers exactly as they were (not merely close).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from xbar.experiments.config import load_config
from xbar.experiments.sequential import run_experiment

GOLDEN = Path(__file__).resolve().parents[1] / "golden"


def test_ideal_run_is_bit_identical_to_the_stored_one(tmp_path):
    cfg = load_config(GOLDEN / "ideal_run.toml")
    run_experiment(cfg, tmp_path, progress=False)
    assert (tmp_path / "metrics.csv").read_text() == (GOLDEN / "ideal_run_metrics.csv").read_text()
    stored = np.load(GOLDEN / "ideal_run_weights.npz")
    for name in stored.files:
        got = np.load(tmp_path / f"{name}.npy")
        assert np.array_equal(got, stored[name]), name

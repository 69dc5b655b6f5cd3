"""The engines reproduce stored runs bit for bit: an ideal run, device runs, a replay.

``tests/golden/ideal_run.toml`` was run once and its ``metrics.csv`` and final weight
matrices stored beside it.  Any change to the weight-store seam, the compiled loop or the
runner must leave those numbers exactly as they were (not merely close).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from xbar.experiments.config import load_config
from xbar.experiments.sequential import run_experiment

GOLDEN = Path(__file__).resolve().parents[1] / "golden"


@pytest.mark.slow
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


def _golden_tools():
    """``tests/golden/store_device_golden.py``, which stored the device runs."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "store_device_golden", GOLDEN / "store_device_golden.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


DEVICE_RUNS = sorted(p.stem for p in GOLDEN.glob("device_*.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("name", DEVICE_RUNS)
def test_device_run_is_bit_identical_to_the_stored_one(tmp_path, name):
    """Each stored device run (SNO with its gate leak; the variable SNO card through a nodal
    read, ADC and DAC; noisy RRAM with verify and V/2 disturb; spin cells with a nodal read
    refreshed after every update): the same metrics, conductances after every task, weights
    and pulse schedule, to the last bit."""
    tools = _golden_tools()
    run_experiment(load_config(GOLDEN / f"{name}.toml"), tmp_path, progress=False)
    # the stored columns, to the last digit (columns added since are not in the stored file)
    stored_text = (GOLDEN / f"{name}_metrics.csv").read_text().splitlines()
    columns = stored_text[0].split(",")
    with open(tmp_path / "metrics.csv", newline="") as fh:
        got_rows = [[row[c] for c in columns] for row in csv.DictReader(fh)]
    assert [",".join(r) for r in got_rows] == stored_text[1:]
    stored = np.load(GOLDEN / f"{name}_state.npz")
    got = tools.state_arrays(tmp_path)
    assert sorted(got) == sorted(stored.files)
    for key in stored.files:
        assert np.array_equal(got[key], stored[key]), key
    table = pd.read_parquet(tmp_path / "pulses.parquet")
    assert tools.pulses_digest(table) == (GOLDEN / f"{name}_pulses.sha256").read_text().strip()


@pytest.mark.parametrize(
    "name", sorted(p.stem[: -len("_pulses")] for p in GOLDEN.glob("*.parquet"))
)
def test_replaying_a_stored_schedule_gives_the_stored_conductances(name):
    """A fresh store of the run's config replays the stored pulse schedule of each rule to
    the stored conductances after the last task, bit for bit."""
    from xbar.data import load_dataset
    from xbar.experiments.sequential import device_store

    cfg = load_config(GOLDEN / f"{name}.toml")
    table = pd.read_parquet(GOLDEN / f"{name}_pulses.parquet")
    stored = np.load(GOLDEN / f"{name}_state.npz")
    data = load_dataset(cfg.data)
    last = len(cfg.tasks) - 1
    for rule in cfg.rules:
        store = device_store(cfg, rule, 0, n_inputs=data.n_pixels, mean_fill=data.mean_fill)
        store.replay(table[table.rule == rule])
        key = f"conductances_{rule}_task{last}"
        t_s = float(stored[key + "_time_s"])
        assert np.array_equal(store.conductances(t_s), stored[key + "_g_S"]), rule

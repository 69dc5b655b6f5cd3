"""Whatever reads a pulse schedule checks it first: a value no schedule can hold exits 2 naming
the column and the first bad row, and nothing out of range reaches compiled code."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from xbar.cli import main
from xbar.errors import DataError
from xbar.synapses import DeviceSynapses, synapse_config
from xbar.synapses.records import check_schedule
from xbar.tomlwrite import dumps


@pytest.fixture(scope="module")
def device_run(tmp_path_factory) -> Path:
    """A small ASP device run (4 neurons on 64 inputs, 4 images) with its pulses."""
    out = tmp_path_factory.mktemp("run")
    doc = {
        "experiment": {"rules": ["asp"], "seeds": [0]},
        "data": {"assign_per_class": 5, "test_per_class": 5},
        "network": {"n_exc": 4},
        "synapses": {"card": "sno_synapse"},
        "tasks": [{"classes": [0], "count": 4}],
        "output": {"figures": False},
    }
    (out / "cfg.toml").write_text(dumps(doc))
    assert main(["run", str(out / "cfg.toml"), "--out", str(out), "--no-progress"]) == 0
    return out


def _broken(table: pd.DataFrame, column: str, value, row: int = 3) -> pd.DataFrame:
    bad = table.copy()
    if column == "time_s" and value == "reversed":  # a row earlier than the one before
        k = int(np.flatnonzero(bad["time_s"].to_numpy() > 0)[0])
        bad.loc[bad.index[k], "time_s"] = bad["time_s"].iloc[k - 1] + bad["time_s"].iloc[k]
        bad.loc[bad.index[k + 1], "time_s"] = bad["time_s"].iloc[k] / 4
        return bad
    if isinstance(value, str) and column != "phase":
        bad[column] = bad[column].astype(str)
    elif isinstance(value, float):
        bad[column] = bad[column].astype(float)
    if column == "phase":
        bad["phase"] = bad["phase"].astype(str)
    bad.loc[bad.index[row], column] = value
    return bad


CASES = [
    ("row", 99999, r"row \(row 3\) is 99999: outside tile 0's 64 rows \(0 \.\. 63\)"),
    ("row", -5, r"row \(row 3\) is -5: rows are >= 0"),
    ("col", 1000, r"col \(row 3\) is 1000: outside tile 0's 5 cols"),
    ("tile", 7, r"tile \(row 3\) is 7: this store has 1 tile"),
    ("count", -3, r"count \(row 3\) is -3: counts are >= 0"),
    ("count", 2.5, r"count \(row 3\) is 2.5: not an integer"),
    ("polarity", 7, r"polarity \(row 3\) is 7: polarity is -1, 0 or \+1"),
    ("time_s", np.nan, r"time_s \(row 3\) is nan: times are finite and >= 0"),
    ("time_s", -1.0, r"time_s \(row 3\) is -1.0"),
    ("time_s", "reversed", r"time_s \(row \d+\) is .*out of order"),
    ("width_s", 0.0, r"width_s \(row 3\) is 0.0: widths are finite and > 0"),
    ("width_s", np.inf, r"width_s \(row 3\) is inf"),
    ("amplitude_V", 50.0, r"amplitude_V \(row 3\) is 50.0: a pulse's amplitude is in"),
    ("amplitude_V", np.nan, r"amplitude_V \(row 3\) is nan: amplitudes are finite"),
    ("phase", "warmup", r"phase \(row 3\) is 'warmup': one of recovery"),
    ("count", "many", r"count must hold numbers"),
]


@pytest.mark.parametrize("column,value,match", CASES, ids=[f"{c}={v}" for c, v, _ in CASES])
def test_a_bad_schedule_is_refused_by_the_netlist_naming_column_and_row(
    device_run, tmp_path, capsys, column, value, match
):
    table = pd.read_parquet(device_run / "pulses.parquet")
    table = table[table.polarity != 0].reset_index(drop=True)  # rows are pulses
    bad = _broken(table, column, value)
    path = tmp_path / "bad.parquet"
    bad.to_parquet(path)
    out = tmp_path / "x.cir"
    rc = main(
        ["netlist", str(device_run / "config.toml"), "--schedule", str(path), "--cells", "0:0"]
        + ["--out", str(out)]
    )
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.count("\n") == 1 and "bad.parquet" in err
    assert re.search(match, err), err
    assert not out.exists()


def test_a_replay_checks_the_same_way():
    cfg = synapse_config({"card": "sno_synapse"}, source="t.toml", base_dir=None)
    store = DeviceSynapses(cfg, np.full((6, 2), 0.3), w_max=1.0, rng=0)
    store.update(np.full((6, 2), 0.1), t_s=1e-3)
    table = store.take_records()
    assert len(table) > 3
    with pytest.raises(DataError, match=r"polarity \(row 2\) is 5"):
        store.replay(_broken(table, "polarity", 5, row=2))
    with pytest.raises(DataError, match=r"row \(row 1\) is 6: outside tile 0's 6 rows"):
        store.replay(_broken(table, "row", 6, row=1))
    fresh = DeviceSynapses(cfg, np.full((6, 2), 0.3), w_max=1.0, rng=0)
    fresh.replay(table)  # the schedule as written replays
    np.testing.assert_array_equal(fresh.conductances(1e-3), store.conductances(1e-3))


def test_a_column_leak_interval_may_name_row_minus_one():
    table = pd.DataFrame(
        {
            "time_s": [0.0],
            "image": [0],
            "tile": [0],
            "row": [-1],
            "col": [1],
            "polarity": [0],
            "count": [1],
            "amplitude_V": [-0.2],
            "width_s": [0.1],
            "phase": ["decay"],
        }
    )
    check_schedule(table)  # a whole column's gate leak: row -1, any finite bias
    with pytest.raises(DataError, match=r"row \(row 0\) is -1"):
        check_schedule(table.assign(polarity=1, amplitude_V=0.5))


@pytest.mark.parametrize(
    "window,message",
    [
        (["--from", "nan"], "--from (nan) must be a finite time >= 0 s"),
        (["--from", "-1"], "--from (-1.0) must be a finite time >= 0 s"),
        (["--from", "2", "--to", "1"], "--to (1.0) must be a finite time later than --from (2.0)"),
        (["--to", "nan"], "--to (nan) must be a finite time later than --from (0.0)"),
    ],
)
def test_a_bad_window_names_each_option_once(device_run, tmp_path, capsys, window, message):
    rc = main(
        ["netlist", str(device_run / "config.toml"), "--schedule"]
        + [str(device_run / "pulses.parquet"), "--cells", "0:0", "--out", str(tmp_path / "x.cir")]
        + window
    )
    err = capsys.readouterr().err
    assert rc == 2 and message in err and err.count("--from") == 1
    assert err.count("\n") == 1


def test_a_seed_without_pulses_is_named_as_the_seed(device_run, tmp_path, capsys):
    rc = main(
        ["netlist", str(device_run / "config.toml"), "--schedule"]
        + [str(device_run / "pulses.parquet"), "--cells", "0:0", "--out", str(tmp_path / "x.cir")]
        + ["--seed", "7"]
    )
    err = capsys.readouterr().err
    assert rc == 2 and "--seed holds no pulses of seed 7" in err.replace("pulses.parquet: ", "")


def test_a_netlist_above_its_size_limit_is_refused_before_it_is_built(device_run, tmp_path, capsys):
    out = tmp_path / "x.cir"
    args = ["netlist", str(device_run / "config.toml"), "--schedule"]
    args += [str(device_run / "pulses.parquet"), "--cells", "0:0", "--out", str(out)]
    assert main([*args, "--max-mb", "0.001"]) == 2
    err = capsys.readouterr().err
    assert "above --max-mb (0.001); raise --max-mb" in err and not out.exists()
    assert main([*args, "--max-mb", "0"]) == 2
    assert "--max-mb (0.0) must be a finite size > 0" in capsys.readouterr().err

"""``xbar netlist DIR/config.toml --schedule DIR/pulses.parquet``: a device run's pulses as a
transient netlist that ngspice runs unmodified, the pulse edges in its output."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from xbar.cli import main
from xbar.spice import INSTALL_HINT, find_program, read_raw
from xbar.tomlwrite import dumps

REPO = Path(__file__).resolve().parents[2]


def _device_run(out: Path, synapses: dict, count: int) -> Path:
    """A small ASP device run (4 neurons, digit 0 for ``count`` images) into ``out``."""
    doc = {
        "experiment": {"rules": ["asp"], "seeds": [0]},
        "data": {"assign_per_class": 5, "test_per_class": 5},
        "network": {"n_exc": 4},
        "synapses": {"card": "sno_synapse", "r_wire_row": 2.5, "r_wire_col": 2.5, **synapses},
        "tasks": [{"classes": [0], "count": count}],
        "output": {"figures": False},
    }
    cfg = out / "cfg.toml"
    cfg.write_text(dumps(doc))
    assert main(["run", str(cfg), "--out", str(out), "--no-progress"]) == 0
    return out


@pytest.fixture(scope="module")
def device_run(tmp_path_factory):
    return _device_run(tmp_path_factory.mktemp("run"), {"r_driver": 1.0, "r_sense": 1.0}, 4)


def _a_train(run: Path):
    table = pd.read_parquet(run / "pulses.parquet")
    trains = table[(table.polarity != 0) & (table["count"] >= 2) & (table.time_s > 0)]
    return table, trains.iloc[0]


@pytest.mark.slow
def test_schedule_netlist_runs_in_ngspice_and_shows_the_pulses(device_run, tmp_path, capsys):
    table, train = _a_train(device_run)
    r, c, t0 = int(train.row), int(train.col), float(train.time_s)
    cir = tmp_path / "pulses.cir"
    assert (
        main(
            [
                "netlist",
                str(device_run / "config.toml"),
                "--schedule",
                str(device_run / "pulses.parquet"),
                "--cells",
                f"{r}:{c}",
                "--from",
                repr(t0),
                "--to",
                repr(t0 + 1e-3),
                "--out",
                str(cir),
            ]
        )
        == 0
    )
    text = cir.read_text()
    assert f"vin_{r} drv_{r} 0 pwl(" in text and ".tran" in text
    plot = _ngspice(cir, tmp_path / "out.raw")
    t = plot.vector("time")
    v = plot.vector(f"v(drv_{r})")
    width, amp = float(train.width_s), float(train.amplitude_V) * int(train.polarity)
    for k in range(int(train["count"])):  # each pulse: high in the middle, low in the gap
        mid = 2 * k * width + 0.5 * width
        gap = 2 * k * width + 1.5 * width
        assert np.interp(mid, t, v) == pytest.approx(amp, rel=1e-9)
        assert np.interp(gap, t, v) == pytest.approx(0.0, abs=1e-12)
    # the word line of a cell that was not chosen stays at 0 V
    other = (r + 1) % 6
    assert np.max(np.abs(plot.vector(f"v(drv_{other})"))) == 0.0


def test_schedule_netlist_errors_name_the_option(device_run, tmp_path, capsys):
    base = [
        "netlist",
        str(device_run / "config.toml"),
        "--schedule",
        str(device_run / "pulses.parquet"),
        "--out",
        str(tmp_path / "x.cir"),
    ]
    assert main(base + ["--cells", "999:0"]) == 2
    assert "--cells" in capsys.readouterr().err
    assert main(base + ["--cells", "1:1", "--from", "2", "--to", "1"]) == 2
    assert "--to" in capsys.readouterr().err
    assert main(base + ["--cells", "1:1", "--rule", "stdp"]) == 2
    assert "stdp" in capsys.readouterr().err
    assert not (tmp_path / "x.cir").exists()


@pytest.fixture(scope="module")
def tiled_run(tmp_path_factory):
    return _device_run(tmp_path_factory.mktemp("tiled"), {"tile_rows": 32, "tile_cols": 2}, 3)


@pytest.mark.slow
def test_a_tiled_runs_netlist_is_one_tile_and_runs_in_ngspice(tiled_run, tmp_path, capsys):
    table = pd.read_parquet(tiled_run / "pulses.parquet")
    assert set(table["tile"]) == {0, 1, 2, 3}  # 64 inputs x 4 neurons in 32 x 2 tiles
    assert table["row"].max() < 32 and table["col"].max() < 3
    trains = table[(table.tile == 3) & (table.polarity != 0) & (table.time_s > 0)]
    train = trains.iloc[0]
    r, c, t0 = int(train.row), int(train.col), float(train.time_s)
    cir = tmp_path / "tile.cir"
    base = [
        "netlist",
        str(tiled_run / "config.toml"),
        "--schedule",
        str(tiled_run / "pulses.parquet"),
        "--cells",
        f"{r}:{c}",
        "--from",
        repr(t0),
        "--to",
        repr(t0 + 1e-3),
        "--out",
        str(cir),
    ]
    assert main(base) == 2  # four tiles: which one?
    assert "--tile" in capsys.readouterr().err
    assert main(base + ["--tile", "4"]) == 2
    assert "--tile" in capsys.readouterr().err
    assert main(base + ["--tile", "3"]) == 0
    text = cir.read_text()
    assert f"vin_{r} drv_{r} 0 pwl(" in text
    assert "vin_31 " in text and "vin_32 " not in text  # the tile's 32 rows
    assert "vsense_2 " in text and "vsense_3 " not in text  # 2 weight columns + reference
    plot = _ngspice(cir, tmp_path / "tile.raw")
    t = plot.vector("time")
    v = plot.vector(f"v(drv_{r})")
    amp = float(train.amplitude_V) * int(train.polarity)
    assert np.interp(0.5 * float(train.width_s), t, v) == pytest.approx(amp, rel=1e-9)


def _ngspice(cir, raw):
    """Run netlist ``cir`` through the ngspice program unmodified; its first plot (skips, or
    fails under XBAR_REQUIRE_NGSPICE=1, without the program)."""
    program = find_program()
    if program is None:
        if os.environ.get("XBAR_REQUIRE_NGSPICE") == "1":
            pytest.fail(f"XBAR_REQUIRE_NGSPICE=1 but ngspice is not on PATH: {INSTALL_HINT}")
        pytest.skip(f"the ngspice program is not on PATH: {INSTALL_HINT}")
    subprocess.run(
        [str(program), "-b", "-r", str(raw), str(cir)],
        check=True,
        capture_output=True,
        cwd=raw.parent,
        timeout=120,
    )
    return read_raw(raw)[0]

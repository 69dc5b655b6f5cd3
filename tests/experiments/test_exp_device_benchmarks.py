"""Cheap runs of the device benchmarks (the full ones: ``python benchmarks/device_*.py``)."""

from __future__ import annotations

import csv
import importlib.util
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, REPO / "benchmarks" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_device_accuracy_script_small(tmp_path, capsys):
    out = tmp_path / "acc.csv"
    args = [
        "--seeds",
        "0-1",
        "--synapses",
        "ideal",
        "sno",
        "rram",
        "rram_oracle",
        "--rules",
        "powerlaw",
        "asp",
        "--workers",
        "1",
        "--count",
        "8",
        "--out",
        str(out),
    ]
    assert _script("device_accuracy").main(args) == 0
    text = capsys.readouterr().out
    assert "sno - ideal, asp:" in text and "asp - powerlaw on sno:" in text
    assert "rram model - oracle, asp:" in text
    rows = list(csv.DictReader(open(out)))
    assert len(rows) == 4 * 2 * 2
    # a rerun finds every row done and runs nothing
    assert _script("device_accuracy").main(args) == 0
    assert len(list(csv.DictReader(open(out)))) == 16


def test_device_learning_script_small(shared_dir, capsys):
    args = [
        "--n-train",
        "3",
        "--n-nodal",
        "2",
        "--n-exc",
        "6",
        "--repeats",
        "2",
        "--mnist",
        str(shared_dir / "data" / "mnist"),
    ]
    assert _script("device_learning").main(args) == 0
    speed, program, gain = capsys.readouterr().out.strip().splitlines()[-3:]
    assert re.fullmatch(
        r"images_per_s ideal=\S+ device=\S+ device_nodal=\S+ device_tiled=\S+ "
        r"ratio_device=\S+",
        speed,
    )
    for name, line in (("program", program), ("gain", gain)):
        m = re.fullmatch(
            rf"normalise_{name} pulses_per_image=(\d+) e_program_per_image_J=\S+", line
        )
        assert m and int(m.group(1)) > 0


@pytest.mark.slow
def test_controller_error_script_prints_a_row_per_case(capsys):
    assert _script("controller_error").main(["--spreads", "0.05", "--updates", "2"]) == 0
    rows = capsys.readouterr().out.strip().splitlines()[1:]
    assert len(rows) == 2 * 2 * 2
    oracle = [r for r in rows if " oracle " in r]
    assert all(float(r.split()[-1]) == 0.0 for r in oracle)

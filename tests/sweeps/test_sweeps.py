"""Sweeps: axis parsing and validation, atomic records and resume, reruns, failures, plots."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from xbar.cli import main
from xbar.errors import ConfigError
from xbar.sweeps import load_sweep, run_sweep

REPO = Path(__file__).resolve().parents[2]
TIMING = ["wall_s", "solve_s"]

ARRAY = """
[array]
rows = 24
cols = 12
r_wire_row = 1.0
r_wire_col = 1.0
[cells]
card = "rram"
state = "random"
seed = 0
[read]
voltage_V = 0.2
"""

RUN = """
[experiment]
name = "tiny"
rules = ["asp", "powerlaw"]
seeds = [0]
[data]
source = "digits"
assign_per_class = 10
test_per_class = 10
[network]
n_exc = 4
[[tasks]]
classes = [0]
count = 8
[[tasks]]
classes = [1]
count = 8
"""


def _write(folder: Path, sweep: str, base: str = ARRAY, name: str = "base.toml") -> Path:
    (folder / name).write_text(base)
    path = folder / "sweep.toml"
    path.write_text(sweep)
    return path


def _array_sweep(folder, axes: str, combine: str = 'combine = "grid"') -> Path:
    return _write(
        folder, f'[sweep]\nbase = "base.toml"\nkind = "array"\n{combine}\n[axes]\n' + axes
    )


def _metrics(table: pd.DataFrame) -> pd.DataFrame:
    keep = [c for c in table.columns if c not in TIMING]
    return table[keep].sort_values(["point_id"]).reset_index(drop=True)


# -- axes ------------------------------------------------------------------------------------


def test_axes_lists_ranges_and_combinations(tmp_path):
    path = _array_sweep(
        tmp_path,
        "seed = [0, 1]\n"
        '"array.r_wire_row" = { start = 0.1, stop = 10.0, num = 3, log = true }\n'
        '"array.cols" = { start = 4, stop = 12, step = 4 }\n',
    )
    spec = load_sweep(path)
    assert spec.axes["array.r_wire_row"] == pytest.approx([0.1, 1.0, 10.0])
    assert spec.axes["array.cols"] == [4, 8, 12]
    assert len(spec.points) == 2 * 3 * 3
    p = spec.points[-1]
    assert p.doc["cells"]["seed"] == 1 and p.doc["array"]["cols"] == 12
    assert p.doc["array"]["r_wire_row"] == pytest.approx(10.0)
    # ids are the resolved configs' hashes: stable and distinct
    assert len({q.point_id for q in spec.points}) == len(spec.points)
    assert load_sweep(path).points[5].point_id == spec.points[5].point_id

    zipped = load_sweep(
        _array_sweep(tmp_path, 'seed = [0, 1, 2]\n"array.rows" = [8, 16, 24]\n', 'combine = "zip"')
    )
    assert [(q.values["seed"], q.values["array.rows"]) for q in zipped.points] == [
        (0, 8),
        (1, 16),
        (2, 24),
    ]
    rnd = 'combine = "random"\nsamples = 5\nseed = 7'
    a = load_sweep(_array_sweep(tmp_path, 'seed = [0, 1, 2, 3]\n"array.rows" = [8, 16]\n', rnd))
    b = load_sweep(_array_sweep(tmp_path, 'seed = [0, 1, 2, 3]\n"array.rows" = [8, 16]\n', rnd))
    assert [q.values for q in a.points] == [q.values for q in b.points]  # seeded
    assert 1 <= len(a.points) <= 5  # duplicate draws are one point


@pytest.mark.parametrize(
    "axes,combine,match",
    [
        ('"array.rws" = [4]\n', "", r"axes\.array\.rws .*unknown field; did you mean 'rows'"),
        ('"array.rows" = ["a"]\n', "", r"axes\.array\.rows .*must be an integer >= 1"),
        ('"array.r_wire_row" = [-1.0]\n', "", r"axes\.array\.r_wire_row .*must be >= 0 ohm"),
        ("seed = [-1]\n", "", r"axes\.seed seeds must be integers >= 0"),
        ('"array.rows" = { start = 1, stop = 4 }\n', "", r"axes\.array\.rows a range is"),
        (
            '"array.rows" = { start = 0, stop = 4, num = 3, log = true }\n',
            "",
            r"log range needs start > 0",
        ),
        ('seed = [0, 1]\n"array.rows" = [8]\n', 'combine = "zip"', r"equal lengths"),
        ("seed = [0]\n", 'combine = "random"', r"sweep\.samples"),
        ("seed = [0]\n", 'combine = "cube"', r"sweep\.combine must be one of"),
    ],
)
def test_bad_axes_are_refused_with_the_path_and_nothing_is_written(
    tmp_path, capsys, axes, combine, match
):
    path = _array_sweep(tmp_path, axes, combine)
    with pytest.raises(ConfigError, match=match):
        load_sweep(path)
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "xbar: error:" in err
    assert not out.exists()


def test_run_sweep_paths_are_checked_by_the_experiment_loader(tmp_path):
    path = _write(tmp_path, '[sweep]\nbase = "base.toml"\n[axes]\n"network.n_exx" = [4]\n', RUN)
    with pytest.raises(ConfigError, match=r"axes\.network\.n_exx"):
        load_sweep(path)
    path = _write(tmp_path, '[sweep]\nbase = "base.toml"\n[axes]\n"asp.tau_leak_s" = [-1.0]\n', RUN)
    with pytest.raises(ConfigError, match=r"axes\.asp\.tau_leak_s .*must be > 0"):
        load_sweep(path)


# -- running ----------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_run_sweep_gives_a_row_per_rule_and_seed_and_the_same_numbers_twice(tmp_path):
    path = _write(
        tmp_path,
        '[sweep]\nbase = "base.toml"\nkind = "run"\n[axes]\n'
        'seed = [0, 1]\n"network.n_exc" = [3, 4]\n',
        RUN,
    )
    spec = load_sweep(path)
    t1, failed = run_sweep(spec, tmp_path / "a", workers=2, progress=False)
    assert failed == 0
    assert len(t1) == 4 * 2  # 4 points x 2 rules
    for col in (
        "point_id",
        "seed",
        "network.n_exc",
        "rule",
        "acc_seen",
        "acc_seen_cl",
        "wall_s",
        "xbar_version",
        "git_commit",
    ):
        assert col in t1.columns
    assert set(t1["rule"]) == {"asp", "powerlaw"}
    assert pd.read_parquet(tmp_path / "a" / "results.parquet").shape == t1.shape
    assert pd.read_csv(tmp_path / "a" / "results.csv").shape == t1.shape
    t2, _ = run_sweep(spec, tmp_path / "b", workers=1, progress=False)
    pd.testing.assert_frame_equal(_metrics(t1), _metrics(t2))


@pytest.mark.slow
def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path, capsys):
    path = _write(
        tmp_path,
        '[sweep]\nbase = "base.toml"\n[axes]\n"data.source" = ["digits", "mnist:does-not-exist"]\n',
        RUN,
    )
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--workers", "2"]) == 1
    t = pd.read_csv(tmp_path / "o" / "results.csv")
    assert (t["status"] == "done").sum() == 2  # the digits point, two rules
    bad = t[t["status"] == "failed"]
    assert len(bad) == 1 and "does-not-exist" in bad["error"].iloc[0]
    assert "1 failed" in capsys.readouterr().out


def _records(out: Path) -> int:
    return len(list((out / "points").glob("*.json"))) if (out / "points").is_dir() else 0


@pytest.mark.slow
def test_resume_after_sigkill_loses_no_finished_point(tmp_path):
    path = _array_sweep(tmp_path, 'seed = [0, 1, 2, 3, 4, 5]\n"array.rows" = [64, 96]\n')
    out = tmp_path / "o"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "xbar.cli",
            "sweep",
            str(path),
            "--out",
            str(out),
            "--workers",
            "1",
            "--no-progress",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    while _records(out) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    kept = {f.name: f.read_text() for f in (out / "points").glob("*.json")}
    assert kept and all(json.loads(t)["status"] == "done" for t in kept.values())
    spec = load_sweep(path)
    resumed, failed = run_sweep(spec, out, workers=1, resume=True, progress=False)
    assert failed == 0 and resumed["point_id"].is_unique and len(resumed) == len(spec.points)
    for name, text in kept.items():  # finished points were not run again
        assert (out / "points" / name).read_text() == text
    whole, _ = run_sweep(spec, tmp_path / "whole", workers=1, progress=False)
    pd.testing.assert_frame_equal(_metrics(resumed), _metrics(whole))


def test_device_sweep_and_the_plot_command(tmp_path, capsys):
    base = '[device]\ncard = "sno_gas"\nprotocol = "h2:60s,air:60s"\ncells = 8\npoints = 10\n'
    path = _write(
        tmp_path,
        '[sweep]\nbase = "base.toml"\nkind = "device"\n[axes]\n'
        'seed = [0, 1, 2]\n"device.cells" = [4, 8]\n',
        base,
    )
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    t = pd.read_parquet(out / "results.parquet")
    assert len(t) == 6 and np.isfinite(t["g_end_mean_S"]).all()
    assert (out / "summary.md").read_text().startswith("| device.cells |")
    capsys.readouterr()
    assert main(["sweep", "plot", str(out), "--x", "device.cells", "--y", "response_end_mean"]) == 0
    assert (out / "plot_response_end_mean_vs_device.cells.png").stat().st_size > 1000
    assert main(["sweep", "plot", str(out), "--y", "nope"]) == 2
    assert "no metric 'nope'" in capsys.readouterr().err


def test_summary_means_and_intervals_by_hand():
    from scipy import stats

    from xbar.sweeps.report import summary_markdown

    t = pd.DataFrame(
        {
            "status": "done",
            "seed": [0, 1, 2, 0, 1, 2],
            "x": [1, 1, 1, 2, 2, 2],
            "m": [0.1, 0.2, 0.3, 1.0, 1.0, 1.0],
        }
    )
    text = summary_markdown(t, ["seed", "x"], ["m"])
    half = stats.t.ppf(0.975, 2) * 0.1 / np.sqrt(3)
    assert f"| 1 | 0.2 ± {half:.2g} (3) |" in text
    assert "| 2 | 1 ± 0 (3) |" in text


@pytest.mark.slow
def test_overhead_benchmark_prints_its_line(capsys):
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "sweep_overhead", REPO / "benchmarks" / "sweep_overhead.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    assert mod.main(["--points", "4", "--count", "5", "--n-exc", "3"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    fields = dict(kv.split("=") for kv in line.split())
    assert fields["points"] == "4" and fields["workers"] == "1,2"
    w1, w2 = map(float, fields["wall_s"].split(","))
    assert float(fields["speedup_2w"]) == pytest.approx(w1 / w2, rel=0.05)  # walls rounded
    assert float(fields["overhead_per_point_s"]) >= 0


def test_linked_axes_set_every_path(tmp_path):
    spec = load_sweep(_array_sweep(tmp_path, '"array.rows,array.cols" = [8, 16]\n'))
    assert [(p.doc["array"]["rows"], p.doc["array"]["cols"]) for p in spec.points] == [
        (8, 8),
        (16, 16),
    ]
    with pytest.raises(ConfigError, match=r"axes\.array\.rows,array\.cols .*integer >= 1"):
        load_sweep(_array_sweep(tmp_path, '"array.rows,array.cols" = [0]\n'))


@pytest.mark.parametrize(
    "name,n_points",
    [
        ("sweep_wire.toml", 60),
        ("sweep_variability.toml", 60),
        ("sweep_wire_accuracy.toml", 25),
        ("sweep_mnist_read.toml", 2),
    ],
)
def test_shipped_sweeps_load(name, n_points):
    spec = load_sweep(REPO / "examples" / name)
    assert len(spec.points) == n_points


def test_shipped_wire_study_on_small_arrays(tmp_path):
    sweep = tmp_path / "wire.toml"
    sweep.write_text(
        f'[sweep]\nbase = "{REPO / "examples" / "sweeps" / "wire_array.toml"}"\n'
        'kind = "array"\n[axes]\n'
        '"array.r_wire_row,array.r_wire_col,array.r_driver,array.r_sense"'
        " = [0.0, 1.0]\n"
        '"array.rows,array.cols" = [8, 32]\n'
    )
    table, failed = run_sweep(load_sweep(sweep), tmp_path / "o", workers=1, progress=False)
    assert failed == 0
    r = "array.r_wire_row,array.r_wire_col,array.r_driver,array.r_sense"
    err = table.set_index([r, "array.rows,array.cols"])
    err = err["max_rel_error"]
    assert err[(0.0, 8)] < 1e-9 and err[(0.0, 32)] < 1e-9  # no resistance: the ideal read
    assert err[(1.0, 32)] > err[(1.0, 8)] > 0  # IR drop grows with the size


def test_a_used_sweep_folder_needs_resume_or_overwrite(tmp_path, capsys):
    path = _array_sweep(tmp_path, "seed = [0, 1]\n")
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    kept = {f.name: f.read_text() for f in (out / "points").glob("*.json")}
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert {f.name: f.read_text() for f in (out / "points").glob("*.json")} == kept
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1", "--overwrite"]) == 0


def test_a_sweep_leaves_the_common_run_record_that_reruns(tmp_path):
    base = '[device]\ncard = "sno_gas"\nprotocol = "h2:60s,air:60s"\ncells = 4\npoints = 10\n'
    path = _write(
        tmp_path,
        '[sweep]\nbase = "base.toml"\nkind = "device"\n[axes]\n'
        '"device.cells" = {start = 2, stop = 4, step = 2}\nseed = [0, 1]\n',
        base,
    )
    out = tmp_path / "o"
    assert main(["sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    from xbar.records import config_hash, read_record

    info = read_record(out)
    assert info["kind"] == "device" and info["points"] == 4
    assert info["command"] == f"xbar sweep {path} --out {out} --workers 1"
    assert info["axes"] == ["device.cells", "seed"]
    assert info["config_hash"] == config_hash(info["config"])
    # config.toml is the sweep with an absolute base: the same points from anywhere
    again = load_sweep(out / "config.toml")
    first = load_sweep(path)
    assert [p.point_id for p in again.points] == [p.point_id for p in first.points]
    assert Path(info["config"]["sweep"]["base"]).is_absolute()
    # and it resumes its own folder
    assert main(["sweep", str(out / "config.toml"), "--out", str(out), "--resume"]) == 0

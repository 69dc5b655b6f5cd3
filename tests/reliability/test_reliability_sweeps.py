"""A sweep never mixes results: a changed sweep is not resumed into a folder, a path set by two
axes is refused, and sizes are checked from the axes before any point is built."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from xbar.cli import main
from xbar.errors import ConfigError
from xbar.sweeps import load_sweep, run_sweep

ARRAY = """
[array]
rows = 8
cols = 4
r_wire_row = 1.0
r_wire_col = 1.0
[cells]
card = "rram"
state = "random"
seed = 0
[read]
voltage_V = 0.2
"""


def _sweep(folder: Path, axes: str, *, base: str = ARRAY, head: str = "") -> Path:
    (folder / "base.toml").write_text(base)
    path = folder / "sweep.toml"
    path.write_text(f'[sweep]\nbase = "base.toml"\nkind = "array"\n{head}\n[axes]\n{axes}')
    return path


@pytest.mark.parametrize(
    "axes,match",
    [
        ('"array.rows" = [8, 16]\n"array.rows,array.cols" = [4, 8]\n', r"both set array\.rows"),
        ('seed = [0, 1]\n"cells.seed" = [2, 3]\n', r"both set cells\.seed"),
        ('"cells" = [{card = "rram"}]\n"cells.state" = ["random"]\n', r"both set cells"),
        ('"array.rows" = [8, 8]\n', r"axes\.array\.rows.*lists 8 twice"),
    ],
)
def test_one_path_one_axis_and_no_value_twice(tmp_path, capsys, axes, match):
    path = _sweep(tmp_path, axes)
    with pytest.raises(ConfigError, match=match):
        load_sweep(path)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "out").exists()


def test_a_huge_grid_is_counted_before_it_is_built(tmp_path):
    axes = "".join(
        f'"{p}" = {{ start = 1, stop = 1000, num = 1000 }}\n'
        for p in ("read.voltage_V", "array.r_wire_row", "array.r_wire_col")
    )
    path = _sweep(tmp_path, axes)
    # refused from the axes' lengths: building the 1e9 points first would exhaust the memory
    with pytest.raises(ConfigError, match=r"gives 1000000000 points; at most 100000"):
        load_sweep(path)


@pytest.mark.parametrize("workers", [0, 257, 10000])
def test_workers_out_of_range_are_refused_before_work(tmp_path, capsys, workers):
    path = _sweep(tmp_path, "seed = [0, 1]\n")
    out = tmp_path / "out"
    try:
        rc = main(["sweep", str(path), "--out", str(out), "--workers", str(workers)])
    except SystemExit as exc:  # argparse's own refusal of a count below 1
        rc = exc.code
    assert rc == 2
    err = capsys.readouterr().err
    assert "--workers" in err.strip().splitlines()[-1]
    assert not (out / "points").exists()


def test_workers_are_capped_at_the_points(tmp_path):
    spec = load_sweep(_sweep(tmp_path, "seed = [0]\n"))
    table, failed = run_sweep(spec, tmp_path / "out", workers=200, progress=False)
    assert failed == 0 and len(table) == 1


@pytest.mark.parametrize(
    "change,what",
    [
        (
            lambda d: (d / "sweep.toml").write_text(
                '[sweep]\nbase = "base.toml"\nkind = "array"\n[axes]\nseed = [0, 1, 2]\n'
            ),
            r"axes\.seed \(values\)",
        ),
        (
            lambda d: (d / "sweep.toml").write_text(
                '[sweep]\nbase = "base.toml"\nkind = "array"\n[axes]\n"cells.seed" = [0, 1]\n'
            ),
            r"axes \(seed -> cells\.seed\)",
        ),
        (
            lambda d: (d / "base.toml").write_text(ARRAY.replace("rows = 8", "rows = 12")),
            r"the contents of .*base\.toml changed",
        ),
        (
            lambda d: (d / "sweep.toml").write_text(
                '[sweep]\nbase = "base.toml"\nkind = "array"\ncombine = "zip"\n'
                "[axes]\nseed = [0, 1]\n"
            ),
            r"combine \('grid' -> 'zip'\)",
        ),
    ],
)
def test_resume_refuses_a_changed_sweep_naming_what_differs(tmp_path, capsys, change, what):
    path = _sweep(tmp_path, "seed = [0, 1]\n")
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--no-progress"]) == 0
    before = sorted(p.name for p in (out / "points").iterdir())
    change(tmp_path)
    capsys.readouterr()
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not the sweep the folder holds" in err
    assert re.search(what, err), err
    assert sorted(p.name for p in (out / "points").iterdir()) == before  # nothing mixed in


def test_resume_of_the_same_sweep_goes_on(tmp_path):
    path = _sweep(tmp_path, "seed = [0, 1]\n")
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--no-progress"]) == 0
    assert main(["sweep", str(path), "--out", str(out), "--resume", "--no-progress"]) == 0
    # and from its own record
    assert (
        main(["sweep", str(out / "config.toml"), "--out", str(out), "--resume", "--no-progress"])
        == 0
    )


def test_sweep_plot_refuses_bad_columns_and_a_damaged_table(tmp_path, capsys):
    path = _sweep(tmp_path, "seed = [0, 1]\n")
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    for extra, fragment in (
        (["--y", "point_id"], "--y ('point_id') is not numeric"),
        (["--y", "nope"], "no metric 'nope' in the results"),
        (["--x", "nope"], "no axis 'nope' in the results"),
    ):
        assert main(["sweep", "plot", str(out), *extra]) == 2
        err = capsys.readouterr().err
        assert fragment in err and err.count("\n") == 1
    (out / "results.parquet").write_bytes(b"PAR1 not really")
    assert main(["sweep", "plot", str(out)]) == 2
    err = capsys.readouterr().err
    assert "cannot be read as Parquet" in err and err.count("\n") == 1

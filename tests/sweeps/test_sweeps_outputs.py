"""``xbar sweep`` never replaces its sweep file or its base config by the run record.

A refused sweep exits 2 with one line on stderr before anything is written: no ``points/``,
no tables, no record, and its inputs byte for byte as they were.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from xbar.cli import main
from xbar.errors import ConfigError
from xbar.sweeps import load_sweep, run_sweep

BASE = """\
# the user's own base config
[array]
rows = 4
cols = 3
r_wire_row = 1.0
r_wire_col = 1.0
[cells]
card = "rram"
state = "random"
seed = 0
[read]
voltage_V = 0.2
"""


def _sweep(folder: Path, *, base: str = "config.toml", name: str = "sweep.toml") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / base).write_text(BASE)
    path = folder / name
    path.write_text(
        f'# my sweep\n[sweep]\nbase = "{base}"\nkind = "array"\n[axes]\nseed = [0, 1]\n'
    )
    return path


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.mark.parametrize("extra", [[], ["--overwrite"], ["--resume"]])
def test_a_base_config_in_the_out_folder_is_kept(tmp_path, capsys, extra):
    st = tmp_path / "st"
    path = _sweep(st)
    before = _snapshot(st)
    assert main(["sweep", str(path), "--out", str(st), "--workers", "1", *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "would overwrite an input" in err
    assert f"{st / 'config.toml'} is the base config ({(st / 'config.toml').resolve()})" in err
    assert _snapshot(st) == before  # no points/, no tables, no record, the base unchanged


def test_a_sweep_file_named_like_the_record_is_kept(tmp_path, capsys):
    st = tmp_path / "st"
    path = _sweep(st, base="base.toml", name="config.toml")
    before = _snapshot(st)
    assert main(["sweep", str(path), "--out", str(st), "--workers", "1"]) == 2
    assert f"{st / 'config.toml'} is the sweep file" in capsys.readouterr().err
    assert _snapshot(st) == before


def test_a_record_target_linked_to_the_base_is_refused(tmp_path):
    path = _sweep(tmp_path / "in", base="base.toml")
    out = tmp_path / "out"
    out.mkdir()
    (out / "run.json").symlink_to(tmp_path / "in" / "base.toml")
    spec = load_sweep(path)
    with pytest.raises(ConfigError, match=r"run\.json is the base config"):
        run_sweep(spec, out, workers=1, progress=False)
    assert (tmp_path / "in" / "base.toml").read_text() == BASE
    assert not (out / "points").exists()


def test_the_same_inputs_run_into_another_folder(tmp_path):
    """The check refuses only a folder where the record would land on an input."""
    path = _sweep(tmp_path / "st")
    table, failed = run_sweep(load_sweep(path), tmp_path / "o", workers=1, progress=False)
    assert failed == 0 and len(table) == 2
    assert (tmp_path / "st" / "config.toml").read_text() == BASE
    assert load_sweep(tmp_path / "o" / "config.toml").base == str(
        (tmp_path / "st" / "config.toml").resolve()
    )


def test_fig_s9b_report_pairs_asp_with_power_law_by_seed(tmp_path, capsys):
    import importlib.util

    path = Path(__file__).resolve().parents[2] / "benchmarks" / "fig_s9b_report.py"
    spec = importlib.util.spec_from_file_location("fig_s9b_report", path)
    report = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(report)
    rows = []
    for preset, shift in (("paper", -0.3), ("tuned", 0.0)):
        for seed in range(4):
            base = 0.5 + 0.01 * seed
            for rule, acc in (("asp", base + shift), ("powerlaw", base)):
                rows.append(
                    {
                        "point_id": f"{preset}{seed}",
                        "status": "done",
                        "wall_s": 10.0,
                        "asp.preset": preset,
                        "seed": seed,
                        "rule": rule,
                        "acc_seen": acc,
                        "acc_seen_cl": acc,
                        "decay_removed_winners": 0.4 if preset == "paper" else 0.1,
                    }
                )
    pd.DataFrame(rows).to_csv(tmp_path / "results.csv", index=False)
    assert report.main([str(tmp_path)]) == 0
    out = capsys.readouterr().out
    # a constant per-seed difference: its mean exactly, a zero-width interval; the means of
    # 0.50..0.53 have the half-width t(0.975, 3) * sd / 2 = 3.182 * 0.01291 / 2 = 0.021
    assert (
        "| paper | acc_seen | 0.215 ± 0.021 | 0.515 ± 0.021 | -0.300 [-0.300, -0.300] (n=4)" in out
    )
    assert "| tuned | acc_seen | 0.515 ± 0.021 | 0.515 ± 0.021 | +0.000 [+0.000, +0.000]" in out
    assert "ASP paper − tuned, acc_seen: -0.300 [-0.300, -0.300] (n=4)" in out
    assert "compute: 0.0 h" in out

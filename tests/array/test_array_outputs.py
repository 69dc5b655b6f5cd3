"""``xbar array solve|irdrop`` never overwrite their inputs and never mix two runs in a folder.

Every refusal exits 2 with one line on stderr and leaves the folder byte for byte as it was.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from xbar.cli import main
from xbar.commands.array import ARRAY_RUN_FILES

BASE = """\
[array]
rows = 3
cols = 2
topology = "1R"
r_wire_row = 2.5
r_wire_col = 2.5
r_driver = 1.0
r_sense = 1.0
[cells]
conductance_file = "{g}"
[read]
voltages_file = "v.csv"
"""


def _config(folder: Path, name: str = "array.toml", g: str = "g.csv") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    np.savetxt(folder / g, rng.uniform(1e-6, 1e-4, (3, 2)), delimiter=",", fmt="%.17g")
    np.savetxt(folder / "v.csv", rng.uniform(0, 0.2, (2, 3)), delimiter=",", fmt="%.17g")
    path = folder / name
    path.write_text("# my hand-written config\n" + BASE.format(g=g))
    return path


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _refused(capsys, argv: list[str], *fragments: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    for fragment in fragments:
        assert fragment in err, err
    return err


@pytest.mark.slow
@pytest.mark.parametrize("action", ["solve", "irdrop"])
@pytest.mark.parametrize("overwrite", [[], ["--overwrite"]])
def test_a_config_named_config_toml_is_not_replaced_by_the_record(
    tmp_path, capsys, monkeypatch, action, overwrite
):
    path = _config(tmp_path, "config.toml")
    monkeypatch.chdir(tmp_path)
    before = _snapshot(tmp_path)
    _refused(
        capsys,
        ["array", action, "config.toml", "--out", ".", *overwrite],
        "would overwrite an input",
        f"{Path('.') / 'config.toml'} is the array config ({path.resolve()})",
    )
    assert _snapshot(tmp_path) == before


def test_a_data_file_among_the_outputs_is_refused_even_with_overwrite(tmp_path, capsys):
    """``--overwrite`` removes the earlier run's files: never one that is an input."""
    path = _config(tmp_path, g="currents.csv")
    before = _snapshot(tmp_path)
    for extra in ([], ["--overwrite"]):
        _refused(
            capsys,
            ["array", "solve", str(path), "--out", str(tmp_path), *extra],
            "is the cells.conductance_file",
            "currents.csv",
        )
    assert _snapshot(tmp_path) == before


def test_a_record_target_that_links_to_an_input_is_refused(tmp_path, capsys):
    path = _config(tmp_path / "conf")
    out = tmp_path / "out"
    out.mkdir()
    (out / "config.toml").symlink_to(path)
    before = _snapshot(tmp_path / "conf")
    _refused(capsys, ["array", "solve", str(path), "--out", str(out)], "is the array config")
    # a hard link is the same file too
    (out / "config.toml").unlink()
    os.link(tmp_path / "conf" / "v.csv", out / "run.json")
    _refused(capsys, ["array", "solve", str(path), "--out", str(out)], "is the read.voltages_file")
    assert _snapshot(tmp_path / "conf") == before
    assert not (out / "currents.csv").exists()


def test_an_out_folder_that_links_to_the_inputs_folder_is_refused(tmp_path, capsys):
    path = _config(tmp_path / "conf", "config.toml")
    (tmp_path / "alias").symlink_to(tmp_path / "conf", target_is_directory=True)
    before = _snapshot(tmp_path / "conf")
    _refused(
        capsys,
        ["array", "irdrop", str(path), "--out", str(tmp_path / "alias")],
        "is the array config",
    )
    assert _snapshot(tmp_path / "conf") == before


def test_solve_then_irdrop_into_one_folder_needs_overwrite_which_replaces_the_solve(
    tmp_path, capsys
):
    path = _config(tmp_path / "conf")
    out = tmp_path / "o"
    assert main(["array", "solve", str(path), "--out", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    before = _snapshot(out)
    capsys.readouterr()
    _refused(
        capsys,
        ["array", "irdrop", str(path), "--out", str(out)],
        "holds an earlier run's results (currents.csv, config.toml, run.json)",
        "--overwrite",
    )
    assert _snapshot(out) == before
    assert main(["array", "irdrop", str(path), "--out", str(out), "--overwrite"]) == 0
    left = {p.name for p in out.iterdir()}
    # the solve's result is gone; what is left is the irdrop's files, its record and the
    # file no array command writes
    assert "currents.csv" not in left
    assert left == {
        "irdrop.csv",
        "ir_drop.csv",
        "ir_drop.png",
        "column_error.png",
        "config.toml",
        "run.json",
        "notes.txt",
    }
    assert (out / "notes.txt").read_text() == "mine"
    info = json.loads((out / "run.json").read_text())
    assert info["command"].startswith("xbar array irdrop ") and info["read"] == 0
    # and back: a solve replaces every irdrop file
    assert main(["array", "solve", str(path), "--out", str(out), "--overwrite"]) == 0
    assert {p.name for p in out.iterdir()} == {
        "currents.csv",
        "config.toml",
        "run.json",
        "notes.txt",
    }


def test_the_same_solve_again_is_refused_without_overwrite(tmp_path, capsys):
    path = _config(tmp_path / "conf")
    out = tmp_path / "o"
    assert main(["array", "solve", str(path), "--out", str(out)]) == 0
    first = (out / "currents.csv").read_text()
    capsys.readouterr()
    _refused(capsys, ["array", "solve", str(path), "--out", str(out)], "--overwrite")
    assert main(["array", "solve", str(path), "--out", str(out), "--overwrite"]) == 0
    assert (out / "currents.csv").read_text() == first


@pytest.mark.parametrize(
    ("command", "fragment"),
    [
        ("xbar run exp.toml --out o", "holds the results of another command (`xbar run"),
        ("xbar device pulses rram --out o", "`xbar device pulses rram --out o`"),
        (None, "does not say which command wrote it"),
    ],
)
def test_another_commands_folder_is_refused_even_with_overwrite(
    tmp_path, capsys, command, fragment
):
    path = _config(tmp_path / "conf")
    out = tmp_path / "o"
    out.mkdir()
    (out / "config.toml").write_text("[experiment]\n")
    (out / "run.json").write_text(json.dumps({"command": command}))
    (out / "metrics.csv").write_text("rule,seed\n")
    before = _snapshot(out)
    for action in ("solve", "irdrop"):
        for extra in ([], ["--overwrite"]):
            _refused(
                capsys, ["array", action, str(path), "--out", str(out), *extra], fragment, "o: "
            )
    assert _snapshot(out) == before


def test_an_older_versions_array_folder_is_cleared_by_overwrite(tmp_path, capsys):
    """``config.resolved.toml`` and ``cell_voltage.png`` are the names older versions wrote."""
    path = _config(tmp_path / "conf")
    out = tmp_path / "o"
    out.mkdir()
    (out / "config.resolved.toml").write_text("[array]\n")
    (out / "cell_voltage.png").write_bytes(b"\x89PNG")
    _refused(
        capsys,
        ["array", "irdrop", str(path), "--out", str(out)],
        "(config.resolved.toml, cell_voltage.png)",
    )
    assert main(["array", "irdrop", str(path), "--out", str(out), "--overwrite"]) == 0
    assert not (out / "config.resolved.toml").exists()
    assert not (out / "cell_voltage.png").exists()


def test_every_file_an_array_command_writes_is_a_run_file(tmp_path):
    """What ``--overwrite`` removes covers all that solve and irdrop write."""
    path = _config(tmp_path / "conf")
    written: set[str] = set()
    for action in ("solve", "irdrop"):
        out = tmp_path / action
        assert main(["array", action, str(path), "--out", str(out)]) == 0
        written |= {p.name for p in out.iterdir()}
    assert written <= set(ARRAY_RUN_FILES)


def test_overwrite_is_in_the_help_with_its_default(capsys):
    for action in ("solve", "irdrop"):
        with pytest.raises(SystemExit):
            main(["array", action, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        assert "--overwrite replace an earlier array run's results in DIR (default: refuse" in text

"""The output-folder checks every command shares (:mod:`xbar.records`): no record lands on
an input, and a used folder is replaced only when asked and only when it is the same
command's."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from xbar.cli import main
from xbar.errors import ConfigError
from xbar.records import RECORD_FILES, prepare_out, refuse_input_targets

SMALL_RUN = """\
# my experiment
[experiment]
name = "small"
rules = ["stdp"]
seeds = [0]
[data]
source = "digits"
assign_per_class = 5
test_per_class = 5
[network]
n_exc = 3
[[tasks]]
classes = [0]
count = 4
"""


def test_a_target_is_refused_by_path_symlink_or_hard_link(tmp_path, monkeypatch):
    inp = tmp_path / "in.toml"
    inp.write_text("x")
    out = tmp_path / "out"
    out.mkdir()
    refuse_input_targets(out, {"config": inp, "card file": None})  # nothing in the way
    (out / "config.toml").symlink_to(inp)
    with pytest.raises(ConfigError, match=r"config\.toml is the config \(.*in\.toml\)"):
        refuse_input_targets(out, {"config": inp})
    (out / "config.toml").unlink()
    os.link(inp, out / "run.json")
    with pytest.raises(ConfigError, match=r"run\.json is the config"):
        refuse_input_targets(out, {"config": inp})
    # only the files named are checked
    refuse_input_targets(out, {"config": inp}, files=["config.toml"])
    # a relative input that resolves to a target
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError, match="is the data file"):
        refuse_input_targets(
            "out", {"data file": Path("out/../out/results.csv")}, files=["results.csv"]
        )
    assert inp.read_text() == "x"


def test_prepare_out_refuses_replaces_or_passes(tmp_path):
    out = tmp_path / "o"
    files = ("a.csv", *RECORD_FILES)
    prepare_out(out, files, command="xbar thing", overwrite=False)  # no folder yet: fine
    out.mkdir()
    (out / "other.txt").write_text("kept")
    prepare_out(out, files, command="xbar thing", overwrite=False)  # nothing of ours: fine
    (out / "a.csv").write_text("1")
    (out / "run.json").write_text(json.dumps({"command": "xbar thing do --out o"}))
    with pytest.raises(ConfigError, match=r"earlier run's results \(a\.csv, run\.json\)"):
        prepare_out(out, files, command="xbar thing", overwrite=False)
    prepare_out(out, files, command="xbar thing", overwrite=True)
    assert sorted(p.name for p in out.iterdir()) == ["other.txt"]
    # a prefix of another command's name is not that command
    (out / "run.json").write_text(json.dumps({"command": "xbar thingy --out o"}))
    with pytest.raises(ConfigError, match="another command"):
        prepare_out(out, files, command="xbar thing", overwrite=True)
    (out / "run.json").write_text(json.dumps({"command": None}))
    with pytest.raises(ConfigError, match="does not say which command"):
        prepare_out(out, files, command="xbar thing", overwrite=True)
    assert (out / "run.json").exists()


def test_a_device_run_from_its_own_record_into_its_folder_is_refused(tmp_path, capsys):
    """``xbar device pulses o/config.toml --out o --overwrite`` would remove the card it reads."""
    out = tmp_path / "o"
    args = ["device", "pulses", "rram", "--potentiate", "2", "--depress", "2"]
    assert main([*args, "--out", str(out)]) == 0
    card = (out / "config.toml").read_bytes()
    capsys.readouterr()
    rerun = ["device", "pulses", str(out / "config.toml"), "--potentiate", "2", "--depress", "2"]
    assert main([*rerun, "--out", str(out), "--overwrite"]) == 2
    assert "config.toml is the card file" in capsys.readouterr().err
    assert (out / "config.toml").read_bytes() == card
    assert main([*rerun, "--out", str(tmp_path / "again")]) == 0


@pytest.mark.parametrize("extra", [[], ["--overwrite"], ["--resume"]])
def test_xbar_run_keeps_a_config_named_config_toml(tmp_path, capsys, monkeypatch, extra):
    (tmp_path / "config.toml").write_text(SMALL_RUN)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "config.toml", "--out", ".", "--no-progress", *extra]) == 2
    err = capsys.readouterr().err
    assert "config.toml is the config" in err and err.count("\n") == 1
    assert (tmp_path / "config.toml").read_text() == SMALL_RUN
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.toml"]


def test_overwrite_is_not_fooled_by_global_options_or_a_user_s_config(tmp_path, capsys):
    out = tmp_path / "p"
    args = ["device", "pulses", "rram", "--potentiate", "2", "--depress", "2", "--out", str(out)]
    assert main(["--debug", *args]) == 0
    assert main([*args, "--overwrite"]) == 0  # the record's `xbar --debug device ...` is ours
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "config.toml").write_text("# my own config\n")
    capsys.readouterr()
    args[-1] = str(mine)
    assert main([*args, "--overwrite"]) == 2
    assert "no run record (run.json) accounts for" in capsys.readouterr().err
    assert (mine / "config.toml").read_text() == "# my own config\n"


def test_xbar_run_never_overwrites_another_command_s_folder(tmp_path, capsys):
    out = tmp_path / "p"
    assert (
        main(["device", "pulses", "rram", "--potentiate", "2", "--depress", "2", "--out", str(out)])
        == 0
    )
    before = sorted(p.name for p in out.iterdir())
    cfg = tmp_path / "c.toml"
    cfg.write_text(SMALL_RUN)
    capsys.readouterr()
    assert main(["run", str(cfg), "--out", str(out), "--no-progress", "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "holds the results of another command (`xbar device pulses" in err
    assert sorted(p.name for p in out.iterdir()) == before

"""No result silently lost or mixed: resume checks its folder, a used folder is refused, no
output overwrites an input.  Table-driven: each case, its command, the exit code and a
fragment of the one-line message."""

from __future__ import annotations

import json
import shutil
import tomllib
from pathlib import Path

import pytest

from xbar.cli import main
from xbar.tomlwrite import dumps

REPO = Path(__file__).resolve().parents[2]
SMALL_RUN = (REPO / "tests" / "small_run.toml").read_text()


def _cfg(tmp: Path, name: str = "c.toml", **changes) -> Path:
    doc = tomllib.loads(SMALL_RUN)
    for path, value in changes.items():
        node = doc
        *head, last = path.split("__")
        for p in head:
            node = node[int(p)] if isinstance(node, list) else node[p]
        node[last] = value
    f = tmp / name
    f.write_text(dumps(doc))
    return f


def _run(cfg: Path, out: Path, *extra: str) -> int:
    return main(["run", str(cfg), "--out", str(out), "--no-progress", *extra])


@pytest.mark.parametrize(
    "changes,fragment",
    [
        ({"tasks__0__count": 5}, "differs in tasks[0].count"),
        ({"tasks__1__classes": [2]}, "differs in tasks[1].classes"),
        ({"network__n_exc": 4}, "differs in network.n_exc"),
    ],
)
def test_resume_refuses_another_config(tmp_path, capsys, done_run, changes, fragment):
    _, out = done_run
    before = (out / "metrics.csv").read_bytes()
    capsys.readouterr()
    assert _run(_cfg(tmp_path, "other.toml", **changes), out, "--resume") == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1
    assert (out / "metrics.csv").read_bytes() == before


def test_resume_refuses_a_finished_rule_whose_parameters_changed(tmp_path, capsys, done_run):
    _, out = done_run
    before = (out / "metrics.csv").read_bytes()
    other = _cfg(tmp_path, "other.toml")
    other.write_text(other.read_text() + "\n[stdp]\neta_post = 0.02\n")
    capsys.readouterr()
    assert _run(other, out, "--resume") == 2
    err = capsys.readouterr().err
    assert "differs in stdp.eta_post" in err and err.count("\n") == 1
    assert (out / "metrics.csv").read_bytes() == before
    # a rule the earlier run did not have may bring its own table
    more = _cfg(tmp_path, "more.toml", experiment__rules=["stdp", "asp"])
    more.write_text(more.read_text() + "\n[asp]\ntau_leak_s = 500.0\n")
    assert _run(more, out, "--resume") == 0
    # a resume that leaves asp out keeps its rows and its table in the record, so that
    # bringing asp back with other parameters is refused
    assert _run(_cfg(tmp_path, "stdp_only.toml"), out, "--resume") == 0
    record = json.loads((out / "run.json").read_text())
    assert record["config"]["asp"]["tau_leak_s"] == 500.0
    again = _cfg(tmp_path, "again.toml", experiment__rules=["stdp", "asp"])
    again.write_text(again.read_text() + "\n[asp]\ntau_leak_s = 900.0\n")
    before = (out / "metrics.csv").read_bytes()
    capsys.readouterr()
    assert _run(again, out, "--resume") == 2
    assert "differs in asp.tau_leak_s" in capsys.readouterr().err
    assert (out / "metrics.csv").read_bytes() == before


def test_resume_may_add_seeds_and_rules_and_its_summary_covers_every_row(
    tmp_path, capsys, done_run
):
    _, out = done_run
    capsys.readouterr()
    more = _cfg(tmp_path, "more.toml", experiment__seeds=[0, 1])
    assert _run(more, out, "--resume") == 0
    printed = capsys.readouterr().out
    assert "stdp         0" in printed and "stdp         1" in printed  # both seeds shown


@pytest.mark.parametrize(
    "damage,fragment",
    [
        (lambda t: t.replace("\n", "\n1,2,3\n", 2), "fields, not"),  # a cut row
        (lambda t: "rule,seed,oops\n" + t.split("\n", 1)[1], "another header"),
        (lambda t: t.replace("\nstdp,0,", "\nstdp,zero,", 1), "is not an integer"),
        (lambda t: "\x00\x01\xff" + t, "not a text CSV file"),
    ],
)
def test_a_damaged_metrics_file_is_refused_and_left_alone(
    tmp_path, capsys, done_run, damage, fragment
):
    cfg, out = done_run
    path = out / "metrics.csv"
    text = path.read_text()
    bad = damage(text)
    path.write_bytes(bad.encode("latin-1") if "\xff" in bad else bad.encode())
    before = path.read_bytes()
    capsys.readouterr()
    assert _run(cfg, out, "--resume") == 2
    assert fragment in capsys.readouterr().err
    assert path.read_bytes() == before


def test_a_last_row_cut_by_an_interrupted_write_is_not_finished(tmp_path, done_run):
    cfg, out = done_run
    path = out / "metrics.csv"
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][:10])  # the last task's row half written
    assert _run(cfg, out, "--resume") == 0
    again = path.read_text().splitlines()
    assert len(again) == len(lines) and again[-1] == lines[-1].rstrip("\n")  # redone


def test_a_used_folder_needs_resume_or_overwrite(tmp_path, capsys, done_run):
    cfg, out = done_run
    stale = out / "weights_asp_task7.png"
    stale.write_bytes(b"old")
    capsys.readouterr()
    assert _run(cfg, out) == 2
    err = capsys.readouterr().err
    assert "earlier run" in err and "--resume" in err and "--overwrite" in err
    assert _run(cfg, out, "--resume", "--overwrite") == 2
    assert _run(cfg, out, "--overwrite") == 0
    assert not stale.exists()  # no stale weight map beside the new config


@pytest.mark.parametrize(
    "field,value,fragment",
    [
        ("experiment__seeds", [0, 1, 0], "experiment.seeds lists 0 more than once"),
        (
            "experiment__rules",
            ["stdp", "asp", "stdp"],
            "experiment.rules lists stdp more than once",
        ),
    ],
)
def test_duplicate_seeds_or_rules_are_refused(tmp_path, capsys, field, value, fragment):
    assert _run(_cfg(tmp_path, **{field: value}), tmp_path / "o") == 2
    assert fragment in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_outputs_never_overwrite_inputs(tmp_path, capsys):
    arrays = tmp_path / "arrays"
    shutil.copytree(REPO / "examples" / "arrays", arrays)
    cfg = arrays / "small_1r.toml"
    g = arrays / "g_16x8.csv"
    before = {p: p.read_bytes() for p in (cfg, g)}
    for target in (cfg, g):
        assert main(["netlist", str(cfg), "--out", str(target)]) == 2
        assert "would overwrite an input" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in (cfg, g)} == before
    data = tmp_path / "relax.csv"
    data.write_text("time_s,condition,conductance_S\n0,h2,1e-5\n1,h2,0.9e-5\n")
    kept = data.read_bytes()
    assert main(["device", "fit", str(data), "--out", str(data)]) == 2
    assert "would overwrite the input" in capsys.readouterr().err
    assert data.read_bytes() == kept


def test_command_line_overrides_obey_the_config_rules(tmp_path, capsys):
    cfg = _cfg(tmp_path)
    assert _run(cfg, tmp_path / "o", "--rules", "stdp,stdp") == 2
    err = capsys.readouterr().err
    assert "--rules: rules lists stdp more than once" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def test_resume_from_the_folder_s_own_record_and_a_table_of_a_rule_with_no_finished_rows(
    tmp_path, capsys
):
    cfg = _cfg(tmp_path, experiment__rules=["stdp", "asp"])
    out = tmp_path / "out"
    assert _run(cfg, out) == 0
    # the folder's own config.toml resumes it (nothing left to run)
    assert _run(out / "config.toml", out, "--resume") == 0
    # as if killed before asp finished: only stdp's rows are kept, so asp may change
    lines = (out / "metrics.csv").read_text().splitlines(keepends=True)
    header = lines[0].split(",")
    rule_at = header.index("rule")
    (out / "metrics.csv").write_text(
        "".join([lines[0], *[r for r in lines[1:] if r.split(",")[rule_at] != "asp"]])
    )
    changed = _cfg(tmp_path, "changed.toml", experiment__rules=["stdp", "asp"])
    changed.write_text(changed.read_text() + "\n[asp]\ntau_leak_s = 700.0\n")
    capsys.readouterr()
    assert _run(changed, out, "--resume") == 0, capsys.readouterr().err


def test_a_data_source_and_a_seed_out_of_range_are_named(tmp_path, capsys):
    bad = _cfg(tmp_path, "bad.toml", data__source="nonsense:x")
    assert _run(bad, tmp_path / "o") == 2
    assert "bad.toml: data.source must be 'digits' or 'mnist:DIR'" in capsys.readouterr().err
    assert _run(_cfg(tmp_path), tmp_path / "o", "--seed", str(2**64)) == 2
    assert "--seed" in capsys.readouterr().err


# -- --overwrite never loses the earlier results to a failed run ------------------------------


def _files(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def _failing_after_one_task(monkeypatch, exc: BaseException) -> None:
    from xbar.experiments import sequential

    real = sequential.append_task
    calls = []

    def append_then_fail(*args, **kwargs):
        real(*args, **kwargs)
        calls.append(1)
        raise exc

    monkeypatch.setattr(sequential, "append_task", append_then_fail)


def test_a_failed_overwrite_puts_the_earlier_run_back(tmp_path, monkeypatch):
    cfg, out = _cfg(tmp_path), tmp_path / "out"
    assert _run(cfg, out) == 0
    before = _files(out)
    _failing_after_one_task(monkeypatch, RuntimeError("disk on fire"))
    with pytest.raises(RuntimeError, match="disk on fire"):
        _run(_cfg(tmp_path, "d.toml", network__n_exc=4), out, "--overwrite")
    assert _files(out) == before  # the earlier run, whole; nothing of the failed one


def test_an_interrupted_overwrite_keeps_both(tmp_path, monkeypatch, capsys):
    cfg, out = _cfg(tmp_path), tmp_path / "out"
    assert _run(cfg, out) == 0
    earlier = (out / "metrics.csv").read_bytes()
    _failing_after_one_task(monkeypatch, KeyboardInterrupt())
    assert _run(cfg, out, "--overwrite") == 130
    assert "kept in" in capsys.readouterr().err
    assert (out / ".xbar-earlier" / "metrics.csv").read_bytes() == earlier
    assert (out / "metrics.csv").is_file()  # what the interrupted run computed


def test_a_successful_overwrite_leaves_nothing_aside(tmp_path):
    cfg, out = _cfg(tmp_path), tmp_path / "out"
    assert _run(cfg, out) == 0
    assert _run(_cfg(tmp_path, "d.toml", network__n_exc=4), out, "--overwrite") == 0
    assert not (out / ".xbar-earlier").exists()
    assert json.loads((out / "run.json").read_text())["config"]["network"]["n_exc"] == 4


def test_a_failed_sweep_overwrite_puts_the_earlier_sweep_back(tmp_path, monkeypatch):
    base = _cfg(tmp_path, "base.toml")
    sweep = tmp_path / "s.toml"
    sweep.write_text(f'[sweep]\nbase = "{base}"\n[axes]\nseed = [0, 1]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(sweep), "--out", str(out), "--no-progress", "--workers", "1"]) == 0
    before = _files(out)
    from xbar.sweeps import engine

    def broken(*args, **kwargs):
        raise RuntimeError("scheduler lost")

    monkeypatch.setattr(engine, "_local", broken)
    with pytest.raises(RuntimeError, match="scheduler lost"):
        main(["sweep", str(sweep), "--out", str(out), "--no-progress", "--overwrite"])
    assert _files(out) == before

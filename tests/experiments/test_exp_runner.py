"""The pieces of ``xbar run``: a per-(rule, seed) runner that writes nothing, the run record,
and the command's help and rule check."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import re

import numpy as np
import pytest

from xbar import records
from xbar.cli import build_parser, main
from xbar.commands.argtypes import DefaultsFormatter
from xbar.errors import ConfigError
from xbar.experiments import results, runner
from xbar.experiments.config import config_from_dict, load_config
from xbar.experiments.sequential import run_experiment
from xbar.learning.rules import rule_from_dict
from xbar.tomlwrite import dumps

DOC = {
    "experiment": {"name": "tiny", "rules": ["stdp", "asp"], "seeds": [0, 4]},
    "data": {"source": "digits", "assign_per_class": 5, "test_per_class": 5},
    "network": {"n_exc": 4},
    "tasks": [{"classes": [0], "count": 5}, {"classes": [1, 2], "count": 6, "order": "shuffle"}],
}


def _cfg(**experiment):
    doc = {**DOC, "experiment": {**DOC["experiment"], **experiment}}
    return dataclasses.replace(config_from_dict(doc, source="tiny.toml"), figures=False)


def _files(folder):
    return sorted(p.relative_to(folder) for p in folder.rglob("*"))


def test_the_runner_writes_nothing_and_repeats_itself(tmp_path, monkeypatch):
    cfg = _cfg()
    monkeypatch.chdir(tmp_path)  # a stray relative write would land here
    data = runner.prepare_data(cfg)
    one = runner.run_group(cfg, data, ("asp", 4, ""), snapshots=True)
    two = runner.run_group(cfg, data, ("asp", 4, ""), snapshots=True)
    assert _files(tmp_path) == []
    assert [r["task"] for r in one.rows] == [0, 1]
    assert one.rows == two.rows and one.neurons == two.neurons
    assert np.array_equal(one.weights, two.weights)
    for a, b in zip(one.tasks, two.tasks, strict=True):
        assert np.array_equal(a.weights, b.weights)
        assert np.array_equal(a.assignments, b.assignments)
    # a task's snapshot is its own: the second task's training did not change the first's
    assert not np.array_equal(one.tasks[0].weights, one.tasks[1].weights)
    assert len(one.neurons) == 2 * cfg.network.n_exc


def test_a_run_writes_exactly_the_runners_results(tmp_path):
    """run_experiment adds files only: its rows are the runner's, group by group."""
    cfg = _cfg()
    written = run_experiment(cfg, tmp_path, progress=False)
    data = runner.prepare_data(cfg)
    expected = [r for g in runner.run_groups(cfg) for r in runner.run_group(cfg, data, g).rows]
    assert written == expected
    on_disk = results.read_metrics(
        tmp_path / "metrics.csv", results.metric_columns(cfg), len(cfg.tasks)
    )
    assert on_disk == [{k: str(r[k]) for k in results.metric_columns(cfg)} for r in expected]
    with open(tmp_path / "neurons.csv", newline="") as fh:
        neurons = list(csv.DictReader(fh))
    assert len(neurons) == len(expected) * cfg.network.n_exc


def test_each_seed_is_its_own_stream(tmp_path):
    """A (rule, seed) run does not depend on which other runs the config holds."""
    both = _cfg()
    alone = _cfg(seeds=[4], rules=["asp"])
    got = runner.run_group(alone, runner.prepare_data(alone), ("asp", 4, "")).rows
    want = runner.run_group(both, runner.prepare_data(both), ("asp", 4, "")).rows
    assert got == want


def test_run_json_and_config_toml_are_the_record_format(tmp_path):
    cfg_path = tmp_path / "tiny.toml"
    cfg_path.write_text(dumps({**DOC, "output": {"figures": False}}))
    out = tmp_path / "out"
    argv = ["run", str(cfg_path), "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    assert all((out / name).is_file() for name in records.RECORD_FILES)
    info = records.read_record(out)
    assert {"xbar_version", "command", "config_hash", "config", "seeds", "rules"} <= set(info)
    assert info["command"] == records.command_line(argv)
    assert info["seeds"] == [0, 4] and info["rules"] == ["stdp", "asp"]
    assert info["config"]["run"]["n_inputs"] == 64
    # the hash is the records' hash of what a resume compares (seeds, rules, [run] left out)
    assert info["config_hash"] == records.config_hash(results.comparable(info["config"]))
    assert info["config_hash"] == results.config_hash(info["config"])
    assert info["config_hash"] != records.config_hash(info["config"])
    # config.toml is the same config and runs again
    again = load_config(out / "config.toml")
    assert again.seeds == (0, 4) and again.network.n_exc == 4
    assert results.config_hash(again.to_dict()) == info["config_hash"]


def test_the_hash_ignores_what_a_resume_may_change():
    doc = _cfg().to_dict()
    other = _cfg(seeds=[7], rules=["powerlaw"]).to_dict()
    assert results.config_hash(doc) == results.config_hash(other)
    changed = {**doc, "network": {**doc["network"], "n_exc": 5}}
    assert results.config_hash(changed) != results.config_hash(doc)


def test_a_folder_written_before_the_shared_record_resumes(tmp_path):
    """A run.json without ``command`` (written by an earlier xbar) is still resumed."""
    cfg = _cfg(rules=["stdp"])
    run_experiment(cfg, tmp_path, progress=False)
    info = json.loads((tmp_path / "run.json").read_text())
    del info["command"]
    (tmp_path / "run.json").write_text(json.dumps(info, indent=1))
    before = (tmp_path / "metrics.csv").read_text().splitlines()
    more = _cfg(rules=["stdp", "asp"])
    added = run_experiment(more, tmp_path, resume=True, progress=False)
    assert {r["rule"] for r in added} == {"asp"}
    after = (tmp_path / "metrics.csv").read_text().splitlines()
    assert after[: len(before)] == before and len(after) == len(before) + len(added)
    assert "command" in records.read_record(tmp_path)


def test_an_unknown_rule_gets_the_rules_own_message(tmp_path, capsys):
    cfg_path = tmp_path / "tiny.toml"
    cfg_path.write_text(dumps(DOC))
    with pytest.raises(ConfigError) as exc:
        rule_from_dict("stpd", source="--rules")
    assert main(["run", str(cfg_path), "--out", str(tmp_path / "o"), "--rules", "stdp,stpd"]) == 2
    err = capsys.readouterr().err
    assert str(exc.value) in err and "did you mean 'stdp'" in err and err.count("\n") == 1
    assert not (tmp_path / "o").exists()


def _run_parser() -> argparse.ArgumentParser:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["run"]


def test_every_option_of_run_says_what_it_is_and_its_default():
    parser = _run_parser()
    fmt = DefaultsFormatter("xbar run")
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        text = fmt._expand_help(action)
        assert len(text.split()) >= 3, action.dest
        if action.option_strings:
            assert "default" in text or "required" in text, (action.dest, text)
            if action.nargs != 0:
                assert re.fullmatch(r"[A-Z][A-Z0-9_]*", action.metavar), action.metavar


def test_run_help_defines_the_metrics():
    text = _run_parser().format_help()
    for name in (
        "acc_seen",
        "acc_latest",
        "forgetting",
        "acc_seen_cl",
        "forgetting_cl",
        "acc_<c>",
        "n_pattern_<c>",
    ):
        assert re.search(rf"^  {re.escape(name)}[ ,]", text, re.M), name
    assert re.search(r"^  acc_seen after task 0$", text, re.M)
    assert max(len(line) for line in text.splitlines()) <= 80


def test_seen_classes_in_order_of_first_appearance():
    from types import SimpleNamespace

    from xbar.experiments.runner import seen_classes

    tasks = [SimpleNamespace(classes=c) for c in ([0, 1], [1, 2], [0, 3])]
    assert seen_classes(tasks, -1) == []
    assert seen_classes(tasks, 0) == [0, 1]
    assert seen_classes(tasks, 2) == [0, 1, 2, 3]

"""Experiment configs and ``xbar run``: every example config runs at a small size."""

from __future__ import annotations

import csv
import tomllib
from pathlib import Path

import pytest

from xbar.cli import main
from xbar.errors import ConfigError
from xbar.experiments.config import config_from_dict, load_config
from xbar.tomlwrite import dumps

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = sorted((REPO / "examples").glob("*.toml"))
SNN_EXAMPLES = [p for p in EXAMPLES if p.name.startswith(("sequential", "shuffled", "mnist"))]


def _small(path: Path, tmp: Path, count: int = 12, n_exc: int | None = None) -> Path:
    doc = tomllib.loads(path.read_text())
    for t in doc["tasks"]:
        t["count"] = min(t["count"], count)
    doc["experiment"]["seeds"] = doc["experiment"].get("seeds", [0])[:1]
    doc.setdefault("data", {})["assign_per_class"] = 10
    doc["data"]["test_per_class"] = 10
    if n_exc is not None:
        doc.setdefault("network", {})["n_exc"] = min(doc["network"].get("n_exc", 100), n_exc)
    src = doc["data"].get("source", "digits")
    if src.startswith("mnist:"):
        rel = src[len("mnist:") :]
        doc["data"]["source"] = "mnist:" + str((path.parent / rel).resolve())
    card = doc.get("synapses", {}).get("card", "")
    if "/" in card or card.endswith(".toml"):
        doc["synapses"]["card"] = str((path.parent / card).resolve())
    out = tmp / path.name
    out.write_text(dumps(doc))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("example", SNN_EXAMPLES, ids=lambda p: p.name)
def test_example_config_runs_small(example, tmp_path, capsys):
    cfg = load_config(example)  # the shipped file itself validates
    if cfg.data.startswith("mnist:") and not Path(cfg.data[6:]).is_dir():
        pytest.skip(f"{cfg.data} not present (the examples on the embedded digits still run)")
    small = _small(example, tmp_path, n_exc=20)
    out = tmp_path / "out"
    assert main(["run", str(small), "--out", str(out), "--no-progress"]) == 0
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    n_tasks = len(cfg.tasks)
    kinds = 1 + int(cfg.synapses is not None and cfg.synapses.compare_ideal)
    assert len(rows) == n_tasks * len(cfg.rules) * kinds
    for col in ("rule", "seed", "task", "classes_seen", "acc_seen", "acc_latest", "forgetting"):
        assert col in rows[0]
    assert [c for c in rows[0] if c.startswith("acc_") and c[4:].isdigit()] == [
        f"acc_{c}" for c in sorted(cfg.classes)
    ]
    for r in cfg.rules:
        for k in range(n_tasks):
            assert (out / f"weights_{r}_task{k}.png").stat().st_size > 1000
    # config.toml is complete and runs again as a config
    again = load_config(out / "config.toml")
    assert again.network.n_exc <= 20 and again.rules == cfg.rules
    assert "mean acc_seen after the last task" in capsys.readouterr().out


@pytest.mark.slow
def test_overrides_resume_and_rules(tmp_path, capsys):
    small = _small(REPO / "examples" / "sequential_digits.toml", tmp_path, count=8)
    out = tmp_path / "o"
    assert (
        main(
            [
                "run",
                str(small),
                "--out",
                str(out),
                "--seed",
                "3",
                "--rules",
                "stdp",
                "--no-progress",
            ]
        )
        == 0
    )
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    assert {r["rule"] for r in rows} == {"stdp"} and {r["seed"] for r in rows} == {"3"}
    assert rows[-1]["classes_seen"] == "0 1 2"
    # resume keeps the finished run and adds the new rule only
    assert (
        main(
            [
                "run",
                str(small),
                "--out",
                str(out),
                "--seed",
                "3",
                "--rules",
                "stdp,asp",
                "--resume",
                "--no-progress",
            ]
        )
        == 0
    )
    rows2 = list(csv.DictReader(open(out / "metrics.csv")))
    assert rows2[:3] == rows and {r["rule"] for r in rows2[3:]} == {"asp"}
    # same seed, same numbers
    out2 = tmp_path / "o2"
    main(["run", str(small), "--out", str(out2), "--seed", "3", "--rules", "stdp", "--no-progress"])
    assert list(csv.DictReader(open(out2 / "metrics.csv"))) == rows


def test_cli_errors_are_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[network]\nn_exc = 9\nt_presnt_s = 0.3\n[[tasks]]\nclasses = [0]\ncount = 3\n")
    assert main(["run", str(bad), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "network.t_presnt_s" in err and "did you mean 't_present_s'" in err
    assert err.count("\n") == 1
    good = _small(REPO / "examples" / "sequential_digits.toml", tmp_path)
    assert main(["run", str(good), "--out", str(tmp_path / "y"), "--rules", "stpd"]) == 2
    assert "did you mean 'stdp'" in capsys.readouterr().err
    assert main(["run", str(good), "--out", str(tmp_path / "y"), "--data", "cifar"]) == 2


@pytest.mark.parametrize(
    "doc,field",
    [
        ({"tasks": []}, "tasks"),
        ({"tasks": [{"classes": [0], "count": 0}]}, "tasks[0].count"),
        ({"tasks": [{"classes": ["a"], "count": 2}]}, "tasks[0].classes[0]"),
        ({"tasks": [{"classes": [], "count": 2}]}, "tasks[0].classes"),
        ({"tasks": [{"classes": [0], "count": 2, "ordr": "index"}]}, "tasks[0].ordr"),
        (
            {"tasks": [{"classes": [0], "count": 2}], "experiment": {"rules": ["stdp", "stdp"]}},
            "experiment.rules",
        ),
        (
            {"tasks": [{"classes": [0], "count": 2}], "experiment": {"rules": ["stpd"]}},
            "experiment.rules[0]",
        ),
        ({"tasks": [{"classes": [0], "count": 2}], "netwrok": {}}, "netwrok"),
        (
            {"tasks": [{"classes": [0], "count": 2}], "network": {"v_reset_exc_V": -0.01}},
            "network.v_reset_exc_V",
        ),
        (
            {"tasks": [{"classes": [0], "count": 2}], "data": {"train_fraction": 1.5}},
            "data.train_fraction",
        ),
        ({"tasks": [{"classes": [0], "count": 2}], "asp": {"post_eps": 0}}, "asp.post_eps"),
        (
            {"tasks": [{"classes": [0], "count": 2}], "experiment": {"seeds": [-1]}},
            "experiment.seeds[0]",
        ),
    ],
)
def test_config_validation_names_the_field(doc, field):
    with pytest.raises(ConfigError) as exc:
        config_from_dict(doc, source="x.toml")
    assert exc.value.field == field


def test_data_fetch_command_offline(tmp_path, capsys, monkeypatch):
    import hashlib

    from xbar.data import fetch as fetch_mod

    site = tmp_path / "site"
    site.mkdir()
    sums = {}
    for name in fetch_mod.MNIST_SHA256:
        payload = name.encode() * 10
        (site / name).write_bytes(payload)
        sums[name] = hashlib.sha256(payload).hexdigest()
    monkeypatch.setattr(fetch_mod, "MNIST_SHA256", sums)
    assert main(["data", "fetch", "mnist", str(tmp_path / "dl"), "--base-url", site.as_uri()]) == 0
    assert sorted(p.name for p in (tmp_path / "dl").iterdir()) == sorted(sums)
    (site / "t10k-labels-idx1-ubyte.gz").write_bytes(b"tampered")
    assert main(["data", "fetch", "mnist", str(tmp_path / "dl2"), "--base-url", site.as_uri()]) == 2
    assert "SHA-256 mismatch" in capsys.readouterr().err

"""The generated configuration reference is current and complete; ``xbar config check``."""

from __future__ import annotations

import dataclasses
import re
import typing
from pathlib import Path

import pytest

from xbar.cli import main
from xbar.configref import config_reference

REPO = Path(__file__).resolve().parents[1]
REF = REPO / "docs" / "config-reference.md"


def test_shipped_reference_is_current():
    assert REF.read_text(encoding="utf-8") == config_reference(), (
        "docs/config-reference.md is stale: run "
        "`xbar config reference --out docs/config-reference.md`"
    )


def _records():
    from xbar.array.config import ArrayFile
    from xbar.devices.cards import Card
    from xbar.experiments.config import TABLES
    from xbar.learning.rules import REGISTRY
    from xbar.sweeps.jobs import DeviceJobFile
    from xbar.sweeps.spec import SweepTable
    from xbar.synapses.config import SynapseConfig

    seen: list[type] = []
    todo = [
        *TABLES.values(),
        *(e.params for e in REGISTRY.values()),
        SynapseConfig,
        ArrayFile,
        SweepTable,
        DeviceJobFile,
        Card,
    ]
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.append(cls)
        for tp in typing.get_type_hints(cls).values():
            for arg in (
                tp,
                *typing.get_args(tp),
                *[a for t in typing.get_args(tp) for a in typing.get_args(t)],
            ):
                if isinstance(arg, type) and dataclasses.is_dataclass(arg):
                    todo.append(arg)
    return seen


def test_every_field_has_a_meaning_and_units_match_names():
    text = config_reference()
    for cls in _records():
        for f in dataclasses.fields(cls):
            if not f.init:
                continue
            doc = f.metadata.get("doc", "")
            assert doc.strip(), f"{cls.__name__}.{f.name} has no doc in its spec()"
            # a key row, or a table heading ending in the name
            assert re.search(rf"`{f.name}`|[\[.]{f.name}\]", text), f"{f.name} not listed"
            unit = f.metadata.get("unit", "")
            m = re.search(r"_(s|V|Hz|S|J|ohm|A)$", f.name)
            if m and typing.get_type_hints(cls)[f.name] in (float, float | None):
                assert unit, f"{cls.__name__}.{f.name} names a unit but its spec() has none"


def test_reference_rows_state_the_rule():
    text = config_reference()
    assert "| `t_present_s` | number | 0.35 | s | > 0 |" in text
    assert "| `r_wire_row` | number | 0 | ohm | >= 0 |" in text
    assert '| `rules` | array of string | ["stdp", "asp"] |' in text
    assert "### `[[tasks]]`" in text or "### `[tasks]`" in text


def test_reference_command_writes_the_file(tmp_path, capsys):
    out = tmp_path / "ref.md"
    assert main(["config", "reference", "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == config_reference()


@pytest.mark.parametrize(
    "path",
    sorted((REPO / "examples").glob("*.toml")) + sorted((REPO / "device_models").glob("*.toml")),
    ids=lambda p: p.name,
)
def test_config_check_accepts_every_shipped_file(path, capsys):
    assert main(["config", "check", str(path)]) == 0
    assert capsys.readouterr().out.startswith(f"ok: {path} is a valid ")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        (
            "[network]\nn_exc = 0\n[[tasks]]\nclasses = [0]\ncount = 2\n",
            "network.n_exc must be an integer >= 1 (got 0)",
        ),
        (
            "[data]\ntrain_fraction = 1.0\n[[tasks]]\nclasses = [0]\ncount = 2\n",
            "data.train_fraction must be in (0, 1)",
        ),
        ("[sweep]\nbase = 'x.toml'\ncombine = 'random'\n[axes]\n", "sweep.samples"),
        (
            "[array]\nrows = 2\ncols = 2\nr_sense = -1\n"
            "[cells]\ncard = 'rram'\n[read]\nvoltage_V = 0.1\n",
            "array.r_sense must be >= 0 ohm (got -1.0)",
        ),
        # a misspelt marking table is reported against that kind's tables
        ("[aray]\nrows = 2\n[cells]\ncard = 'rram'\n", "aray unknown table; did you mean 'array'"),
        ("[device]\ncard = 'sno_gas'\nprotocol = 'h2:60s'\ncells = 0\n", "device.cells must be"),
        ("[device]\ncard = 'sno_gas'\n", "device.protocol is required"),
        ("[run]\nbogus = 1\n[[tasks]]\nclasses = [0]\ncount = 2\n", "run.bogus unknown field"),
    ],
)
def test_config_check_names_the_problem(tmp_path, capsys, text, fragment):
    path = tmp_path / "c.toml"
    path.write_text(text)
    assert main(["config", "check", str(path)]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1

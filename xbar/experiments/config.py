"""Experiment configs (TOML) -> frozen dataclasses, validated before any work.

A config has these tables (every field optional unless said)::

    [experiment]   name, rules = ["stdp", "asp"], seeds = [0]
    [data]         source = "digits" | "mnist:DIR", train_fraction = 0.8,
                   assign_per_class = 100, test_per_class = 0 (0: all)
    [network]      any field of xbar.snn.NetworkParams (n_exc, t_present_s, ...)
    [stdp] [powerlaw] [asp]   fields of the rule's parameter class
    [[tasks]]      classes = [0], count = 150, order = "index" | "shuffle"
    [synapses]     a device crossbar as the weight store (xbar.synapses.config; absent:
                   ideal synapses)
    [output]       figures = true

The data are split by index: the first ``train_fraction`` of the images train,
the rest test.  A task presents ``count`` training images of its classes (in
index order, or shuffled with the run's seed; cycled if there are fewer).
After each task the network is frozen, each neuron is assigned a class from
its responses to up to ``assign_per_class`` labelled training images of each
class seen so far, and it is tested on the test images of the seen classes.
A relative ``mnist:DIR`` is resolved against the config file's folder.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from xbar import schema
from xbar.errors import ConfigError
from xbar.learning.rules import RULE_NAMES, RuleParams, rule_from_dict
from xbar.schema import param
from xbar.schemadoc import documented
from xbar.snn.params import NetworkParams
from xbar.synapses.config import SynapseConfig, synapse_config

_TOP = ("experiment", "data", "network", "tasks", "output", "run", "synapses", *RULE_NAMES)
# [run] is written by `xbar run` into config.toml (version, resolved input scaling); it is
# informational and ignored when the file is read back.


@dataclass(frozen=True)
class ExperimentTable:
    """What the experiment is called and which rules and seeds it runs."""

    name: str | None = param(
        None,
        "Name of the experiment (titles of figures and tables).",
        default_text="the config file's name",
    )
    rules: tuple[str, ...] = param(
        ("stdp", "asp"),
        "Learning rules; each runs on every seed.",
        choices=RULE_NAMES,
        min_items=1,
        unique=True,
    )
    seeds: tuple[int, ...] = param(
        (0,),
        "Seeds; one seed fixes every random draw of a run.",
        lo=0,
        hi=2**63 - 1,
        min_items=1,
        unique=True,
    )


@dataclass(frozen=True)
class DataTable:
    """The images and how they are split into training and test sets."""

    source: str = param(
        "digits",
        '"digits" (the embedded 8 x 8 digits) or "mnist:DIR" (MNIST IDX files in '
        "DIR; a relative DIR is relative to the config file's folder).",
    )
    train_fraction: float = param(
        0.8,
        "The first this fraction of the images (by index) train, the rest test.",
        lo=0,
        hi=1,
        lo_open=True,
        hi_open=True,
    )
    assign_per_class: int = param(
        100,
        "Labelled training images per class used to assign neurons their class after each task.",
        lo=1,
    )
    test_per_class: int = param(0, "Test images per class after each task (0: all).", lo=0)

    def check(self) -> list[tuple[str, str]]:
        """``source`` is ``"digits"`` or ``"mnist:DIR"`` with a DIR."""
        if self.source != "digits" and not (
            self.source.startswith("mnist:") and len(self.source) > len("mnist:")
        ):
            return [("source", f"must be 'digits' or 'mnist:DIR' (got {self.source!r})")]
        return []


@documented
@dataclass(frozen=True)
class TaskSpec:
    """One task of a continual-learning run."""

    classes: tuple[int, ...] = param(
        doc="Classes whose training images the task shows.", lo=0, min_items=1, unique=True
    )
    count: int = param(doc="Number of images shown (cycled if the classes have fewer).", lo=1)
    order: str = param(
        "index",
        '"index" (data order) or "shuffle" (seeded by the run\'s seed).',
        choices=("index", "shuffle"),
    )


@dataclass(frozen=True)
class RunInfoTable:
    """What ``xbar run`` writes into the ``config.toml`` of its results: for information
    only, ignored when the file is read back (it is checked, not used)."""

    xbar_version: str = param("", "The xbar version that ran.")
    n_inputs: int = param(0, "Inputs (pixels) of the data.", lo=0)
    n_train_images: int = param(0, "Training images.", lo=0)
    n_test_images: int = param(0, "Test images.", lo=0)
    mean_fill: float = param(0.0, "The data's mean intensity over its maximum.", lo=0, hi=1)
    column_total: float = param(0.0, "The column-normalisation total used.", lo=0)
    input_gain: float = param(0.0, "The input gain used.", lo=0)


@dataclass(frozen=True)
class OutputTable:
    """What a run writes besides its tables."""

    figures: bool = param(True, "Write the accuracy figure and the weight maps (PNG).")


@dataclass(frozen=True)
class ExperimentConfig:
    """A whole experiment, defaults filled in (:func:`load_config` builds it).

    Attributes
    ----------
    name
        The experiment's name (titles of figures and tables).
    data
        The data set: ``"digits"`` or ``"mnist:DIR"``.
    rules
        The learning rules, each run on every seed.
    seeds
        The seeds; one fixes every random draw of a run.
    network
        The network's parameters.
    rule_params
        Rule name -> its parameters.
    tasks
        The tasks, in order.
    train_fraction, assign_per_class, test_per_class
        The data split and the images that label neurons and test them.
    figures
        Whether a run draws its figures.
    synapses
        The device crossbar holding the weights (``None``: ideal synapses).
    source
        The config file.
    """

    name: str
    data: str
    rules: tuple[str, ...]
    seeds: tuple[int, ...]
    network: NetworkParams
    rule_params: dict[str, RuleParams]
    tasks: tuple[TaskSpec, ...]
    train_fraction: float = 0.8
    assign_per_class: int = 100
    test_per_class: int = 0
    figures: bool = True
    synapses: SynapseConfig | None = None
    source: str | None = field(default=None, compare=False)

    @property
    def classes(self) -> tuple[int, ...]:
        """All classes of the tasks, in first-seen order."""
        out: list[int] = []
        for t in self.tasks:
            for c in t.classes:
                if c not in out:
                    out.append(c)
        return tuple(out)

    def with_overrides(
        self,
        *,
        data: str | None = None,
        seed: int | None = None,
        rules: tuple[str, ...] | None = None,
    ) -> ExperimentConfig:
        """A copy with the command-line overrides applied, validated by the rules of the
        ``[experiment]`` and ``[data]`` tables (an error names the option)."""
        cfg = self
        if data is not None:
            schema.build(DataTable, {"source": data}, source="--data", error=ConfigError)
            cfg = dataclasses.replace(cfg, data=data)
        if seed is not None:
            schema.build(ExperimentTable, {"seeds": [seed]}, source="--seed", error=ConfigError)
            cfg = dataclasses.replace(cfg, seeds=(int(seed),))
        if rules is not None:
            params = dict(cfg.rule_params)
            for r in rules:
                if r not in params:
                    params[r] = rule_from_dict(r, {}, source="--rules")
            schema.build(
                ExperimentTable, {"rules": list(rules)}, source="--rules", error=ConfigError
            )
            cfg = dataclasses.replace(cfg, rules=tuple(rules), rule_params=params)
        return cfg

    def to_dict(self) -> dict[str, Any]:
        """The resolved config as TOML-ready tables (what ``config.toml`` holds)."""
        net = {k: v for k, v in dataclasses.asdict(self.network).items()}
        doc: dict[str, Any] = {
            "experiment": {"name": self.name, "rules": list(self.rules), "seeds": list(self.seeds)},
            "data": {
                "source": self.data,
                "train_fraction": self.train_fraction,
                "assign_per_class": self.assign_per_class,
                "test_per_class": self.test_per_class,
            },
            "network": net,
        }
        for r in self.rules:
            doc[r] = dataclasses.asdict(self.rule_params[r])
        if self.synapses is not None:
            doc["synapses"] = self.synapses.to_dict()
        doc["output"] = {"figures": self.figures}
        doc["tasks"] = [
            {"classes": list(t.classes), "count": t.count, "order": t.order} for t in self.tasks
        ]
        return doc


def _table(doc: dict[str, Any], key: str, cls: type, source: str) -> Any:
    return schema.build(cls, doc.get(key, {}), source=source, prefix=key, error=ConfigError)


def config_from_dict(
    doc: dict[str, Any], *, source: str | None = None, base_dir: Path | None = None
) -> ExperimentConfig:
    """Validate a parsed TOML document and build an :class:`ExperimentConfig`.

    Every table goes through :mod:`xbar.schema` (``docs/config-reference.md`` lists
    every field); a relative ``mnist:DIR`` is resolved against ``base_dir`` (the
    config file's folder).

    Raises
    ------
    ConfigError
        Naming the file and the dotted field of the first problem.
    """
    src = source or "<config>"
    schema.check_keys(doc, _TOP, source=src, error=ConfigError, what="table")
    for key, value in doc.items():
        if key == "tasks":
            if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
                raise ConfigError(
                    "must be an array of tables ([[tasks]] with classes and count)",
                    source=src,
                    field="tasks",
                )
        elif not isinstance(value, dict):
            raise ConfigError(
                f"must be a table ([{key}]), not a {type(value).__name__}", source=src, field=key
            )
    exp = _table(doc, "experiment", ExperimentTable, src)
    name = exp.name if exp.name is not None else (Path(source).stem if source else "experiment")
    data = _table(doc, "data", DataTable, src)
    data_src = data.source
    if data_src.startswith("mnist:") and base_dir is not None:
        d = Path(data_src[len("mnist:") :])
        if not d.is_absolute():
            data_src = "mnist:" + str((base_dir / d).resolve())
    network = NetworkParams.from_dict(doc.get("network", {}), source=src)
    rule_params = {}
    for r in RULE_NAMES:
        if r in doc or r in exp.rules:
            rule_params[r] = rule_from_dict(r, doc.get(r, {}), source=src)
    if not doc.get("tasks"):
        raise ConfigError("at least one [[tasks]] table is required", source=src, field="tasks")
    tasks = tuple(
        schema.build(TaskSpec, t, source=src, prefix=f"tasks[{k}]", error=ConfigError)
        for k, t in enumerate(doc["tasks"])
    )
    out = _table(doc, "output", OutputTable, src)
    _table(doc, "run", RunInfoTable, src)  # informational: checked, not used
    synapses = None
    if "synapses" in doc:
        synapses = synapse_config(doc["synapses"], source=source, base_dir=base_dir)
    return ExperimentConfig(
        name=name,
        data=data_src,
        rules=exp.rules,
        seeds=exp.seeds,
        network=network,
        rule_params=rule_params,
        tasks=tasks,
        train_fraction=data.train_fraction,
        assign_per_class=data.assign_per_class,
        test_per_class=data.test_per_class,
        figures=out.figures,
        synapses=synapses,
        source=source,
    )


#: The tables of an experiment config and the record behind each, in the order the
#: reference lists them (``[synapses]`` and the rule tables have their own records).
TABLES: dict[str, type] = {
    "experiment": ExperimentTable,
    "data": DataTable,
    "network": NetworkParams,
    "tasks": TaskSpec,
    "output": OutputTable,
    "run": RunInfoTable,
}


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment config file.

    Parameters
    ----------
    path
        The TOML file; the paths it names are relative to its folder.

    Returns
    -------
    ExperimentConfig
        The validated config, defaults filled in.

    Raises
    ------
    ConfigError
        If the file is missing, is not TOML, or has an unknown or out-of-range field.
    """
    from xbar.tomlread import read_toml

    path = Path(path)
    if not path.is_file():
        raise ConfigError("config file not found", source=path)
    doc = read_toml(path)
    return config_from_dict(doc, source=str(path), base_dir=path.parent)

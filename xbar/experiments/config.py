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
import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from xbar.errors import ConfigError
from xbar.learning.rules import RULE_NAMES, RuleParams, rule_from_dict
from xbar.snn.params import NetworkParams
from xbar.synapses.config import SynapseConfig, synapse_config

_TOP = ("experiment", "data", "network", "tasks", "output", "run", "synapses", *RULE_NAMES)
# [run] is written by `xbar run` into config.toml (version, resolved input scaling); it is
# informational and ignored when the file is read back.


@dataclass(frozen=True)
class TaskSpec:
    """One task of a continual-learning run."""

    classes: tuple[int, ...]
    """Classes whose training images the task shows."""
    count: int
    """Number of images shown, >= 1."""
    order: str = "index"
    """``"index"`` (data order) or ``"shuffle"`` (seeded)."""


@dataclass(frozen=True)
class ExperimentConfig:
    """A whole experiment, defaults filled in."""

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
    """The device crossbar holding the weights (``None``: ideal synapses)."""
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

    def with_overrides(self, *, data: str | None = None, seed: int | None = None,
                       rules: tuple[str, ...] | None = None) -> ExperimentConfig:
        """A copy with the command-line overrides applied (and validated)."""
        cfg = self
        if data is not None:
            cfg = dataclasses.replace(cfg, data=data)
        if seed is not None:
            cfg = dataclasses.replace(cfg, seeds=(int(seed),))
        if rules is not None:
            params = dict(cfg.rule_params)
            for r in rules:
                if r not in params:
                    params[r] = rule_from_dict(r, {}, source="--rules")
            cfg = dataclasses.replace(cfg, rules=tuple(rules), rule_params=params)
        return cfg

    def to_dict(self) -> dict[str, Any]:
        """The resolved config as TOML-ready tables (what ``config.toml`` holds)."""
        net = {k: v for k, v in dataclasses.asdict(self.network).items()}
        doc: dict[str, Any] = {
            "experiment": {"name": self.name, "rules": list(self.rules),
                           "seeds": list(self.seeds)},
            "data": {"source": self.data, "train_fraction": self.train_fraction,
                     "assign_per_class": self.assign_per_class,
                     "test_per_class": self.test_per_class},
            "network": net,
        }
        for r in self.rules:
            doc[r] = dataclasses.asdict(self.rule_params[r])
        if self.synapses is not None:
            doc["synapses"] = self.synapses.to_dict()
        doc["output"] = {"figures": self.figures}
        doc["tasks"] = [{"classes": list(t.classes), "count": t.count, "order": t.order}
                        for t in self.tasks]
        return doc


def _unknown(keys, allowed, source, prefix):
    for k in keys:
        if k not in allowed:
            hint = difflib.get_close_matches(k, list(allowed), n=1)
            raise ConfigError("unknown field" + (f" (did you mean {hint[0]!r}?)" if hint else
                                                 f"; allowed: {', '.join(allowed)}"),
                              source=source, field=f"{prefix}{k}")


def _int(v, source, fld, lo):
    if not isinstance(v, int) or isinstance(v, bool) or v < lo:
        raise ConfigError(f"must be an integer >= {lo} (got {v!r})", source=source, field=fld,
                          value=v)
    return v


def config_from_dict(doc: dict[str, Any], *, source: str | None = None,
                     base_dir: Path | None = None) -> ExperimentConfig:
    """Validate a parsed TOML document and build an :class:`ExperimentConfig`."""
    _unknown(doc, _TOP, source, "")
    for key, value in doc.items():
        if key == "tasks":
            if not isinstance(value, list) or not all(isinstance(t, dict) for t in value):
                raise ConfigError("must be an array of tables ([[tasks]] with classes and "
                                  "count)", source=source, field="tasks")
        elif not isinstance(value, dict):
            raise ConfigError(f"must be a table ([{key}]), not a {type(value).__name__}",
                              source=source, field=key)
    exp = doc.get("experiment", {})
    _unknown(exp, ("name", "rules", "seeds"), source, "experiment.")
    name = str(exp.get("name", Path(source).stem if source else "experiment"))
    rules = exp.get("rules", ["stdp", "asp"])
    if isinstance(rules, str) or not isinstance(rules, list) or not rules:
        raise ConfigError("must be a non-empty list of rule names", source=source,
                          field="experiment.rules", value=rules)
    seeds = exp.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds:
        raise ConfigError("must be a non-empty list of integers", source=source,
                          field="experiment.seeds", value=seeds)
    seeds = tuple(_int(s, source, "experiment.seeds", 0) for s in seeds)
    for what, values in (("seeds", seeds), ("rules", rules)):
        dup = sorted({str(v) for v in values if list(values).count(v) > 1})
        if dup:
            raise ConfigError(f"lists {', '.join(dup)} more than once", source=source,
                              field=f"experiment.{what}", value=list(values))

    data = doc.get("data", {})
    _unknown(data, ("source", "train_fraction", "assign_per_class", "test_per_class"), source,
             "data.")
    data_src = str(data.get("source", "digits"))
    if data_src.startswith("mnist:") and base_dir is not None:
        d = Path(data_src[len("mnist:"):])
        if not d.is_absolute():
            data_src = "mnist:" + str((base_dir / d).resolve())
    tf = data.get("train_fraction", 0.8)
    if not isinstance(tf, (int, float)) or not 0 < tf < 1:
        raise ConfigError(f"must be in (0, 1) (got {tf!r})", source=source,
                          field="data.train_fraction", value=tf)
    assign = _int(data.get("assign_per_class", 100), source, "data.assign_per_class", 1)
    test_pc = _int(data.get("test_per_class", 0), source, "data.test_per_class", 0)

    net_tab = doc.get("network", {})
    try:
        network = NetworkParams.from_dict(net_tab, source=source)
    except TypeError as exc:
        raise ConfigError(str(exc), source=source, field="network") from exc
    rule_params = {}
    for r in RULE_NAMES:
        if r in doc or r in rules:
            rule_params[r] = rule_from_dict(r, doc.get(r, {}), source=source)
    for r in rules:
        if r not in RULE_NAMES:
            rule_from_dict(r, {}, source=source)  # raises with a hint

    tasks_raw = doc.get("tasks")
    if not isinstance(tasks_raw, list) or not tasks_raw:
        raise ConfigError("at least one [[tasks]] table is required", source=source,
                          field="tasks")
    tasks = []
    for k, t in enumerate(tasks_raw):
        _unknown(t, ("classes", "count", "order"), source, f"tasks[{k}].")
        cls = t.get("classes")
        if not isinstance(cls, list) or not cls or not all(
                isinstance(c, int) and not isinstance(c, bool) and c >= 0 for c in cls):
            raise ConfigError("must be a non-empty list of class labels (integers >= 0)",
                              source=source, field=f"tasks[{k}].classes", value=cls)
        count = _int(t.get("count"), source, f"tasks[{k}].count", 1)
        order = t.get("order", "index")
        if order not in ("index", "shuffle"):
            raise ConfigError("must be 'index' or 'shuffle'", source=source,
                              field=f"tasks[{k}].order", value=order)
        tasks.append(TaskSpec(tuple(cls), count, order))
    out = doc.get("output", {})
    _unknown(out, ("figures",), source, "output.")
    figures = out.get("figures", True)
    if not isinstance(figures, bool):
        raise ConfigError("must be true or false", source=source, field="output.figures",
                          value=figures)
    synapses = None
    if "synapses" in doc:
        synapses = synapse_config(doc["synapses"], source=source, base_dir=base_dir)
    return ExperimentConfig(name=name, data=data_src, rules=tuple(rules), seeds=seeds,
                            network=network, rule_params=rule_params, tasks=tuple(tasks),
                            train_fraction=float(tf), assign_per_class=assign,
                            test_per_class=test_pc, figures=figures, synapses=synapses,
                            source=source)


def load_config(path: str | Path) -> ExperimentConfig:
    """Read and validate an experiment config file.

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

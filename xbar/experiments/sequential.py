"""The continual-learning runner behind ``xbar run``.

For each rule and seed: build the network (initial weights drawn from the seed,
the same for every rule), present the tasks one after another, and after each
task freeze it, assign labels and test; append one row to ``metrics.csv`` as
soon as a task is evaluated (an interrupted run keeps every finished row).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from xbar import __version__
from xbar.data import Dataset, load_dataset
from xbar.errors import DataError
from xbar.experiments.config import ExperimentConfig, TaskSpec
from xbar.experiments.retention import (
    NEURON_COLUMNS,
    ContinualReadout,
    class_mean_images,
    pattern_classes,
    transition_table,
)
from xbar.resources import check_fits
from xbar.snn.evaluation import assign_labels, class_accuracies, forgetting, predict
from xbar.snn.network import Network
from xbar.snn.synapses import IdealWeights
from xbar.tomlwrite import dumps

BASE_COLUMNS = ["rule", "seed", "task", "classes_seen", "acc_seen", "acc_latest", "forgetting"]


def split_by_index(data: Dataset, train_fraction: float) -> tuple[Dataset, Dataset]:
    """The first ``train_fraction`` of the images to train, the rest to test."""
    n_train = int(round(train_fraction * len(data)))
    if n_train < 1 or n_train >= len(data):
        raise DataError(
            f"train_fraction {train_fraction} leaves an empty part of {len(data)} images",
            field="data.train_fraction",
        )
    idx = np.arange(len(data))
    return data.subset(idx[:n_train]), data.subset(idx[n_train:])


def task_indices(train: Dataset, task: TaskSpec, *, rng: np.random.Generator) -> np.ndarray:
    """Indices into ``train`` of the ``task.count`` images a task shows."""
    pool = np.flatnonzero(np.isin(train.labels, task.classes))
    if pool.size == 0:
        raise DataError(
            f"no training images of classes {list(task.classes)}",
            field="tasks.classes",
            value=list(task.classes),
        )
    if task.order == "shuffle":
        reps = math.ceil(task.count / pool.size)
        seq = np.concatenate([rng.permutation(pool) for _ in range(reps)])
    else:
        seq = np.resize(pool, task.count)
    return seq[: task.count]


def _per_class(ds: Dataset, classes, limit: int) -> np.ndarray:
    idx = []
    for c in classes:
        sel = np.flatnonzero(ds.labels == c)
        idx.append(sel if limit <= 0 else sel[:limit])
    return np.concatenate(idx) if idx else np.zeros(0, dtype=np.int64)


def evaluate(
    net: Network,
    train: Dataset,
    test: Dataset,
    seen: list[int],
    *,
    assign_per_class: int,
    test_per_class: int,
    rng: np.random.Generator,
    test_counts: list | None = None,
) -> tuple[dict[int, float], np.ndarray, np.ndarray, np.ndarray]:
    """Assign labels on labelled training images of ``seen``, then test on their test images.

    Returns per-class accuracies, the neuron assignments, the test labels and predictions.
    The network's spike counts on the test images are appended to ``test_counts`` if given.
    """
    a_idx = _per_class(train, seen, assign_per_class)
    t_idx = _per_class(test, seen, test_per_class)
    counts_a = net.respond(train.images[a_idx], rng=rng)
    assignments = assign_labels(counts_a, train.labels[a_idx], np.asarray(seen), rng=rng)
    counts_t = net.respond(test.images[t_idx], rng=rng)
    if test_counts is not None:
        test_counts.append(counts_t)
    pred = predict(counts_t, assignments, np.asarray(seen), rng=rng)
    acc = class_accuracies(pred, test.labels[t_idx], np.asarray(seen))
    return acc, assignments, test.labels[t_idx], pred


def evaluate_continual(
    net: Network,
    train: Dataset,
    task_classes: list[int],
    seen: list[int],
    readout: ContinualReadout,
    test_counts: np.ndarray,
    test_labels: np.ndarray,
    *,
    assign_per_class: int,
    rng: np.random.Generator,
) -> tuple[dict[int, float], ContinualReadout, np.ndarray]:
    """The continual-learning readout after a task: labels from the task's own training images
    only (:class:`~xbar.experiments.retention.ContinualReadout`), then the test images of
    ``seen`` (their spike counts ``test_counts``) predicted with them.

    Returns per-class accuracies, the updated readout and the predictions.
    """
    a_idx = _per_class(train, task_classes, assign_per_class)
    counts_a = net.respond(train.images[a_idx], rng=rng)
    readout = readout.after_task(counts_a, train.labels[a_idx], task_classes)
    pred = predict(test_counts, readout.labels, np.asarray(seen), rng=rng)
    return class_accuracies(pred, test_labels, np.asarray(seen)), readout, pred


DEVICE_COLUMNS = [
    "pulses_program",
    "pulses_decay",
    "pulses_verify",
    "pulses_disturb",
    "e_program_J",
    "e_read_J",
]
PULSE_COLUMNS = [
    "time_s",
    "rule",
    "seed",
    "task",
    "image",
    "row",
    "col",
    "polarity",
    "count",
    "amplitude_V",
    "width_s",
    "phase",
]


def metric_columns(cfg: ExperimentConfig) -> list[str]:
    """The columns of ``metrics.csv`` for ``cfg``: the refitted readout's, the continual-learning
    readout's, the pattern-class counts (device runs add ``synapses`` and the pulse and energy
    counts)."""
    classes = sorted(cfg.classes)
    acc = [f"acc_{c}" for c in classes]
    retained = (["acc_seen_cl", "forgetting_cl"] + [f"acc_cl_{c}" for c in classes]
                + [f"n_pattern_{c}" for c in classes])
    if cfg.synapses is None:
        return BASE_COLUMNS + acc + retained
    return (BASE_COLUMNS[:3] + ["synapses"] + BASE_COLUMNS[3:] + acc + retained
            + DEVICE_COLUMNS)


def neuron_columns(cfg: ExperimentConfig) -> list[str]:
    """The columns of ``neurons.csv`` (device runs add ``synapses`` after ``seed``)."""
    if cfg.synapses is None:
        return list(NEURON_COLUMNS)
    return NEURON_COLUMNS[:2] + ["synapses"] + NEURON_COLUMNS[2:]


def run_groups(cfg: ExperimentConfig) -> list[tuple[str, int, str]]:
    """Every ``(rule, seed, synapses)`` run of ``cfg``, in order (``synapses`` is ``""`` for an
    ideal-only config, else the card's name or ``"ideal"``)."""
    if cfg.synapses is None:
        kinds = [""]
    else:
        kinds = [cfg.synapses.card_name] + (["ideal"] if cfg.synapses.compare_ideal else [])
    return [(r, s, k) for k in kinds for r in cfg.rules for s in cfg.seeds]


def _group_of(row: dict) -> tuple[str, int, str]:
    return row["rule"], int(row["seed"]), row.get("synapses", "")


def _done_groups(rows: list[dict], n_tasks: int) -> set[tuple[str, int, str]]:
    tasks: dict[tuple[str, int, str], set[int]] = {}
    for row in rows:
        tasks.setdefault(_group_of(row), set()).add(int(row["task"]))
    return {k for k, v in tasks.items() if len(v) == n_tasks}


#: What ``xbar run`` writes into its folder (removed by ``overwrite``).
RUN_FILES = ("metrics.csv", "neurons.csv", "transitions.csv", "config.toml", "run.json",
             "pulses.parquet", "weights_*.png", "weights_*.npy", "conductances_*.npz",
             "conductances_*.png", "pulses_*.png")


def read_metrics(path: Path, columns: list[str], n_tasks: int) -> list[dict]:
    """The finished rows of an earlier run's ``metrics.csv``, checked.

    A last line cut short by an interrupted write (no newline at its end) is not a finished
    row and is left out; anything else wrong (not text, another header, a row with too few or
    too many fields, a seed or task that is not an integer) raises :class:`DataError`, and the
    file is not touched.
    """
    src = str(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise DataError("is not a text CSV file; move it away or use --overwrite",
                        source=src) from None
    if "\x00" in text:
        raise DataError("is not a text CSV file; move it away or use --overwrite", source=src)
    # the text after the last newline is "" for a whole file, or a row an interrupted write
    # cut short: either way it is not a finished row
    body = text.split("\n")[:-1]
    if not body:
        return []
    reader = list(csv.reader(body))
    header = reader[0]
    if header != columns:
        raise DataError("has another header than this config writes (columns "
                        f"{','.join(header[:6])}…); it holds another run; use --overwrite",
                        source=src)
    rows = []
    for k, fields in enumerate(reader[1:], start=2):
        if len(fields) != len(columns):
            raise DataError(f"line {k} has {len(fields)} fields, not {len(columns)}: the file "
                            "is damaged; move it away or use --overwrite", source=src)
        row = dict(zip(columns, fields, strict=True))
        for key in ("seed", "task"):
            try:
                int(row[key])
            except ValueError:
                raise DataError(f"line {k}: {key} {row[key][:20]!r} is not an integer; the file "
                                "is damaged", source=src) from None
        if not 0 <= int(row["task"]) < n_tasks:
            raise DataError(f"line {k}: task {row['task']} is outside this config's "
                            f"{n_tasks} tasks", source=src)
        rows.append(row)
    return rows


def _comparable(doc: dict) -> dict:
    """The resolved config without what a resume may change: the seeds, the rules and their
    parameter tables (each (rule, seed) run is complete on its own)."""
    from xbar.learning.rules import RULE_NAMES

    out = {k: v for k, v in doc.items() if k not in RULE_NAMES and k != "run"}
    out["experiment"] = {k: v for k, v in doc.get("experiment", {}).items()
                         if k not in ("seeds", "rules")}
    return out


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _differences(a.get(k), b.get(k), f"{path}.{k}" if path else k)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b) \
            and all(isinstance(x, dict) for x in a + b):
        out = []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            out += _differences(x, y, f"{path}[{i}]")
        return out
    return [] if a == b else [path]


def config_hash(doc: dict) -> str:
    """SHA-256 (16 hex digits) of the comparable part of a resolved config."""
    import hashlib

    return hashlib.sha256(json.dumps(_comparable(doc), sort_keys=True,
                                     default=str).encode()).hexdigest()[:16]


def prepare_folder(cfg: ExperimentConfig, out: Path, doc: dict, *, resume: bool,
                   overwrite: bool) -> list[dict]:
    """Check (and with ``overwrite`` clear) an output folder before a run writes into it;
    returns the finished rows a resume keeps.

    Raises
    ------
    ConfigError
        The folder holds an earlier run and neither ``resume`` nor ``overwrite`` is given, or
        ``resume`` is given and the earlier run's config differs (the fields are named).
    DataError
        ``resume`` is given and the earlier ``metrics.csv`` is damaged (left untouched).
    """
    from xbar.errors import ConfigError

    metrics = out / "metrics.csv"
    earlier = [n for n in ("metrics.csv", "config.toml", "run.json") if (out / n).exists()]
    if not earlier:
        return []
    if resume and overwrite:
        raise ConfigError("give --resume or --overwrite, not both", source=str(out))
    if overwrite:
        import shutil

        for pattern in RUN_FILES:
            for f in out.glob(pattern):
                f.unlink()
        shutil.rmtree(out / ".pulses", ignore_errors=True)
        return []
    if not resume:
        raise ConfigError(f"holds an earlier run's results ({', '.join(earlier)}); use --resume "
                          "to continue it or --overwrite to replace it", source=str(out))
    old_doc = None
    info = out / "run.json"
    if info.is_file():
        try:
            old_doc = json.loads(info.read_text(encoding="utf-8")).get("config")
        except (OSError, ValueError):
            old_doc = None
    if old_doc is None and (out / "config.toml").is_file():
        import tomllib

        try:
            old_doc = tomllib.loads((out / "config.toml").read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError):
            old_doc = None
    if old_doc is None:
        raise ConfigError("holds results whose config cannot be read (run.json, config.toml); "
                          "use --overwrite", source=str(out))
    new, old = json.loads(json.dumps(_comparable(doc), default=str)), \
        json.loads(json.dumps(_comparable(old_doc), default=str))
    diff = _differences(new, old)
    if diff:
        shown = ", ".join(diff[:8]) + (f" and {len(diff) - 8} more" if len(diff) > 8 else "")
        raise ConfigError(f"--resume: the earlier run in this folder had another config "
                          f"(differs in {shown}); use another --out or --overwrite",
                          source=str(out))
    if not metrics.is_file():
        return []
    return read_metrics(metrics, metric_columns(cfg), len(cfg.tasks))


def _w_base(rule, column_total: float, n_inputs: int) -> float:
    w_base = getattr(rule, "w_base", None)
    return column_total / n_inputs if w_base is None else float(w_base)


def _pulse_part(out: Path, group: tuple[str, int, str], task: int) -> Path:
    rule, seed, _ = group
    return out / ".pulses" / f"{rule}-{seed}-task{task}.parquet"


def _merge_pulses(out: Path, cfg: ExperimentConfig) -> None:
    """Concatenate the per-task pulse parts of every device run into ``DIR/pulses.parquet``."""
    import pandas as pd

    parts = []
    for group in run_groups(cfg):
        if group[2] == "ideal":
            continue
        for k in range(len(cfg.tasks)):
            path = _pulse_part(out, group, k)
            if path.is_file():
                parts.append(pd.read_parquet(path))
    if not parts:
        return
    table = pd.concat(parts, ignore_index=True)
    tmp = out / "pulses.parquet.tmp"
    table.to_parquet(tmp, index=False)
    tmp.replace(out / "pulses.parquet")


def device_store(
    cfg: ExperimentConfig, rule_name: str, seed: int, *, n_inputs: int, mean_fill: float
):
    """The device crossbar a run of ``cfg`` starts rule ``rule_name`` and ``seed`` with (the
    network's initial weights programmed at equilibrium, the device draws of that seed):
    what :func:`run_experiment` trains, and what a replay of its pulses starts from."""
    from xbar.synapses import DeviceSynapses

    if cfg.synapses is None:
        raise DataError(
            "the config has no [synapses] table: its runs have no device crossbar", field="synapses"
        )
    rule = cfg.rule_params[rule_name]
    resolved = cfg.network.resolve(n_inputs, mean_fill)
    ss = np.random.SeedSequence(seed)
    init_ss, _, _, _ = ss.spawn(4)
    (device_ss,) = ss.spawn(1)
    w0 = IdealWeights.random(
        n_inputs,
        resolved.n_exc,
        scale=resolved.w_init_scale,
        offset=resolved.w_init_offset,
        w_max=getattr(rule, "w_max", 1.0),
        rng=np.random.default_rng(init_ss),
    ).weights()
    return DeviceSynapses(
        cfg.synapses,
        w0,
        w_max=getattr(rule, "w_max", 1.0),
        w_base=_w_base(rule, resolved.column_total, n_inputs),
        rng=device_ss,
    )


def check_memory(cfg: ExperimentConfig, n_inputs: int) -> None:
    """Refuse a network whose synapse arrays would not fit (estimate: the weights and their
    working copies, 6 float64 arrays of inputs x neurons) before anything is written."""
    need = 6 * 8 * n_inputs * cfg.network.n_exc
    if cfg.synapses is not None:
        need *= 6   # conductances, anchors, pulse counts and states of the device cells
    check_fits(need, f"= {cfg.network.n_exc} is too large: with {n_inputs} inputs the network",
               field="network.n_exc")


def run_experiment(
    cfg: ExperimentConfig,
    out_dir: str | Path,
    *,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    on_row: Callable[[dict], None] | None = None,
) -> list[dict]:
    """Run every rule and seed of ``cfg``; write ``metrics.csv``, figures and ``config.toml``.

    Parameters
    ----------
    cfg
        The experiment.
    out_dir
        Output folder (created).
    resume
        Keep the (rule, seed) runs already complete in ``out_dir/metrics.csv``
        and run only the others (rows of an incomplete run are redone); the earlier run's
        config must be this one (seeds and rules aside).
    overwrite
        Remove an earlier run's files from ``out_dir`` first.  Without ``resume`` or
        ``overwrite`` a folder holding an earlier run is refused.
    progress
        Show a progress bar (tqdm, on stderr).
    on_row
        Called with each metrics row as it is written.

    Returns
    -------
    list of dict
        The metrics rows written by this call.

    Notes
    -----
    With a ``[synapses]`` table the weights live in a device crossbar
    (:class:`xbar.synapses.DeviceSynapses`); each task's row then also counts the
    pulses and energy of its training, every applied pulse is saved to
    ``DIR/pulses.parquet`` (unless ``record_pulses = false``), and the first seed's
    conductances after each task are saved (``conductances_<rule>_task<k>.npz``: ``g_S``
    and the network time ``time_s``; with a histogram) beside its weight maps, plus a map
    of the pulses each cell took.
    """
    out = Path(out_dir)
    data = load_dataset(cfg.data)
    train, test = split_by_index(data, cfg.train_fraction)
    for t in cfg.tasks:
        missing = [c for c in t.classes if not np.any(train.labels == c)]
        if missing:
            raise DataError(
                f"classes {missing} have no training images in {cfg.data}",
                field="tasks.classes",
                value=missing,
            )
    classes = list(cfg.classes)
    columns = metric_columns(cfg)

    resolved = cfg.network.resolve(data.n_pixels, data.mean_fill)
    check_memory(cfg, data.n_pixels)
    doc = cfg.to_dict()
    doc["run"] = {
        "xbar_version": __version__,
        "n_inputs": data.n_pixels,
        "n_train_images": len(train),
        "n_test_images": len(test),
        "mean_fill": data.mean_fill,
        "column_total": resolved.column_total,
        "input_gain": resolved.input_gain,
    }
    earlier_rows = prepare_folder(cfg, out, doc, resume=resume, overwrite=overwrite)
    out.mkdir(parents=True, exist_ok=True)   # only now: a refused run leaves no folder
    (out / "config.toml").write_text(
        dumps(
            doc, header=f"Resolved config of {cfg.name}; rerun with: xbar run config.toml --out DIR"
        )
    )
    (out / "run.json").write_text(json.dumps(
        {"xbar_version": __version__, "config_hash": config_hash(doc), "config": doc,
         "seeds": list(cfg.seeds), "rules": list(cfg.rules)}, indent=1, default=str))

    metrics_path = out / "metrics.csv"
    neurons_path = out / "neurons.csv"
    done = _done_groups(earlier_rows, len(cfg.tasks)) if resume else set()
    for path, cols in ((metrics_path, columns), (neurons_path, neuron_columns(cfg))):
        kept: list[dict] = []
        if path is metrics_path:
            kept = [r for r in earlier_rows if _group_of(r) in done]
        elif resume and path.is_file():
            with open(path, newline="") as fh:
                kept = [r for r in csv.DictReader(fh)
                        if None not in r.values() and _group_of(r) in done]
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
            writer.writeheader()
            for r in kept:
                writer.writerow(r)
    class_means = class_mean_images(train.images, train.labels, sorted(classes))
    record = cfg.synapses is not None and cfg.synapses.record_pulses

    todo = [g for g in run_groups(cfg) if g not in done]
    total = len(todo) * sum(t.count for t in cfg.tasks)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="img", desc=cfg.name, leave=False)
    rows: list[dict] = []
    try:
        for group in todo:
            rule_name, seed, kind = group
            ss = np.random.SeedSequence(seed)
            init_ss, order_ss, train_ss, eval_ss = ss.spawn(4)
            rng_order = np.random.default_rng(order_ss)
            rng_train = np.random.default_rng(train_ss)
            rng_eval = np.random.default_rng(eval_ss)
            rule = cfg.rule_params[rule_name]
            store = None
            if kind not in ("", "ideal"):
                store = device_store(
                    cfg, rule_name, seed, n_inputs=data.n_pixels, mean_fill=data.mean_fill
                )
            net = Network(
                cfg.network,
                data.n_pixels,
                data.max_intensity,
                rule,
                rng=np.random.default_rng(init_ss),
                store=store,
                mean_fill=data.mean_fill,
            )
            history: list[dict[int, float]] = []
            history_cl: list[dict[int, float]] = []
            readout = ContinualReadout.empty(net.params.n_exc)
            # the continual-learning readout's own stream: the refitted readout's draws stay
            # what they were without it
            rng_cl = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(5,)))
            seen: list[int] = []
            label = f"{rule_name} seed {seed}" + (f" {kind}" if kind else "")
            for k, task in enumerate(cfg.tasks):
                if bar is not None:
                    bar.set_postfix_str(f"{label} task {k}")
                idx = task_indices(train, task, rng=rng_order)
                before_counts = store.counters() if store is not None else None
                net.train(
                    train.images[idx], rng=rng_train, progress=None if bar is None else bar.update
                )
                before = list(seen)
                seen += [c for c in task.classes if c not in seen]
                acc, assignments, t_lab, pred = evaluate(
                    net,
                    train,
                    test,
                    seen,
                    assign_per_class=cfg.assign_per_class,
                    test_per_class=cfg.test_per_class,
                    rng=rng_eval,
                    test_counts=(test_counts := []),
                )
                history.append(acc)
                acc_cl, readout, pred_cl = evaluate_continual(
                    net,
                    train,
                    list(task.classes),
                    seen,
                    readout,
                    test_counts[0],
                    t_lab,
                    assign_per_class=cfg.assign_per_class,
                    rng=rng_cl,
                )
                history_cl.append(acc_cl)
                w_now = net.weights()
                p_cls, p_r = pattern_classes(w_now, class_means, sorted(classes))
                latest = np.isin(t_lab, task.classes)
                row = {
                    "rule": rule_name,
                    "seed": seed,
                    "task": k,
                    "classes_seen": " ".join(str(c) for c in seen),
                    "acc_seen": round(float(np.mean(pred == t_lab)), 6),
                    "acc_latest": round(float(np.mean(pred[latest] == t_lab[latest])), 6),
                    "forgetting": round(forgetting(history, before), 6),
                }
                if cfg.synapses is not None:
                    row["synapses"] = kind
                    for col in DEVICE_COLUMNS:
                        row[col] = ""
                row["acc_seen_cl"] = round(float(np.mean(pred_cl == t_lab)), 6)
                row["forgetting_cl"] = round(forgetting(history_cl, before), 6)
                for c in sorted(classes):
                    row[f"acc_{c}"] = round(acc[c], 6) if c in acc else ""
                    row[f"acc_cl_{c}"] = round(acc_cl[c], 6) if c in acc_cl else ""
                    row[f"n_pattern_{c}"] = int(np.sum(p_cls == c))
                theta_mV = net.state.theta * 1e3
                neuron_rows = [
                    {
                        "rule": rule_name,
                        "seed": seed,
                        "synapses": kind,
                        "task": k,
                        "neuron": j,
                        "label": int(assignments[j]),
                        "pattern_class": int(p_cls[j]),
                        "pattern_r": round(float(p_r[j]), 6),
                        "theta_mV": round(float(theta_mV[j]), 6),
                    }
                    for j in range(p_cls.size)
                ]
                if store is not None:
                    d = store.counters().minus(before_counts)
                    row.update(
                        pulses_program=d.pulses_program,
                        pulses_decay=d.pulses_decay,
                        pulses_verify=d.pulses_verify,
                        pulses_disturb=d.pulses_disturb,
                        e_program_J=f"{d.e_program_J:.6g}",
                        e_read_J=f"{d.e_read_J:.6g}",
                    )
                    if record:
                        _write_pulse_part(out, group, k, store)
                with open(neurons_path, "a", newline="") as fh:
                    csv.DictWriter(
                        fh, fieldnames=neuron_columns(cfg), extrasaction="ignore"
                    ).writerows(neuron_rows)
                with open(metrics_path, "a", newline="") as fh:
                    csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore").writerow(row)
                rows.append(row)
                if on_row is not None:
                    on_row(row)
                if cfg.figures and seed == cfg.seeds[0]:
                    _task_figures(
                        out,
                        net,
                        store,
                        data.shape,
                        group,
                        k,
                        task,
                        assignments,
                        last=k == len(cfg.tasks) - 1,
                    )
    finally:
        if bar is not None:
            bar.close()
        if record:
            _merge_pulses(out, cfg)
        write_transitions(out, cfg)
    return rows


def write_transitions(out: Path, cfg: ExperimentConfig):
    """``DIR/transitions.csv`` from every row of ``DIR/neurons.csv`` (this call's and any kept by
    a resume); returns the table (a :class:`pandas.DataFrame`)."""
    import pandas as pd

    path = out / "neurons.csv"
    keys = ["rule"] + (["synapses"] if cfg.synapses is not None else [])
    if path.is_file():
        neurons = pd.read_csv(path, keep_default_na=False)
    else:
        neurons = pd.DataFrame(columns=neuron_columns(cfg))
    table = transition_table(neurons, keys)
    tmp = out / "transitions.csv.tmp"
    table.to_csv(tmp, index=False)
    tmp.replace(out / "transitions.csv")
    return table


def _write_pulse_part(out: Path, group: tuple[str, int, str], task: int, store) -> None:
    """This task's pulse records, with ``rule, seed, task``, written atomically."""
    rule, seed, _ = group
    table = store.take_records()
    table.insert(1, "rule", rule)
    table.insert(2, "seed", seed)
    table.insert(3, "task", task)
    path = _pulse_part(out, group, task)
    path.parent.mkdir(exist_ok=True)
    tmp = path.with_suffix(".tmp")
    table[PULSE_COLUMNS].to_parquet(tmp, index=False)
    tmp.replace(path)


def _task_figures(
    out: Path, net: Network, store, shape, group, k: int, task: TaskSpec, assignments, *, last: bool
) -> None:
    """Weight map (and for a device run the conductances, their histogram and, after the
    last task, the pulse-count map) of the first seed after task ``k``."""
    from xbar.experiments import plots

    rule_name, seed, kind = group
    tag = rule_name if kind in ("", None) or store is not None else f"{rule_name}_ideal"
    what = f"{rule_name}, seed {seed}" + (f", {kind}" if kind else "")
    plots.save_weight_map(
        net.weights(),
        shape,
        out / f"weights_{tag}_task{k}.png",
        title=f"{what}, after task {k} (class {' '.join(map(str, task.classes))})",
        labels=assignments,
    )
    np.save(out / f"weights_{tag}_task{k}.npy", net.weights())
    if store is None:
        return
    t_s = net.state.step * net.params.dt_s
    g = store.conductances(t_s)
    np.savez(out / f"conductances_{tag}_task{k}.npz", g_S=g, time_s=t_s)
    plots.save_conductance_histogram(
        g,
        out / f"conductances_{tag}_task{k}.png",
        window_S=(store.g_min_S, store.g_max_S),
        title=f"{what}: cell conductances after task {k}",
    )
    if last:
        counts = store.pulse_counts()[:, : store.n_outputs]
        plots.save_pulse_map(
            counts,
            shape,
            out / f"pulses_{tag}.png",
            title=f"{what}:\npulses per weight cell over the run",
        )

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

import numpy as np

from xbar import __version__
from xbar.data import Dataset, load_dataset
from xbar.errors import DataError
from xbar.experiments.config import ExperimentConfig, TaskSpec
from xbar.tomlwrite import dumps
from xbar.snn.evaluation import assign_labels, class_accuracies, forgetting, predict
from xbar.snn.network import Network

BASE_COLUMNS = ["rule", "seed", "task", "classes_seen", "acc_seen", "acc_latest", "forgetting"]


def split_by_index(data: Dataset, train_fraction: float) -> tuple[Dataset, Dataset]:
    """The first ``train_fraction`` of the images to train, the rest to test."""
    n_train = int(round(train_fraction * len(data)))
    if n_train < 1 or n_train >= len(data):
        raise DataError(f"train_fraction {train_fraction} leaves an empty part of "
                        f"{len(data)} images", field="data.train_fraction")
    idx = np.arange(len(data))
    return data.subset(idx[:n_train]), data.subset(idx[n_train:])


def task_indices(train: Dataset, task: TaskSpec, *, rng: np.random.Generator) -> np.ndarray:
    """Indices into ``train`` of the ``task.count`` images a task shows."""
    pool = np.flatnonzero(np.isin(train.labels, task.classes))
    if pool.size == 0:
        raise DataError(f"no training images of classes {list(task.classes)}",
                        field="tasks.classes", value=list(task.classes))
    if task.order == "shuffle":
        reps = math.ceil(task.count / pool.size)
        seq = np.concatenate([rng.permutation(pool) for _ in range(reps)])
    else:
        seq = np.resize(pool, task.count)
    return seq[:task.count]


def _per_class(ds: Dataset, classes, limit: int) -> np.ndarray:
    idx = []
    for c in classes:
        sel = np.flatnonzero(ds.labels == c)
        idx.append(sel if limit <= 0 else sel[:limit])
    return np.concatenate(idx) if idx else np.zeros(0, dtype=np.int64)


def evaluate(net: Network, train: Dataset, test: Dataset, seen: list[int], *,
             assign_per_class: int, test_per_class: int, rng: np.random.Generator,
             ) -> tuple[dict[int, float], np.ndarray, np.ndarray, np.ndarray]:
    """Assign labels on labelled training images of ``seen``, then test on their test images.

    Returns per-class accuracies, the neuron assignments, the test labels and predictions.
    """
    a_idx = _per_class(train, seen, assign_per_class)
    t_idx = _per_class(test, seen, test_per_class)
    counts_a = net.respond(train.images[a_idx], rng=rng)
    assignments = assign_labels(counts_a, train.labels[a_idx], np.asarray(seen), rng=rng)
    counts_t = net.respond(test.images[t_idx], rng=rng)
    pred = predict(counts_t, assignments, np.asarray(seen), rng=rng)
    acc = class_accuracies(pred, test.labels[t_idx], np.asarray(seen))
    return acc, assignments, test.labels[t_idx], pred


def _done_groups(path: Path, n_tasks: int) -> set[tuple[str, int]]:
    if not path.is_file():
        return set()
    tasks: dict[tuple[str, int], set[int]] = {}
    with open(path, newline="") as fh:
        for row in csv.DictReader(fh):
            tasks.setdefault((row["rule"], int(row["seed"])), set()).add(int(row["task"]))
    return {k for k, v in tasks.items() if len(v) == n_tasks}


def run_experiment(cfg: ExperimentConfig, out_dir: str | Path, *, resume: bool = False,
                   progress: bool = True,
                   on_row: Callable[[dict], None] | None = None) -> list[dict]:
    """Run every rule and seed of ``cfg``; write ``metrics.csv``, figures and ``config.toml``.

    Parameters
    ----------
    cfg
        The experiment.
    out_dir
        Output folder (created).
    resume
        Keep the (rule, seed) runs already complete in ``out_dir/metrics.csv``
        and run only the others (rows of an incomplete run are redone).
    progress
        Show a progress bar (tqdm, on stderr).
    on_row
        Called with each metrics row as it is written.

    Returns
    -------
    list of dict
        The metrics rows written by this call.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = load_dataset(cfg.data)
    train, test = split_by_index(data, cfg.train_fraction)
    for t in cfg.tasks:
        missing = [c for c in t.classes if not np.any(train.labels == c)]
        if missing:
            raise DataError(f"classes {missing} have no training images in {cfg.data}",
                            field="tasks.classes", value=missing)
    classes = list(cfg.classes)
    columns = BASE_COLUMNS + [f"acc_{c}" for c in sorted(classes)]

    resolved = cfg.network.resolve(data.n_pixels, data.mean_fill)
    doc = cfg.to_dict()
    doc["run"] = {"xbar_version": __version__, "n_inputs": data.n_pixels,
                  "n_train_images": len(train), "n_test_images": len(test),
                  "mean_fill": data.mean_fill,
                  "column_total": resolved.column_total,
                  "input_gain": resolved.input_gain}
    (out / "config.toml").write_text(dumps(doc, header=f"Resolved config of {cfg.name}; "
                                           "rerun with: xbar run config.toml --out DIR"))

    metrics_path = out / "metrics.csv"
    done = _done_groups(metrics_path, len(cfg.tasks)) if resume else set()
    kept: list[dict] = []
    if resume and metrics_path.is_file():
        with open(metrics_path, newline="") as fh:
            kept = [r for r in csv.DictReader(fh) if (r["rule"], int(r["seed"])) in done]
    with open(metrics_path, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        for r in kept:
            writer.writerow(r)

    todo = [(r, s) for r in cfg.rules for s in cfg.seeds if (r, s) not in done]
    total = len(todo) * sum(t.count for t in cfg.tasks)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="img", desc=cfg.name, leave=False)
    rows: list[dict] = []
    try:
        for rule_name, seed in todo:
            ss = np.random.SeedSequence(seed)
            init_ss, order_ss, train_ss, eval_ss = ss.spawn(4)
            rng_order = np.random.default_rng(order_ss)
            rng_train = np.random.default_rng(train_ss)
            rng_eval = np.random.default_rng(eval_ss)
            net = Network(cfg.network, data.n_pixels, data.max_intensity,
                          cfg.rule_params[rule_name], rng=np.random.default_rng(init_ss),
                          mean_fill=data.mean_fill)
            history: list[dict[int, float]] = []
            seen: list[int] = []
            for k, task in enumerate(cfg.tasks):
                if bar is not None:
                    bar.set_postfix_str(f"{rule_name} seed {seed} task {k}")
                idx = task_indices(train, task, rng=rng_order)
                net.train(train.images[idx], rng=rng_train,
                          progress=None if bar is None else bar.update)
                before = list(seen)
                seen += [c for c in task.classes if c not in seen]
                acc, assignments, t_lab, pred = evaluate(
                    net, train, test, seen, assign_per_class=cfg.assign_per_class,
                    test_per_class=cfg.test_per_class, rng=rng_eval)
                history.append(acc)
                latest = np.isin(t_lab, task.classes)
                row = {
                    "rule": rule_name, "seed": seed, "task": k,
                    "classes_seen": " ".join(str(c) for c in seen),
                    "acc_seen": round(float(np.mean(pred == t_lab)), 6),
                    "acc_latest": round(float(np.mean(pred[latest] == t_lab[latest])), 6),
                    "forgetting": round(forgetting(history, before), 6),
                }
                for c in sorted(classes):
                    row[f"acc_{c}"] = round(acc[c], 6) if c in acc else ""
                with open(metrics_path, "a", newline="") as fh:
                    csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore").writerow(row)
                rows.append(row)
                if on_row is not None:
                    on_row(row)
                if cfg.figures and seed == cfg.seeds[0]:
                    from xbar.experiments.plots import save_weight_map

                    save_weight_map(net.weights(), data.shape, out / f"weights_{rule_name}_task{k}.png",
                                    title=f"{rule_name}, seed {seed}, after task {k} "
                                          f"(class {' '.join(map(str, task.classes))})",
                                    labels=assignments)
                    np.save(out / f"weights_{rule_name}_task{k}.npy", net.weights())
    finally:
        if bar is not None:
            bar.close()
    (out / "run.json").write_text(json.dumps({"xbar_version": __version__,
                                              "seeds": list(cfg.seeds),
                                              "rules": list(cfg.rules)}, indent=1))
    return rows

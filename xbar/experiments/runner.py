"""One (rule, seed) run of an experiment, in memory: train task after task, evaluate after each.

Nothing here writes a file.  :func:`iter_tasks` yields a :class:`TaskResult` as each task is
evaluated (the caller writes it, so an interrupted run keeps every finished task);
:func:`run_group` collects them into a :class:`GroupResult`.  Every random draw comes from
``SeedSequence(seed)``: the same config, data and seed give the same results, bit for bit.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import pandas as pd

from xbar.data import Dataset, load_dataset
from xbar.errors import DataError
from xbar.experiments.config import ExperimentConfig, TaskSpec
from xbar.experiments.results import DEVICE_COLUMNS
from xbar.experiments.retention import ContinualReadout, class_mean_images, pattern_classes
from xbar.resources import check_fits
from xbar.snn.evaluation import assign_labels, class_accuracies, forgetting, predict
from xbar.snn.network import Network
from xbar.synapses import IdealWeights
from xbar.synapses.records import PULSE_COLUMNS

#: One run of a config: ``(rule, seed, synapses)``; ``synapses`` is ``""`` for an ideal-only
#: config, else the card's name or ``"ideal"``.
Group = tuple[str, int, str]


def split_by_index(data: Dataset, train_fraction: float) -> tuple[Dataset, Dataset]:
    """The first ``train_fraction`` of the images to train, the rest to test.

    Raises
    ------
    DataError
        Either part would be empty.
    """
    n_train = int(round(train_fraction * len(data)))
    if n_train < 1 or n_train >= len(data):
        raise DataError(
            f"train_fraction {train_fraction} leaves an empty part of {len(data)} images",
            field="data.train_fraction",
        )
    idx = np.arange(len(data))
    return data.subset(idx[:n_train]), data.subset(idx[n_train:])


def task_indices(train: Dataset, task: TaskSpec, *, rng: np.random.Generator) -> np.ndarray:
    """Indices into ``train`` of the ``task.count`` images a task shows.

    Raises
    ------
    DataError
        ``train`` holds no image of the task's classes.
    """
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


def per_class_indices(ds: Dataset, classes, limit: int) -> np.ndarray:
    """Indices into ``ds`` of its images of ``classes``, class by class in the order given,
    the first ``limit`` of each (every one for ``limit <= 0``): the images a run evaluates.

    Examples
    --------
    >>> from xbar.data import Dataset
    >>> ds = Dataset("digits", np.zeros((5, 2)), np.array([1, 0, 1, 1, 0]), (1, 2), 16.0)
    >>> per_class_indices(ds, [1, 0], 2).tolist()
    [0, 2, 1, 4]
    """
    idx = []
    for c in classes:
        sel = np.flatnonzero(ds.labels == c)
        idx.append(sel if limit <= 0 else sel[:limit])
    return np.concatenate(idx) if idx else np.zeros(0, dtype=np.int64)


def seen_classes(tasks, through: int) -> list[int]:
    """The classes of ``tasks[0 .. through]`` in the order they first appear (what a run has
    been shown after task ``through``; none for ``through = -1``)."""
    seen: list[int] = []
    for t in tasks[: through + 1]:
        seen += [c for c in t.classes if c not in seen]
    return seen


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
    on_test_batch: Callable | None = None,
) -> tuple[dict[int, float], np.ndarray, np.ndarray, np.ndarray]:
    """Assign labels on labelled training images of ``seen``, then test on their test images.

    Returns per-class accuracies, the neuron assignments, the test labels and predictions.
    The network's spike counts on the test images are appended to ``test_counts`` if given;
    ``on_test_batch(t_idx, idx, ptr, inp, counts)`` sees each batch of the test images'
    presentations (``t_idx`` the test images evaluated, into ``test``; ``idx`` positions in
    it; see :meth:`~xbar.snn.Network.respond`).
    """
    a_idx = per_class_indices(train, seen, assign_per_class)
    t_idx = per_class_indices(test, seen, test_per_class)
    counts_a = net.respond(train.images[a_idx], rng=rng)
    assignments = assign_labels(counts_a, train.labels[a_idx], np.asarray(seen), rng=rng)
    hook = None
    if on_test_batch is not None:

        def hook(idx, ptr, inp, counts):
            on_test_batch(t_idx, idx, ptr, inp, counts)

    counts_t = net.respond(test.images[t_idx], rng=rng, on_batch=hook)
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
    a_idx = per_class_indices(train, task_classes, assign_per_class)
    counts_a = net.respond(train.images[a_idx], rng=rng)
    readout = readout.after_task(counts_a, train.labels[a_idx], task_classes)
    pred = predict(test_counts, readout.labels, np.asarray(seen), rng=rng)
    return class_accuracies(pred, test_labels, np.asarray(seen)), readout, pred


def run_groups(cfg: ExperimentConfig) -> list[Group]:
    """Every ``(rule, seed, synapses)`` run of ``cfg``, in order (``synapses`` is ``""`` for an
    ideal-only config, else the card's name or ``"ideal"``)."""
    if cfg.synapses is None:
        kinds = [""]
    else:
        kinds = [cfg.synapses.card_name] + (["ideal"] if cfg.synapses.compare_ideal else [])
    return [(r, s, k) for k in kinds for r in cfg.rules for s in cfg.seeds]


def _w_base(rule, column_total: float, n_inputs: int) -> float:
    w_base = getattr(rule, "w_base", None)
    return column_total / n_inputs if w_base is None else float(w_base)


def device_store(
    cfg: ExperimentConfig, rule_name: str, seed: int, *, n_inputs: int, mean_fill: float
):
    """The device crossbar a run of ``cfg`` starts rule ``rule_name`` and ``seed`` with (the
    network's initial weights programmed at equilibrium, the device draws of that seed):
    what :func:`iter_tasks` trains, and what a replay of its pulses starts from.

    Raises
    ------
    DataError
        ``cfg`` has no ``[synapses]`` table.
    """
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
        need *= 6  # conductances, anchors, pulse counts and states of the device cells
    check_fits(
        need,
        f"= {cfg.network.n_exc} is too large: with {n_inputs} inputs the network",
        field="network.n_exc",
    )


@dataclass(frozen=True)
class RunData:
    """The images every run of a config shares.

    Attributes
    ----------
    data
        The whole data set (its shape, pixel count, intensity range and mean fill).
    train, test
        Its split by index (:func:`split_by_index`).
    class_means
        ``(n_classes, n_pixels)`` mean training image of each class of the config, in
        sorted class order (what :func:`~xbar.experiments.retention.pattern_classes` reads).
    """

    data: Dataset
    train: Dataset
    test: Dataset
    class_means: np.ndarray


def prepare_data(cfg: ExperimentConfig) -> RunData:
    """Load and split the data of ``cfg`` and check that every task's classes have training
    images.

    Raises
    ------
    DataError
        The data cannot be loaded, the split leaves a part empty, or a task's class has no
        training image (the classes are named).
    """
    data = load_dataset(cfg.data)
    train, test = split_by_index(data, cfg.train_fraction)
    for k, t in enumerate(cfg.tasks):
        for i, c in enumerate(t.classes):
            if not np.any(train.labels == c):
                raise DataError(
                    f"= {c}: no training images of this class in {cfg.data}",
                    source=cfg.source,
                    field=f"tasks[{k}].classes[{i}]",
                    value=c,
                )
    means = class_mean_images(train.images, train.labels, sorted(cfg.classes))
    return RunData(data, train, test, means)


@dataclass(frozen=True)
class TaskResult:
    """What one task of one (rule, seed) run gave.

    Attributes
    ----------
    group
        The run, ``(rule, seed, synapses)``.
    task
        The task's index in the config.
    row
        The ``metrics.csv`` row (numbers rounded as written).
    neurons
        The ``neurons.csv`` rows, one per excitatory neuron.
    weights
        ``(n_inputs, n_exc)`` the weights after the task.
    assignments
        ``(n_exc,)`` the refitted readout's label of each neuron (``-1``: none).
    pulses
        For a device run recording its pulses: the pulse trains the task applied
        (``PULSE_COLUMNS``); else ``None``.
    conductances_S
        With ``snapshots`` on a device run: every cell's conductance after the task,
        ``(n_inputs, n_cols)``, S; else ``None``.
    time_s
        The network time after the task, s.
    window_S
        A device run's conductance window ``(g_min_S, g_max_S)``; else ``None``.
    pulse_counts
        With ``snapshots`` on a device run, after its last task: the pulses each weight cell
        took over the run, ``(n_inputs, n_exc)``; else ``None``.
    network
        The run's :class:`~xbar.snn.Network` itself, as the task left it (its store and
        thresholds): valid until the iteration goes on to the next task.
    """

    group: Group
    task: int
    row: dict
    neurons: list[dict]
    weights: np.ndarray
    assignments: np.ndarray
    pulses: pd.DataFrame | None = None
    conductances_S: np.ndarray | None = None
    time_s: float = 0.0
    window_S: tuple[float, float] | None = None
    pulse_counts: np.ndarray | None = None
    network: Network | None = None


@dataclass(frozen=True)
class GroupResult:
    """Every task of one (rule, seed) run.

    Attributes
    ----------
    tasks
        The :class:`TaskResult` of each task, in order.
    """

    tasks: tuple[TaskResult, ...]

    @property
    def rows(self) -> list[dict]:
        """The ``metrics.csv`` rows, one per task."""
        return [t.row for t in self.tasks]

    @property
    def neurons(self) -> list[dict]:
        """The ``neurons.csv`` rows of every task."""
        return [n for t in self.tasks for n in t.neurons]

    @property
    def weights(self) -> np.ndarray:
        """``(n_inputs, n_exc)`` the weights after the last task."""
        return self.tasks[-1].weights


def _pulse_table(store, group: Group, task: int) -> pd.DataFrame:
    rule, seed, _ = group
    table = store.take_records()
    table.insert(1, "rule", rule)
    table.insert(2, "seed", seed)
    table.insert(3, "task", task)
    return table[PULSE_COLUMNS]


def iter_tasks(
    cfg: ExperimentConfig,
    data: RunData,
    group: Group,
    *,
    snapshots: bool = False,
    on_images: Callable[[int], None] | None = None,
    on_test_batch: Callable | None = None,
) -> Iterator[TaskResult]:
    """Run one ``(rule, seed, synapses)`` of ``cfg``, yielding each task's result as soon as
    the task is evaluated; writes nothing.

    Parameters
    ----------
    cfg
        The experiment.
    data
        Its images (:func:`prepare_data`).
    group
        The run, one of :func:`run_groups`.
    snapshots
        Also take a device run's conductances after each task and its pulse counts after the
        last (what the figures draw).
    on_images
        Called with the number of training images just shown (a progress bar's ``update``).
    on_test_batch
        Called as ``on_test_batch(task, t_idx, idx, ptr, inp, counts)`` with each batch of
        the test images' presentations after each task (:func:`evaluate`): what a replay of
        one test image in another simulator needs (its input events and spike counts).

    Yields
    ------
    TaskResult
        One per task of ``cfg``, in order.

    Notes
    -----
    ``SeedSequence(seed)`` spawns four streams: the initial weights, the image order, the
    training and the refitted readout's evaluation; the continual-learning readout draws
    from ``SeedSequence(seed, spawn_key=(5,))`` and a device run's cells from the fifth
    child (:func:`device_store`).  The initial weights are the same for every rule.
    """
    rule_name, seed, kind = group
    train, test = data.train, data.test
    ds = data.data
    classes = sorted(cfg.classes)
    ss = np.random.SeedSequence(seed)
    init_ss, order_ss, train_ss, eval_ss = ss.spawn(4)
    rng_order = np.random.default_rng(order_ss)
    rng_train = np.random.default_rng(train_ss)
    rng_eval = np.random.default_rng(eval_ss)
    rule = cfg.rule_params[rule_name]
    store = None
    if kind not in ("", "ideal"):
        store = device_store(cfg, rule_name, seed, n_inputs=ds.n_pixels, mean_fill=ds.mean_fill)
    record = store is not None and cfg.synapses.record_pulses
    net = Network(
        cfg.network,
        ds.n_pixels,
        ds.max_intensity,
        rule,
        rng=np.random.default_rng(init_ss),
        store=store,
        mean_fill=ds.mean_fill,
    )
    history: list[dict[int, float]] = []
    history_cl: list[dict[int, float]] = []
    readout = ContinualReadout.empty(net.params.n_exc)
    # the continual-learning readout's own stream: the refitted readout's draws stay
    # what they were without it
    rng_cl = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(5,)))
    prev_assignments = np.full(net.params.n_exc, -1)
    for k, task in enumerate(cfg.tasks):
        idx = task_indices(train, task, rng=rng_order)
        before_counts = store.counters() if store is not None else None
        net.decay_tally(reset=True)
        net.train(train.images[idx], rng=rng_train, progress=on_images)
        lam_task, removed_task = net.decay_tally()
        before = seen_classes(cfg.tasks, k - 1)
        seen = seen_classes(cfg.tasks, k)
        acc, assignments, t_lab, pred = evaluate(
            net,
            train,
            test,
            seen,
            assign_per_class=cfg.assign_per_class,
            test_per_class=cfg.test_per_class,
            rng=rng_eval,
            test_counts=(test_counts := []),
            on_test_batch=(None if on_test_batch is None else functools.partial(on_test_batch, k)),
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
        p_cls, p_r = pattern_classes(w_now, data.class_means, classes)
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
        for c in classes:
            row[f"acc_{c}"] = round(acc[c], 6) if c in acc else ""
            row[f"acc_cl_{c}"] = round(acc_cl[c], 6) if c in acc_cl else ""
            row[f"n_pattern_{c}"] = int(np.sum(p_cls == c))
        winners = (
            np.isin(prev_assignments, cfg.tasks[k - 1].classes)
            if k > 0
            else np.zeros(p_cls.size, dtype=bool)
        )
        for name, mask in (("winners", winners), ("rest", ~winners)):
            for what, values in (("exponent", lam_task), ("removed", removed_task)):
                row[f"decay_{what}_{name}"] = (
                    _sig(float(np.mean(values[mask]))) if mask.any() else ""
                )
        prev_assignments = np.asarray(assignments)
        theta_mV = net.state.theta * 1e3
        neurons = [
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
                "decay_exponent": _sig(float(lam_task[j])),
                "decay_removed": _sig(float(removed_task[j])),
            }
            for j in range(p_cls.size)
        ]
        pulses = g_S = window_S = counts = None
        t_s = net.state.step * net.params.dt_s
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
                pulses = _pulse_table(store, group, k)
            window_S = (store.g_min_S, store.g_max_S)
            if snapshots:
                g_S = store.conductances(t_s)
                if k == len(cfg.tasks) - 1:
                    counts = store.pulse_counts()[:, : store.n_outputs]
        yield TaskResult(
            group=group,
            task=k,
            row=row,
            neurons=neurons,
            weights=w_now,
            assignments=assignments,
            pulses=pulses,
            conductances_S=g_S,
            time_s=t_s,
            window_S=window_S,
            pulse_counts=counts,
            network=net,
        )


def _sig(x: float) -> float:
    """``x`` to six significant digits (a decay exponent may be 1e-7 or 10)."""
    return float(f"{x:.6g}")


def run_group(
    cfg: ExperimentConfig,
    data: RunData,
    group: Group,
    *,
    snapshots: bool = False,
    on_images: Callable[[int], None] | None = None,
) -> GroupResult:
    """Every task of one ``(rule, seed, synapses)`` run of ``cfg`` (:func:`iter_tasks`
    collected); writes nothing.

    Examples
    --------
    >>> from xbar.experiments.config import config_from_dict
    >>> cfg = config_from_dict({"network": {"n_exc": 3},
    ...                         "tasks": [{"classes": [0], "count": 2}],
    ...                         "data": {"assign_per_class": 2, "test_per_class": 2}})
    >>> res = run_group(cfg, prepare_data(cfg), ("stdp", 0, ""))
    >>> [r["task"] for r in res.rows], res.weights.shape
    ([0], (64, 3))
    """
    return GroupResult(
        tuple(iter_tasks(cfg, data, group, snapshots=snapshots, on_images=on_images))
    )

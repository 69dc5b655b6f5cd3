"""Retention metrics: the continual-learning readout, pattern classes and their transitions."""

from __future__ import annotations

import csv
import dataclasses
import tomllib

import numpy as np
import pandas as pd
import pytest

from xbar.data import load_dataset
from xbar.experiments import runner, sequential
from xbar.experiments.config import config_from_dict
from xbar.experiments.retention import (
    NEURON_COLUMNS,
    ContinualReadout,
    class_mean_images,
    pattern_classes,
    transition_table,
)
from xbar.snn.network import Network

THREE_TASKS = """
[experiment]
name = "retention"
rules = ["asp", "powerlaw"]
seeds = [0, 1]
[data]
source = "digits"
assign_per_class = 15
test_per_class = 15
[network]
n_exc = 6
[[tasks]]
classes = [0]
count = 12
[[tasks]]
classes = [1]
count = 12
[[tasks]]
classes = [2, 3]
count = 12
"""


def test_pattern_class_of_hand_built_maps():
    rng = np.random.default_rng(3)
    means = rng.random((3, 16))
    w = np.stack(
        [
            0.2 + 0.5 * means[1],  # an affine copy of class 1: r = 1
            0.7 * means[2] + 0.3 * means[0],  # mostly class 2
            np.full(16, 0.4),  # flat: no pattern
            -means[0] + 2.0,  # the negative of class 0: not class 0
        ],
        axis=1,
    )
    cls, r = pattern_classes(w, means, [5, 6, 7])
    assert cls[0] == 6 and r[0] == pytest.approx(1.0, abs=1e-12)
    assert cls[1] == 7 and 0 < r[1] < 1
    assert cls[2] == -1 and r[2] == 0.0
    assert cls[3] != 5
    # the correlation is Pearson's, column by column
    for j in (1, 3):
        k = [5, 6, 7].index(cls[j])
        assert r[j] == pytest.approx(np.corrcoef(w[:, j], means[k])[0, 1], abs=1e-12)


def test_class_means_are_the_classes_own_images():
    images = np.array([[0.0, 2.0], [2.0, 0.0], [4.0, 4.0]])
    labels = np.array([1, 0, 1])
    assert class_mean_images(images, labels, [0, 1]).tolist() == [[2.0, 0.0], [2.0, 3.0]]


def test_readout_keeps_labels_unless_a_neuron_becomes_as_selective_for_the_new_task():
    r = ContinualReadout.empty(3)
    # task 0: neuron 0 takes 3/4 of the spikes, neuron 2 a quarter, neuron 1 none
    r = r.after_task(np.array([[3, 0, 1], [3, 0, 1]]), np.array([0, 0]), [0])
    assert r.labels.tolist() == [0, -1, 0]
    assert r.strength.tolist() == [0.75, 0.0, 0.25]
    # task 1: a boosted rate doubles every count; shares are what count
    r1 = r.after_task(np.array([[2, 4, 2], [2, 4, 2]]), np.array([1, 1]), [1])
    assert r1.labels.tolist() == [0, 1, 1]  # neuron 0 (share 0.25 < 0.75) keeps class 0
    # the readout before is unchanged (a new one is returned)
    assert r.labels.tolist() == [0, -1, 0]
    with pytest.raises(Exception, match="labels"):
        r.after_task(np.array([[1, 1, 1]]), np.array([0]), [1])


@pytest.mark.slow
def test_continual_readout_never_sees_a_finished_task_s_images(tmp_path, monkeypatch):
    """A spy on the images the network is shown for each readout."""
    cfg = dataclasses.replace(config_from_dict(tomllib.loads(THREE_TASKS)), figures=False)
    data = load_dataset(cfg.data)
    label_of = {img.tobytes(): int(lab) for img, lab in zip(data.images, data.labels, strict=True)}
    seen_by = {"cl": [], "refit": []}
    state = {"in_cl": False, "task": None}
    real_respond = Network.respond
    real_cl = runner.evaluate_continual

    def spy_respond(self, images, **kw):
        classes = {label_of[np.asarray(img).tobytes()] for img in images}
        seen_by["cl" if state["in_cl"] else "refit"].append((state["task"], classes))
        return real_respond(self, images, **kw)

    def spy_cl(net, train, task_classes, *a, **kw):
        state["in_cl"], state["task"] = True, tuple(task_classes)
        try:
            return real_cl(net, train, task_classes, *a, **kw)
        finally:
            state["in_cl"] = False

    monkeypatch.setattr(Network, "respond", spy_respond)
    monkeypatch.setattr(runner, "evaluate_continual", spy_cl)
    sequential.run_experiment(cfg, tmp_path, progress=False)
    assert len(seen_by["cl"]) == 3 * len(cfg.rules) * len(cfg.seeds)
    for task, classes in seen_by["cl"]:
        assert classes <= set(task), (task, classes)
    # the spy sees old tasks' images when the refitted readout uses them
    assert any(len(c) > 2 for _, c in seen_by["refit"])


def test_run_writes_neurons_and_transitions(tmp_path):
    cfg = dataclasses.replace(config_from_dict(tomllib.loads(THREE_TASKS)), figures=False)
    rows = sequential.run_experiment(cfg, tmp_path, progress=False)
    with open(tmp_path / "neurons.csv", newline="") as fh:
        reader = csv.DictReader(fh)
        assert reader.fieldnames == NEURON_COLUMNS
        neurons = list(reader)
    assert len(neurons) == len(rows) * 6
    metrics = pd.read_csv(tmp_path / "metrics.csv")
    for c in (0, 1, 2, 3):
        assert f"acc_cl_{c}" in metrics and f"n_pattern_{c}" in metrics
    # the counts add up to the neurons with a pattern
    nb = pd.DataFrame(neurons).astype({"seed": int, "task": int, "pattern_class": int})
    for _, m in metrics.iterrows():
        sel = nb[(nb.rule == m.rule) & (nb.seed == m.seed) & (nb.task == m.task)]
        for c in (0, 1, 2, 3):
            assert m[f"n_pattern_{c}"] == (sel.pattern_class == c).sum()
    # the first task's continual readout is the refitted one (the same data, one class)
    first = metrics[metrics.task == 0]
    assert (first.acc_seen_cl == first.acc_seen).all()
    tr = pd.read_csv(tmp_path / "transitions.csv")
    assert list(tr.columns) == [
        "rule",
        "from_task",
        "to_task",
        "from_class",
        "to_class",
        "mean_count",
        "n_seeds",
    ]
    for _, df in tr.groupby(["rule", "from_task"]):
        assert df.mean_count.sum() == pytest.approx(6.0)  # every neuron goes somewhere
        assert (df.n_seeds == 2).all()


def test_transition_table_counts_by_hand():
    rows = []
    # seed 0: neuron 0 stays class 0, neuron 1 turns 0 -> 2; seed 1: both stay 0
    for seed, after in ((0, (0, 2)), (1, (0, 0))):
        for j in range(2):
            rows.append(dict(rule="asp", seed=seed, task=0, neuron=j, pattern_class=0))
            rows.append(dict(rule="asp", seed=seed, task=1, neuron=j, pattern_class=after[j]))
    t = transition_table(pd.DataFrame(rows))
    got = {(r.from_class, r.to_class): r.mean_count for r in t.itertuples()}
    assert got == {(0, 0): 1.5, (0, 2): 0.5}

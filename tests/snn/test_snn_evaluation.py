"""Label assignment, prediction and continual-learning metrics on hand-made data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xbar.errors import DataError
from xbar.snn.evaluation import assign_labels, class_accuracies, forgetting, predict


def test_assignment_by_highest_mean_response():
    counts = np.array([[5, 0, 1, 0], [3, 1, 0, 0], [0, 4, 2, 0], [1, 6, 2, 0]])
    labels = np.array([0, 0, 1, 1])
    a = assign_labels(counts, labels, np.array([0, 1]))
    # neuron 2 responds 0.5 to class 0 and 2.0 to class 1; neuron 3 never -> -1
    assert a.tolist() == [0, 1, 1, -1]
    # only the classes offered may be assigned
    assert assign_labels(counts, labels, np.array([0])).tolist() == [0, 0, 0, -1]


def test_assignment_ties_favour_no_class():
    """A neuron answering two classes equally is not given the one listed first."""
    counts = np.array([[2, 1], [2, 0]])  # neuron 0: 2 for class 0 and for class 1
    labels = np.array([0, 1])
    assert assign_labels(counts, labels, np.array([0, 1])).tolist() == [-1, 0]
    many = np.tile(counts, (1, 4000))  # 4000 copies of the tied neuron
    a = assign_labels(many, labels, np.array([1, 0]), rng=np.random.default_rng(1))
    tied = a[0::2]
    assert set(np.unique(tied)) == {0, 1} and abs(np.mean(tied == 0) - 0.5) < 0.03
    assert (a[1::2] == 0).all()


def test_prediction_by_mean_count_per_class():
    assignments = np.array([0, 1, 1, -1])
    counts = np.array(
        [
            [4, 1, 1, 9],  # class 0 mean 4, class 1 mean 1
            [2, 6, 0, 0],  # 2 vs 3
            [0, 0, 0, 9],
        ]
    )  # only the unassigned neuron answered: no prediction
    assert predict(counts, assignments, np.array([0, 1])).tolist() == [0, 1, -1]
    # a class with no neuron scores 0
    assert predict(counts, assignments, np.array([2, 0, 1])).tolist() == [0, 1, -1]


def test_silence_is_no_evidence_for_any_class():
    """An image nobody answered is wrong whichever class is listed first or last."""
    assignments = np.array([0, 1, 2])
    silent = np.zeros((5, 3), dtype=np.int64)
    for order in ([0, 1, 2], [2, 1, 0]):
        pred = predict(silent, assignments, np.array(order), rng=np.random.default_rng(0))
        assert (pred == -1).all()
    # and a class without neurons never wins by default
    assert predict(np.array([[0, 0, 3]]), np.array([2, 2, 2]), np.array([0, 1, 2])).tolist() == [2]


def test_ties_are_broken_uniformly_at_random():
    assignments = np.array([0, 1, 1, 2])
    counts = np.tile([1, 2, 0, 0], (20000, 1))  # class 0 mean 1, class 1 mean 1, class 2 0
    assert (predict(counts, assignments, np.array([0, 1, 2])) == -1).all()
    pred = predict(counts, assignments, np.array([0, 1, 2]), rng=np.random.default_rng(3))
    assert set(np.unique(pred)) == {0, 1}
    assert abs(np.mean(pred == 0) - 0.5) < 0.02  # 20,000 fair coin flips: sd 0.0035
    three = predict(
        np.tile([1, 1, 0, 1], (30000, 1)),
        np.array([0, 1, 1, 2]),
        np.array([0, 1, 2]),
        rng=np.random.default_rng(4),
    )
    for c in (0, 1, 2):  # class 1 mean 0.5: never
        assert abs(np.mean(three == c) - (0.5 if c != 1 else 0.0)) < 0.02


def test_class_accuracies_and_forgetting():
    pred = np.array([0, 0, 1, 1, 2])
    lab = np.array([0, 1, 1, 1, 2])
    acc = class_accuracies(pred, lab, np.array([0, 1, 2, 3]))
    assert acc[0] == 1.0 and acc[1] == pytest.approx(2 / 3) and acc[2] == 1.0
    assert math.isnan(acc[3])
    hist = [{0: 1.0}, {0: 0.8, 1: 0.9}, {0: 0.2, 1: 0.6, 2: 1.0}]
    # best earlier minus final: class 0: 1.0 - 0.2, class 1: 0.9 - 0.6
    assert forgetting(hist, [0, 1]) == pytest.approx((0.8 + 0.3) / 2)
    assert forgetting(hist[:1], []) == 0.0


def test_evaluation_input_errors():
    with pytest.raises(DataError, match="labels must be"):
        assign_labels(np.zeros((3, 2)), np.zeros(2), np.array([0]))
    with pytest.raises(DataError, match="assignments must be"):
        predict(np.zeros((3, 2)), np.zeros(3), np.array([0]))

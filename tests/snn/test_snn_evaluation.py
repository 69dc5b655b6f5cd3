"""Label assignment, prediction and continual-learning metrics on hand-made data."""

from __future__ import annotations

import math

import numpy as np
import pytest

from xbar.errors import DataError
from xbar.snn.evaluation import assign_labels, class_accuracies, forgetting, predict


def test_assignment_by_highest_mean_response():
    counts = np.array([[5, 0, 1, 0],
                       [3, 1, 0, 0],
                       [0, 4, 2, 0],
                       [1, 6, 2, 0]])
    labels = np.array([0, 0, 1, 1])
    a = assign_labels(counts, labels, np.array([0, 1]))
    # neuron 2 responds 0.5 to class 0 and 2.0 to class 1; neuron 3 never -> -1
    assert a.tolist() == [0, 1, 1, -1]
    # only the classes offered may be assigned
    assert assign_labels(counts, labels, np.array([0])).tolist() == [0, 0, 0, -1]


def test_prediction_by_mean_count_per_class():
    assignments = np.array([0, 1, 1, -1])
    counts = np.array([[4, 1, 1, 9],   # class 0 mean 4, class 1 mean 1
                       [2, 6, 0, 0],   # 2 vs 3
                       [0, 0, 0, 0]])  # tie -> first class
    assert predict(counts, assignments, np.array([0, 1])).tolist() == [0, 1, 0]
    # a class with no neuron scores 0
    assert predict(counts, assignments, np.array([2, 0, 1])).tolist() == [0, 1, 2]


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

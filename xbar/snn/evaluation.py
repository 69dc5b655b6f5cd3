"""Label assignment, prediction and continual-learning metrics.

Diehl & Cook's evaluation: each excitatory neuron is assigned the class for
which its mean response over labelled images is highest (``-1`` if it never
responds); an image is predicted as the class whose assigned neurons have the
highest mean spike count (no response: no prediction; ties broken at random).
"""

from __future__ import annotations

import numpy as np

from xbar.errors import DataError


def _check(counts: np.ndarray, labels: np.ndarray | None = None) -> np.ndarray:
    counts = np.asarray(counts)
    if counts.ndim != 2:
        raise DataError(
            f"counts must be (n_images, n_neurons) (got shape {counts.shape})", field="counts"
        )
    if labels is not None and np.shape(labels) != (counts.shape[0],):
        raise DataError(
            f"labels must be ({counts.shape[0]},) (got shape {np.shape(labels)})", field="labels"
        )
    return counts


def _best_class(
    scores: np.ndarray, classes: np.ndarray, rng: np.random.Generator | None
) -> np.ndarray:
    """The class (``classes[column]``) of each row's highest score; ``-1`` where none is positive.

    Exact ties between the highest scores are broken uniformly at random with
    ``rng`` (numbers are drawn only for tied rows); without ``rng`` a tied row
    gets ``-1`` as well, so that no class is favoured by its place in the list.
    """
    out = np.full(scores.shape[0], -1, dtype=np.int64)
    if scores.shape[1] == 0:
        return out
    classes = np.asarray(classes, dtype=np.int64)
    best = scores.max(axis=1)
    top = scores == best[:, None]
    n_top = top.sum(axis=1)
    clear = (best > 0) & (n_top == 1)
    out[clear] = classes[np.argmax(scores[clear], axis=1)]
    tied = np.flatnonzero((best > 0) & (n_top > 1))
    if rng is not None and tied.size:
        # the r-th of each tied row's top columns, r uniform in [0, n_top)
        pick = np.floor(rng.random(tied.size) * n_top[tied]).astype(np.int64)
        rank = np.cumsum(top[tied], axis=1) - 1
        out[tied] = classes[np.argmax(top[tied] & (rank == pick[:, None]), axis=1)]
    return out


def assign_labels(
    counts: np.ndarray,
    labels: np.ndarray,
    classes: np.ndarray,
    *,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Assign each neuron the class of its highest mean response.

    Parameters
    ----------
    counts
        ``(n_images, n_neurons)`` spike counts on labelled images.
    labels
        ``(n_images,)`` their classes.
    classes
        The classes that may be assigned (e.g. the classes seen so far).
    rng
        Random generator for breaking exact ties between classes (keyword-only);
        without one a tied neuron is left unassigned.

    Returns
    -------
    numpy.ndarray
        ``(n_neurons,)`` int64 class per neuron, ``-1`` for a neuron that did not
        respond to any image of ``classes`` (or is tied and no ``rng`` was given).

    Examples
    --------
    >>> assign_labels(np.array([[3, 0], [0, 2]]), np.array([0, 1]), np.array([0, 1])).tolist()
    [0, 1]
    """
    counts = _check(counts, labels)
    labels = np.asarray(labels)
    classes = np.asarray(classes)
    means = np.zeros((classes.size, counts.shape[1]))
    for k, c in enumerate(classes):
        sel = labels == c
        if sel.any():
            means[k] = counts[sel].mean(axis=0)
    return _best_class(means.T, classes, rng)


def predict(
    counts: np.ndarray,
    assignments: np.ndarray,
    classes: np.ndarray,
    *,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """Predict each image's class by the mean spike count of each class's neurons.

    A class with no assigned neuron scores 0.  An image that no assigned neuron
    responded to (every score 0) gets no class, ``-1``, and so counts as wrong:
    silence is not evidence for any class (taking the first or last class
    instead would credit whichever class is listed there).  Exact ties between
    the best scores are broken uniformly at random with ``rng``; without one
    they are left unclassified (``-1``) too.

    Parameters
    ----------
    counts
        ``(n_images, n_neurons)`` spike counts.
    assignments
        ``(n_neurons,)`` class of each neuron (``-1``: none).
    classes
        The classes that may be predicted.
    rng
        Random generator for breaking ties (keyword-only).

    Returns
    -------
    numpy.ndarray
        ``(n_images,)`` predicted class, ``-1`` where there is no prediction.

    Examples
    --------
    >>> predict(np.array([[1, 4], [5, 0], [0, 0]]), np.array([0, 1]), np.array([0, 1])).tolist()
    [1, 0, -1]
    """
    counts = _check(counts)
    assignments = np.asarray(assignments)
    classes = np.asarray(classes)
    if assignments.shape != (counts.shape[1],):
        raise DataError(
            f"assignments must be ({counts.shape[1]},) (got {assignments.shape})",
            field="assignments",
        )
    scores = np.zeros((counts.shape[0], classes.size))
    for k, c in enumerate(classes):
        sel = assignments == c
        if sel.any():
            scores[:, k] = counts[:, sel].mean(axis=1)
    return _best_class(scores, classes, rng)


def class_accuracies(
    predicted: np.ndarray, labels: np.ndarray, classes: np.ndarray
) -> dict[int, float]:
    """Accuracy on each class of ``classes`` (NaN for a class without test images).

    Parameters
    ----------
    predicted, labels
        ``(n,)`` predicted and true classes.
    classes
        The classes to report.

    Returns
    -------
    dict
        Class -> the fraction of its images predicted right.
    """
    predicted = np.asarray(predicted)
    labels = np.asarray(labels)
    out = {}
    for c in np.asarray(classes):
        sel = labels == c
        out[int(c)] = float(np.mean(predicted[sel] == c)) if sel.any() else float("nan")
    return out


def forgetting(history: list[dict[int, float]], seen_before: list[int]) -> float:
    """Mean over ``seen_before`` classes of (best earlier accuracy - latest accuracy).

    ``history`` holds the per-class accuracies after each task so far, the
    latest last; the best is taken over the tasks before the latest.  Returns
    0 when there is no earlier class.

    Examples
    --------
    >>> forgetting([{0: 0.9}, {0: 0.5, 1: 0.8}], [0])
    0.4
    """
    if not seen_before or len(history) < 2:
        return 0.0
    vals = []
    for c in seen_before:
        earlier = [h[c] for h in history[:-1] if c in h and not np.isnan(h[c])]
        if earlier and not np.isnan(history[-1].get(c, np.nan)):
            vals.append(max(earlier) - history[-1][c])
    return round(float(np.mean(vals)), 12) if vals else 0.0

"""What a network retains: a continual-learning readout, pattern classes and their transitions.

The Diehl & Cook readout (:func:`xbar.experiments.sequential.evaluate`) assigns every
neuron's label again after each task from labelled images of *all* classes seen so far: it
refits the readout on old tasks' data, so a class can score well after its neurons have
been overwritten, as long as some neuron still answers it best.  The functions here measure
retention without that help:

* :class:`ContinualReadout` assigns labels at the end of each task from that task's data
  only and keeps them afterwards unless a later task's data takes the neuron over
  (``acc_seen_cl``, ``acc_cl_<c>``, ``forgetting_cl``);
* :func:`pattern_classes` says which class each neuron's weight map looks like (the class
  whose mean training image it correlates best with), read from the weights alone;
* :func:`transition_table` counts how the pattern classes change from one task to the next.

Definitions and worked examples: ``docs/network.md`` ("Retention").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from xbar.errors import DataError

NEURON_COLUMNS = [
    "rule",
    "seed",
    "task",
    "neuron",
    "label",
    "pattern_class",
    "pattern_r",
    "theta_mV",
    "decay_exponent",
    "decay_removed",
]
TRANSITION_COLUMNS = [
    "rule",
    "from_task",
    "to_task",
    "from_class",
    "to_class",
    "mean_count",
    "n_seeds",
]


@dataclass(frozen=True)
class ContinualReadout:
    """Neuron labels that use no data of a task after that task has ended.

    Attributes
    ----------
    labels
        ``(n_neurons,)`` class of each neuron, ``-1`` for none yet.
    strength
        ``(n_neurons,)`` the neuron's share of all the network's spikes on its label's
        images when that label was given (0 for an unlabelled neuron).

    Notes
    -----
    At the end of task ``k`` the network (frozen) is shown labelled training images of task
    ``k``'s classes only.  For each class ``c`` of the task, neuron ``j``'s *share* is its
    mean spike count on ``c``'s images over the sum of every neuron's mean count (a share
    does not change when the input rate is boosted).  A neuron takes the class of the task
    where its share is highest when that share is positive and at least its ``strength``:
    it now answers ``c`` at least as selectively as it answered its old class when that was
    assigned.  Otherwise it keeps its label.  Old tasks' images are never shown again.
    """

    labels: np.ndarray
    strength: np.ndarray

    @classmethod
    def empty(cls, n_neurons: int) -> ContinualReadout:
        """A readout with no neuron labelled."""
        return cls(np.full(n_neurons, -1, dtype=np.int64), np.zeros(n_neurons))

    def after_task(
        self, counts: np.ndarray, labels: np.ndarray, task_classes: Sequence[int]
    ) -> ContinualReadout:
        """The readout after a task, from the network's responses to that task's images.

        Parameters
        ----------
        counts
            ``(n_images, n_neurons)`` spike counts on labelled training images of the task.
        labels
            ``(n_images,)`` their classes, each one of ``task_classes``.
        task_classes
            The classes of the task that has just ended.

        Returns
        -------
        ContinualReadout
            A new readout (this one is unchanged).

        Examples
        --------
        >>> r = ContinualReadout.empty(3).after_task(
        ...     np.array([[4, 0, 1], [6, 0, 1]]), np.array([0, 0]), [0])
        >>> r.labels.tolist(), r.strength.tolist()
        ([0, -1, 0], [0.8333333333333334, 0.0, 0.16666666666666666])
        >>> r.after_task(np.array([[1, 6, 1]]), np.array([1]), [1]).labels.tolist()
        [0, 1, 0]
        """
        counts = np.asarray(counts, dtype=float)
        labels = np.asarray(labels)
        task_classes = np.asarray(list(task_classes), dtype=np.int64)
        if counts.ndim != 2 or counts.shape[1] != self.labels.size:
            raise DataError(
                f"counts must be (n_images, {self.labels.size}) (got shape {counts.shape})",
                field="counts",
            )
        if labels.shape != (counts.shape[0],) or not np.isin(labels, task_classes).all():
            raise DataError("labels must give one of the task's classes per image", field="labels")
        means = np.zeros((task_classes.size, self.labels.size))
        for k, c in enumerate(task_classes):
            sel = labels == c
            if sel.any():
                means[k] = counts[sel].mean(axis=0)
        totals = means.sum(axis=1, keepdims=True)
        means = np.divide(means, totals, out=np.zeros_like(means), where=totals > 0)
        best = np.argmax(means, axis=0)
        m = means[best, np.arange(self.labels.size)]
        take = (m > 0) & (m >= self.strength)
        return ContinualReadout(
            np.where(take, task_classes[best], self.labels), np.where(take, m, self.strength)
        )


def class_mean_images(images: np.ndarray, labels: np.ndarray, classes: Sequence[int]) -> np.ndarray:
    """``(n_classes, n_pixels)`` mean image of each class of ``classes``."""
    images = np.asarray(images, dtype=float)
    labels = np.asarray(labels)
    out = np.zeros((len(classes), images.shape[1]))
    for k, c in enumerate(classes):
        sel = labels == c
        if not sel.any():
            raise DataError(
                f"no images of class {c} for its mean image", field="classes", value=int(c)
            )
        out[k] = images[sel].mean(axis=0)
    return out


def pattern_classes(
    weights: np.ndarray, means: np.ndarray, classes: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Each neuron's pattern class: the class whose mean image its weight map is most like.

    Parameters
    ----------
    weights
        ``(n_pixels, n_neurons)`` input weights (one column per neuron).
    means
        ``(n_classes, n_pixels)`` mean training image of each class.
    classes
        The class of each row of ``means``.

    Returns
    -------
    pattern_class, pattern_r
        ``(n_neurons,)`` the class of highest Pearson correlation between the neuron's
        weight column and the class's mean image, and that correlation; ``-1`` and 0 for a
        flat weight map (no pattern at all).

    Examples
    --------
    >>> means = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    >>> w = np.array([[0.9, 0.1, 0.5], [0.2, 0.2, 0.5], [0.1, 0.8, 0.5]])
    >>> c, r = pattern_classes(w, means, [0, 1])
    >>> c.tolist(), np.round(r, 3).tolist()
    ([0, 1, -1], [0.993, 0.991, 0.0])
    """
    w = np.asarray(weights, dtype=float)
    means = np.asarray(means, dtype=float)
    classes = np.asarray(list(classes), dtype=np.int64)
    if w.ndim != 2 or means.ndim != 2 or w.shape[0] != means.shape[1]:
        raise DataError(
            f"weights {w.shape} and class means {means.shape} disagree on the number of pixels",
            field="weights",
        )
    wc = w - w.mean(axis=0)
    mc = means - means.mean(axis=1, keepdims=True)
    wn = np.sqrt((wc**2).sum(axis=0))
    mn = np.sqrt((mc**2).sum(axis=1))
    scale = max(float(np.abs(w).max(initial=0.0)), 1e-300)
    flat = wn <= 1e-12 * scale * np.sqrt(w.shape[0])
    with np.errstate(invalid="ignore", divide="ignore"):
        r = (mc @ wc) / (mn[:, None] * np.where(flat, 1.0, wn)[None, :])
    r = np.where(np.isfinite(r), r, -np.inf)
    best = np.argmax(r, axis=0)
    rb = r[best, np.arange(w.shape[1])]
    cls = np.where(flat | ~np.isfinite(rb), -1, classes[best])
    return cls, np.where(cls < 0, 0.0, rb)


def transition_table(neurons, rule_keys: Sequence[str] = ("rule",)):
    """Transition counts of pattern classes between consecutive tasks.

    Parameters
    ----------
    neurons
        A :class:`pandas.DataFrame` with the columns of ``neurons.csv``
        (:data:`NEURON_COLUMNS`, plus any of ``rule_keys``).
    rule_keys
        Columns that name one run kind (``rule``, and ``synapses`` for device runs).

    Returns
    -------
    pandas.DataFrame
        One row per run kind, task pair and ``(from_class, to_class)`` seen, with
        ``mean_count`` (neurons per seed, averaged over every seed of that kind, zeros
        included) and ``n_seeds``.
    """
    import pandas as pd

    keys = list(rule_keys)
    cols = keys + [c for c in TRANSITION_COLUMNS if c != "rule"]
    rows = []
    for kind, df in neurons.groupby(keys, sort=False):
        kind = kind if isinstance(kind, tuple) else (kind,)
        tasks = sorted(df["task"].unique())
        for k0, k1 in zip(tasks[:-1], tasks[1:], strict=True):
            a = df[df["task"] == k0].set_index(["seed", "neuron"])["pattern_class"]
            b = df[df["task"] == k1].set_index(["seed", "neuron"])["pattern_class"]
            pair = pd.concat({"from": a, "to": b}, axis=1, join="inner").reset_index()
            n_seeds = pair["seed"].nunique()
            if n_seeds == 0:
                continue
            counts = pair.groupby(["from", "to"]).size()
            for (c0, c1), n in counts.items():
                rows.append(
                    list(kind)
                    + [int(k0), int(k1), int(c0), int(c1), round(n / n_seeds, 6), int(n_seeds)]
                )
    return pd.DataFrame(rows, columns=cols)


def format_transitions(table) -> str:
    """The transition table as text: one matrix (from class × to class) per run kind and task
    pair, entries the mean number of neurons per seed (``-1``: no pattern)."""
    lines = []
    keys = [c for c in table.columns if c not in TRANSITION_COLUMNS or c == "rule"]
    for kind, df in table.groupby(keys + ["from_task", "to_task"], sort=False):
        *name, k0, k1 = kind
        classes = sorted(set(df["from_class"]) | set(df["to_class"]))
        n = int(df["n_seeds"].iloc[0])
        lines.append(
            f"pattern classes {'/'.join(map(str, name))}, task {k0} -> {k1} "
            f"(neurons per seed, mean of {n}; rows: after task {k0})"
        )
        lines.append("        " + "".join(f"{c:>7}" for c in classes))
        m = {(r.from_class, r.to_class): r.mean_count for r in df.itertuples()}
        for c0 in classes:
            if not any((c0, c1) in m for c1 in classes):
                continue
            lines.append(f"{c0:>7} " + "".join(f"{m.get((c0, c1), 0.0):7.2f}" for c1 in classes))
    return "\n".join(lines)

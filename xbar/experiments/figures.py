"""The figures ``xbar run`` draws after each task of its first seed, with their data beside
them (drawn by :mod:`xbar.experiments.plots`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from xbar.experiments.config import TaskSpec


def figure_tag(group: tuple[str, int, str]) -> str:
    """The name a run's figures carry: the rule, with ``_ideal`` for the ideal comparison of
    a device config."""
    rule, _, kind = group
    return f"{rule}_ideal" if kind == "ideal" else rule


def task_figures(out: Path, result, shape: tuple[int, int], task: TaskSpec, *, last: bool) -> None:
    """Draw one task's figures from its :class:`~xbar.experiments.runner.TaskResult`.

    Writes ``weights_<tag>_task<k>.png`` and ``.npy`` (the weights after task ``k``, the
    map labelled with the refitted readout's classes); for a device run taken with
    ``snapshots`` also ``conductances_<tag>_task<k>.npz`` (``g_S`` and the network time
    ``time_s``) and its histogram, and after the last task ``pulses_<tag>.png``, the
    pulses each weight cell took.
    """
    from xbar.experiments import plots

    rule_name, seed, kind = result.group
    k = result.task
    tag = figure_tag(result.group)
    what = f"{rule_name}, seed {seed}" + (f", {kind}" if kind else "")
    plots.save_weight_map(
        result.weights,
        shape,
        out / f"weights_{tag}_task{k}.png",
        title=f"{what}, after task {k} (class {' '.join(map(str, task.classes))})",
        labels=result.assignments,
    )
    np.save(out / f"weights_{tag}_task{k}.npy", result.weights)
    if result.conductances_S is None:
        return
    g = result.conductances_S
    np.savez(out / f"conductances_{tag}_task{k}.npz", g_S=g, time_s=result.time_s)
    plots.save_conductance_histogram(
        g,
        out / f"conductances_{tag}_task{k}.png",
        window_S=result.window_S,
        title=f"{what}: cell conductances after task {k}",
    )
    if last and result.pulse_counts is not None:
        plots.save_pulse_map(
            result.pulse_counts,
            shape,
            out / f"pulses_{tag}.png",
            title=f"{what}:\npulses per weight cell over the run",
        )

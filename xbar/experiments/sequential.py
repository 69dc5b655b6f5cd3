"""The continual-learning experiment behind ``xbar run``: every rule and seed of a config.

:func:`run_experiment` checks the output folder (refusing a used one, resuming or clearing
it), writes the run record, then runs each (rule, seed) not yet finished
(:mod:`xbar.experiments.runner`, which writes nothing) and writes each task's results as it
is evaluated (:mod:`xbar.experiments.results`, so an interrupted run keeps every finished
row) and the first seed's figures (:mod:`xbar.experiments.figures`).

The names of the runner and the result files are importable from here too.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from xbar import __version__
from xbar.experiments.config import ExperimentConfig
from xbar.experiments.figures import task_figures
from xbar.experiments.results import (
    BASE_COLUMNS,
    DEVICE_COLUMNS,
    RUN_FILES,
    append_task,
    config_hash,
    done_groups,
    merge_pulses,
    metric_columns,
    neuron_columns,
    prepare_folder,
    read_metrics,
    start_tables,
    write_run_record,
    write_transitions,
)
from xbar.experiments.runner import (
    check_memory,
    device_store,
    evaluate,
    evaluate_continual,
    iter_tasks,
    prepare_data,
    run_groups,
    split_by_index,
    task_indices,
)
from xbar.synapses.records import PULSE_COLUMNS

__all__ = [
    "BASE_COLUMNS",
    "DEVICE_COLUMNS",
    "PULSE_COLUMNS",
    "RUN_FILES",
    "check_memory",
    "config_hash",
    "device_store",
    "evaluate",
    "evaluate_continual",
    "metric_columns",
    "neuron_columns",
    "prepare_folder",
    "read_metrics",
    "run_experiment",
    "run_groups",
    "split_by_index",
    "task_indices",
    "write_transitions",
]


def run_experiment(
    cfg: ExperimentConfig,
    out_dir: str | Path,
    *,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    on_row: Callable[[dict], None] | None = None,
    argv: Sequence[str] | None = None,
) -> list[dict]:
    """Run every rule and seed of ``cfg``; write ``metrics.csv``, figures and the run record.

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
    argv
        The command line after ``xbar`` that ``run.json`` records as ``command`` (default:
        this process's arguments).

    Returns
    -------
    list of dict
        The metrics rows written by this call.

    Notes
    -----
    The run record is :mod:`xbar.records`' ``config.toml`` and ``run.json``; ``run.json``
    adds ``seeds`` and ``rules``, and its ``config_hash`` covers what a resume must match
    (:func:`~xbar.experiments.results.comparable`).

    With a ``[synapses]`` table the weights live in a device crossbar
    (:class:`xbar.synapses.DeviceSynapses`); each task's row then also counts the
    pulses and energy of its training, every applied pulse is saved to
    ``DIR/pulses.parquet`` (unless ``record_pulses = false``), and the first seed's
    conductances after each task are saved (``conductances_<rule>_task<k>.npz``: ``g_S``
    and the network time ``time_s``; with a histogram) beside its weight maps, plus a map
    of the pulses each cell took.
    """
    out = Path(out_dir)
    data = prepare_data(cfg)
    ds = data.data
    resolved = cfg.network.resolve(ds.n_pixels, ds.mean_fill)
    check_memory(cfg, ds.n_pixels)
    doc = cfg.to_dict()
    doc["run"] = {
        "xbar_version": __version__,
        "n_inputs": ds.n_pixels,
        "n_train_images": len(data.train),
        "n_test_images": len(data.test),
        "mean_fill": ds.mean_fill,
        "column_total": resolved.column_total,
        "input_gain": resolved.input_gain,
    }
    earlier_rows = prepare_folder(cfg, out, doc, resume=resume, overwrite=overwrite)
    out.mkdir(parents=True, exist_ok=True)  # only now: a refused run leaves no folder
    write_run_record(out, cfg, doc, argv=argv)
    done = done_groups(earlier_rows, len(cfg.tasks)) if resume else set()
    start_tables(out, cfg, earlier_rows, done)
    record = cfg.synapses is not None and cfg.synapses.record_pulses

    todo = [g for g in run_groups(cfg) if g not in done]
    bar = None
    if progress:
        from tqdm import tqdm

        total = len(todo) * sum(t.count for t in cfg.tasks)
        bar = tqdm(total=total, unit="img", desc=cfg.name, leave=False)
    last = len(cfg.tasks) - 1
    rows: list[dict] = []
    try:
        for group in todo:
            rule_name, seed, kind = group
            label = f"{rule_name} seed {seed}" + (f" {kind}" if kind else "")
            figures = cfg.figures and seed == cfg.seeds[0]
            if bar is not None:
                bar.set_postfix_str(f"{label} task 0")
            tasks = iter_tasks(
                cfg, data, group, snapshots=figures, on_images=None if bar is None else bar.update
            )
            for result in tasks:
                k = result.task
                append_task(out, cfg, result)
                rows.append(result.row)
                if on_row is not None:
                    on_row(result.row)
                if figures:
                    task_figures(out, result, ds.shape, cfg.tasks[k], last=k == last)
                if bar is not None and k < last:
                    bar.set_postfix_str(f"{label} task {k + 1}")
    finally:
        if bar is not None:
            bar.close()
        if record:
            # every kept run's pulses too: a resume may run fewer seeds or rules than it keeps
            kept = sorted(done - set(run_groups(cfg)), key=lambda g: (g[0], int(g[1]), g[2]))
            merge_pulses(out, [*kept, *run_groups(cfg)], len(cfg.tasks))
        write_transitions(out, cfg)
    return rows

"""The files ``xbar run`` writes: the run record, ``metrics.csv``, ``neurons.csv``, the pulse
table and ``transitions.csv``, and the checks that let a run resume its folder.

A task's rows are appended as soon as it is evaluated, each file's rows in one write and
flushed, ``neurons.csv`` before ``metrics.csv`` (a finished metrics row has its neurons on
disk); whole-table files are written beside and renamed into place.  A resume keeps the
(rule, seed) runs whose every task is in ``metrics.csv`` and redoes the others.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from xbar import records
from xbar.errors import ConfigError, DataError
from xbar.experiments.config import ExperimentConfig
from xbar.experiments.retention import NEURON_COLUMNS, transition_table

BASE_COLUMNS = ["rule", "seed", "task", "classes_seen", "acc_seen", "acc_latest", "forgetting"]
#: The decay phase's share of a task (``neurons.csv``'s ``decay_exponent`` and
#: ``decay_removed``), averaged over the neurons that won the previous task (labelled with one
#: of its classes after it; empty for the first task) and over the rest.
DECAY_COLUMNS = [
    "decay_exponent_winners",
    "decay_removed_winners",
    "decay_exponent_rest",
    "decay_removed_rest",
]
DEVICE_COLUMNS = [
    "pulses_program",
    "pulses_decay",
    "pulses_verify",
    "pulses_disturb",
    "e_program_J",
    "e_read_J",
]

#: What ``xbar run`` writes into its folder (removed by ``overwrite``).
RUN_FILES = (
    "metrics.csv",
    "neurons.csv",
    "transitions.csv",
    *records.RECORD_FILES,
    "pulses.parquet",
    "weights_*.png",
    "weights_*.npy",
    "conductances_*.npz",
    "conductances_*.png",
    "pulses_*.png",
)


def metric_columns(cfg: ExperimentConfig) -> list[str]:
    """The columns of ``metrics.csv`` for ``cfg``: the refitted readout's, the continual-learning
    readout's, the pattern-class counts, the decay phase's share (:data:`DECAY_COLUMNS`;
    device runs add ``synapses`` and the pulse and energy counts)."""
    classes = sorted(cfg.classes)
    acc = [f"acc_{c}" for c in classes]
    retained = (
        ["acc_seen_cl", "forgetting_cl"]
        + [f"acc_cl_{c}" for c in classes]
        + [f"n_pattern_{c}" for c in classes]
    )
    retained += DECAY_COLUMNS
    if cfg.synapses is None:
        return BASE_COLUMNS + acc + retained
    return BASE_COLUMNS[:3] + ["synapses"] + BASE_COLUMNS[3:] + acc + retained + DEVICE_COLUMNS


def neuron_columns(cfg: ExperimentConfig) -> list[str]:
    """The columns of ``neurons.csv`` (device runs add ``synapses`` after ``seed``)."""
    if cfg.synapses is None:
        return list(NEURON_COLUMNS)
    return NEURON_COLUMNS[:2] + ["synapses"] + NEURON_COLUMNS[2:]


def group_of(row: dict) -> tuple[str, int, str]:
    """The ``(rule, seed, synapses)`` run a ``metrics.csv`` or ``neurons.csv`` row belongs to."""
    return row["rule"], int(row["seed"]), row.get("synapses", "")


def done_groups(rows: Iterable[dict], n_tasks: int) -> set[tuple[str, int, str]]:
    """The runs of ``rows`` that hold a row for every one of the ``n_tasks`` tasks."""
    tasks: dict[tuple[str, int, str], set[int]] = {}
    for row in rows:
        tasks.setdefault(group_of(row), set()).add(int(row["task"]))
    return {k for k, v in tasks.items() if len(v) == n_tasks}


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
        raise DataError(
            "is not a text CSV file; move it away or use --overwrite", source=src
        ) from None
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
        raise DataError(
            "has another header than this config writes (columns "
            f"{','.join(header[:6])}…); it holds another run; use --overwrite",
            source=src,
        )
    rows = []
    for k, fields in enumerate(reader[1:], start=2):
        if len(fields) != len(columns):
            raise DataError(
                f"line {k} has {len(fields)} fields, not {len(columns)}: the file "
                "is damaged; move it away or use --overwrite",
                source=src,
            )
        row = dict(zip(columns, fields, strict=True))
        for key in ("seed", "task"):
            try:
                int(row[key])
            except ValueError:
                raise DataError(
                    f"line {k}: {key} {row[key][:20]!r} is not an integer; the file is damaged",
                    source=src,
                ) from None
        if not 0 <= int(row["task"]) < n_tasks:
            raise DataError(
                f"line {k}: task {row['task']} is outside this config's {n_tasks} tasks", source=src
            )
        rows.append(row)
    return rows


def comparable(doc: dict) -> dict:
    """The resolved config without what a resume may change: the seeds, the rules and their
    parameter tables (each (rule, seed) run is complete on its own; :func:`prepare_folder`
    still refuses a rule whose table changed), and the ``[run]`` table (version and input
    scaling, written for information)."""
    from xbar.learning.rules import RULE_NAMES

    out = {k: v for k, v in doc.items() if k not in RULE_NAMES and k != "run"}
    out["experiment"] = {
        k: v for k, v in doc.get("experiment", {}).items() if k not in ("seeds", "rules")
    }
    return out


def _refuse_differences(diff: list[str], out: Path) -> None:
    if diff:
        shown = ", ".join(diff[:8]) + (f" and {len(diff) - 8} more" if len(diff) > 8 else "")
        raise ConfigError(
            f"--resume: the earlier run in this folder had another config "
            f"(differs in {shown}); use another --out or --overwrite",
            source=str(out),
        )


def _same_file(a: str | Path, b: Path) -> bool:
    try:
        return Path(a).resolve() == b.resolve()
    except OSError:
        return False


def _plain_json(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str))


def _differences(a: Any, b: Any, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _differences(a.get(k), b.get(k), f"{path}.{k}" if path else k)
        return out
    if (
        isinstance(a, list)
        and isinstance(b, list)
        and len(a) == len(b)
        and all(isinstance(x, dict) for x in a + b)
    ):
        out = []
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            out += _differences(x, y, f"{path}[{i}]")
        return out
    return [] if a == b else [path]


def config_hash(doc: dict) -> str:
    """SHA-256 (16 hex digits) of the comparable part of a resolved config
    (:func:`xbar.records.config_hash` of :func:`comparable`)."""
    return records.config_hash(comparable(doc))


def write_run_record(
    out: Path, cfg: ExperimentConfig, doc: dict, *, argv: Sequence[str] | None = None
) -> None:
    """``OUT/config.toml`` and ``OUT/run.json`` (:func:`xbar.records.write_record`) for the
    resolved config ``doc`` of ``cfg``; ``run.json`` adds ``seeds`` and ``rules``, and its
    ``config_hash`` is that of :func:`comparable` (the part a resume must match)."""
    records.write_record(
        out,
        doc,
        header=f"Resolved config of {cfg.name}; rerun with: xbar run config.toml --out DIR",
        argv=argv,
        hash_of=comparable(doc),
        seeds=list(cfg.seeds),
        rules=list(cfg.rules),
    )


def _earlier_config(out: Path) -> dict | None:
    """The resolved config of the run recorded in ``out`` (``run.json``, else ``config.toml``;
    a folder written before every command shared :mod:`xbar.records` holds the same two)."""
    info = records.read_record(out)
    old = info.get("config") if info is not None else None
    if isinstance(old, dict):
        return old
    if (out / "config.toml").is_file():
        import tomllib

        try:
            return tomllib.loads((out / "config.toml").read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError):
            return None
    return None


def prepare_folder(
    cfg: ExperimentConfig, out: Path, doc: dict, *, resume: bool, overwrite: bool
) -> list[dict]:
    """Check (and with ``overwrite`` clear) an output folder before a run writes into it;
    returns the finished rows a resume keeps.

    Raises
    ------
    ConfigError
        The folder holds an earlier run and neither ``resume`` nor ``overwrite`` is given, or
        ``resume`` is given and the earlier run's config differs (the fields are named).
    With ``resume``, ``doc`` gains the tables of the rules whose rows the folder keeps but
    this run does not run.
    DataError
        ``resume`` is given and the earlier ``metrics.csv`` is damaged (left untouched).
    """
    config_in = cfg.source
    own = resume and records.read_record(out) is not None  # the folder's own run record
    if own and config_in and _same_file(config_in, out / "config.toml"):
        config_in = None  # resuming from that record: it is rewritten as it is
    records.refuse_input_targets(
        out,
        {"config": config_in, "card file": cfg.synapses and cfg.synapses.card_record.source},
        files=[n for n in RUN_FILES if "*" not in n],
    )
    metrics = out / "metrics.csv"
    earlier = [n for n in ("metrics.csv", *records.RECORD_FILES) if (out / n).exists()]
    if not earlier:
        return []
    if resume and overwrite:
        raise ConfigError("give --resume or --overwrite, not both", source=str(out))
    other = records.written_by_other(out, "xbar run")
    if other is not None:  # its other results would stay beside ours
        raise ConfigError(
            f"holds the results of another command (`{other}`); use another --out",
            source=str(out),
        )
    if overwrite:  # set aside until the run succeeds (put back if it fails)
        from xbar.setaside import remove_earlier

        names = [f.name for pattern in RUN_FILES for f in out.glob(pattern)]
        remove_earlier(out, [*names, ".pulses"], (*RUN_FILES, ".pulses"))
        return []
    if not resume:
        raise ConfigError(
            f"holds an earlier run's results ({', '.join(earlier)}); use --resume "
            "to continue it or --overwrite to replace it",
            source=str(out),
        )
    old_doc = _earlier_config(out)
    if old_doc is None:
        raise ConfigError(
            "holds results whose config cannot be read (run.json, config.toml); use --overwrite",
            source=str(out),
        )
    new, old = _plain_json(comparable(doc)), _plain_json(comparable(old_doc))
    _refuse_differences(_differences(new, old), out)  # before reading metrics.csv
    rows = read_metrics(metrics, metric_columns(cfg), len(cfg.tasks)) if metrics.is_file() else []
    kept = {group[0] for group in done_groups(rows, len(cfg.tasks))}
    # a rule whose finished rows are kept keeps them only under the same parameters
    diff: list[str] = []
    for rule in sorted(kept):
        if rule in doc and rule in old_doc:
            diff += _differences(_plain_json(doc[rule]), _plain_json(old_doc[rule]), rule)
    _refuse_differences(diff, out)
    # The rows of a rule this run leaves out are kept: so is that rule's table in the record
    # (``doc``), so that a later resume which brings the rule back is held to it.
    for rule in sorted(kept - set(cfg.rules)):
        if rule not in old_doc:
            raise ConfigError(
                f"--resume: holds rows of rule {rule!r} whose parameters its record lacks; "
                "use another --out or --overwrite",
                source=str(out),
            )
        doc[rule] = old_doc[rule]
    return rows


def start_tables(
    out: Path, cfg: ExperimentConfig, earlier_rows: list[dict], done: set[tuple[str, int, str]]
) -> None:
    """Write ``metrics.csv`` and ``neurons.csv`` afresh: their headers and the rows of the
    finished runs ``done`` a resume keeps (``earlier_rows``, and the matching whole rows of
    the earlier ``neurons.csv``)."""
    metrics_path = out / "metrics.csv"
    neurons_path = out / "neurons.csv"
    for path, cols in ((metrics_path, metric_columns(cfg)), (neurons_path, neuron_columns(cfg))):
        kept: list[dict] = []
        if path is metrics_path:
            kept = [r for r in earlier_rows if group_of(r) in done]
        elif done and path.is_file():
            with open(path, newline="") as fh:
                kept = [
                    r for r in csv.DictReader(fh) if None not in r.values() and group_of(r) in done
                ]
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
            writer.writeheader()
            for r in kept:
                writer.writerow(r)


def _append_rows(path: Path, columns: list[str], rows: list[dict]) -> None:
    """Append ``rows`` to the CSV ``path`` in one write, flushed."""
    buf = io.StringIO(newline="")
    csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore").writerows(rows)
    with open(path, "a", newline="") as fh:
        fh.write(buf.getvalue())
        fh.flush()


def pulse_part(out: Path, group: tuple[str, int, str], task: int) -> Path:
    """Where a task's pulse trains wait until :func:`merge_pulses` (``DIR/.pulses/``)."""
    rule, seed, _ = group
    return out / ".pulses" / f"{rule}-{seed}-task{task}.parquet"


def append_task(out: Path, cfg: ExperimentConfig, result) -> None:
    """Write one task's results (a :class:`~xbar.experiments.runner.TaskResult`): its pulse
    part (renamed into place), its ``neurons.csv`` rows, then its ``metrics.csv`` row."""
    if result.pulses is not None:
        path = pulse_part(out, result.group, result.task)
        path.parent.mkdir(exist_ok=True)
        tmp = path.with_suffix(".tmp")
        result.pulses.to_parquet(tmp, index=False)
        tmp.replace(path)
    _append_rows(out / "neurons.csv", neuron_columns(cfg), result.neurons)
    _append_rows(out / "metrics.csv", metric_columns(cfg), [result.row])


def merge_pulses(out: Path, groups: Iterable[tuple[str, int, str]], n_tasks: int) -> None:
    """Concatenate the per-task pulse parts of the device runs ``groups`` (in that order) into
    ``DIR/pulses.parquet``, written beside and renamed into place; nothing without parts."""
    import pandas as pd

    parts = []
    for group in groups:
        if group[2] == "ideal":
            continue
        for k in range(n_tasks):
            path = pulse_part(out, group, k)
            if path.is_file():
                parts.append(pd.read_parquet(path))
    if not parts:
        return
    table = pd.concat(parts, ignore_index=True)
    tmp = out / "pulses.parquet.tmp"
    table.to_parquet(tmp, index=False)
    tmp.replace(out / "pulses.parquet")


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

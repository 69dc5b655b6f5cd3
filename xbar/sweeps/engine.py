"""Running a sweep: local worker processes or a Dask cluster, one atomic record per point.

Each finished point is written at once to ``DIR/points/<point_id>.json`` (a temporary file
renamed into place, so a killed sweep leaves whole records or none); ``DIR/results.csv`` and
``DIR/results.parquet`` are rebuilt from the records as points finish and at the end.
``resume`` skips the points whose record says ``done`` (failed points are run again).
"""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from xbar import __version__
from xbar.errors import ConfigError
from xbar.records import RECORD_FILES, refuse_input_targets
from xbar.sweeps.jobs import execute
from xbar.sweeps.spec import Point, SweepSpec

#: What a sweep writes into its folder besides ``points/``: the tables and the run record.
SWEEP_FILES = ("results.csv", "results.parquet", *RECORD_FILES)
#: The most worker processes a sweep starts (``--workers`` above it is refused).
MAX_WORKERS = 256

#: Leading columns of the results table, before the axes and the metrics.
ID_COLUMNS = ["point_id", "status", "error", "wall_s", "xbar_version", "git_commit"]


def git_commit() -> str:
    """The checkout's commit if xbar runs from a git checkout, else ``""``."""
    here = Path(__file__).resolve().parents[2]
    if not (here / ".git").exists():
        return ""
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def records_dir(out: Path) -> Path:
    return out / "points"


def read_records(out: Path) -> dict[str, dict]:
    """Every whole point record under ``DIR/points`` (a damaged one is skipped)."""
    recs = {}
    folder = records_dir(out)
    if not folder.is_dir():
        return recs
    for f in sorted(folder.glob("*.json")):
        try:
            rec = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and "point_id" in rec:
            recs[rec["point_id"]] = rec
    return recs


def _table(spec: SweepSpec, records: dict[str, dict]):
    import pandas as pd

    axes = list(spec.axes)
    rows = []
    for p in spec.points:
        rec = records.get(p.point_id)
        if rec is None:
            continue
        base = {
            "point_id": p.point_id,
            "status": rec["status"],
            "error": rec["error"],
            "wall_s": rec["wall_s"],
            "xbar_version": rec["xbar_version"],
            "git_commit": rec["git_commit"],
        }
        base.update({a: p.values[a] for a in axes})
        if not rec["rows"]:
            rows.append(base)
        for r in rec["rows"]:
            row = dict(base)
            for k, v in r.items():
                row[k if k not in axes or k == "seed" else f"metric_{k}"] = v
            rows.append(row)
    table = pd.DataFrame(rows)
    lead = [c for c in ID_COLUMNS + axes if c in table.columns]
    return table[lead + [c for c in table.columns if c not in lead]]


def write_tables(out: Path, spec: SweepSpec):
    """``DIR/results.csv`` and ``DIR/results.parquet`` from every record; returns the table."""
    table = _table(spec, read_records(out))
    for name, write in (
        ("results.csv", lambda t, p: t.to_csv(p, index=False)),
        ("results.parquet", lambda t, p: t.to_parquet(p, index=False)),
    ):
        tmp = out / f".{name}.tmp"
        write(table, tmp)
        os.replace(tmp, out / name)
    return table


def _record(result: dict, commit: str) -> dict:
    return {**result, "xbar_version": __version__, "git_commit": commit}


def _one_thread() -> None:
    """A worker process computes on one core: the workers, not threads inside each, share the
    machine (numba's parallel kernels, BLAS and a tiled store's tile threads would otherwise
    oversubscribe it)."""
    os.environ["XBAR_TILE_THREADS"] = "1"
    try:
        import numba

        numba.set_num_threads(1)
    except (ImportError, ValueError):
        pass
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:
        pass


def _numba_threads_started() -> bool:
    try:
        import numba

        numba.threading_layer()  # raises until a parallel kernel has run in this process
        return True
    except ValueError:
        return False
    except ImportError:
        return False


def _start_method():
    """How worker processes start: forked from this process while that is safe (no numba
    OpenMP threads yet: a worker starts in milliseconds with xbar loaded), else forked from
    a fork server that imports xbar once (about a second), else spawned."""
    import multiprocessing as mp

    methods = mp.get_all_start_methods()
    if "fork" in methods and not _numba_threads_started():
        return mp.get_context("fork")
    if "forkserver" in methods:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(
            [
                "xbar.sweeps.jobs",
                "xbar.experiments.sequential",
                "xbar.array.nodal",
                "xbar.devices.simulate",
            ]
        )
        return ctx
    return mp.get_context("spawn")


def _local(points: list[Point], workers: int) -> Iterable[dict]:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    if workers == 1:  # in this process, on one core like any worker
        import numba

        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            for p in points:
                yield {"started": p.point_id}
                yield execute(p)
        finally:
            numba.set_num_threads(threads)
        return
    ctx = _start_method()

    def failed(p, exc):
        return {
            "point_id": p.point_id,
            "rows": [],
            "status": "failed",
            "error": f"{type(exc).__name__}: {exc}"[:500],
            "wall_s": 0.0,
        }

    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_one_thread) as ex:
        todo = iter(points)
        running = {}

        def submit(p):
            try:
                running[ex.submit(execute, p)] = p
                return {"started": p.point_id}
            except Exception as exc:  # noqa: BLE001 - a broken pool: the point fails
                return failed(p, exc)

        for p in todo:
            yield submit(p)
            if len(running) >= 2 * workers:
                break
        while running:
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for f in done:
                p = running.pop(f)
                try:
                    yield f.result()
                except Exception as exc:  # noqa: BLE001 - a dead worker process
                    yield failed(p, exc)
                nxt = next(todo, None)
                if nxt is not None:
                    yield submit(nxt)


def _dask(points: list[Point], scheduler: str, workers: int) -> Iterable[dict]:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ConfigError(
            "Dask is not installed: pip install 'xbar[dask]'", source="--scheduler", value=scheduler
        ) from None
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ConfigError(
                f"cannot reach the Dask scheduler: {exc}", source="--scheduler", value=scheduler
            ) from None
    try:
        futures = [
            client.submit(execute, p, key=f"xbar-point-{p.point_id}", pure=False, retries=2)
            for p in points
        ]
        for p in points:
            yield {"started": p.point_id}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:  # noqa: BLE001 - the worker died too often
                pid = fut.key.removeprefix("xbar-point-")
                yield {
                    "point_id": pid,
                    "rows": [],
                    "status": "failed",
                    "error": f"{type(exc).__name__}: {exc}"[:500],
                    "wall_s": 0.0,
                }
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _plain(values: Any) -> Any:
    """NumPy scalars and tuples as plain Python values and lists (for TOML)."""
    if isinstance(values, (list, tuple)):
        return [_plain(v) for v in values]
    return values.item() if hasattr(values, "item") else values


def write_sweep_record(spec: SweepSpec, out: Path, argv: Sequence[str] | None = None) -> None:
    """Write the sweep's run record: ``config.toml`` (the sweep file with its base made
    absolute, to give back to ``xbar sweep``) and ``run.json`` (with ``source``, ``kind``,
    ``axes`` and ``points``)."""
    from xbar.records import write_record
    from xbar.tomlread import read_toml

    doc = read_toml(spec.source)
    # each axis as its list of values, in the sweep's order (ranges expanded)
    doc["sweep"] = {**doc["sweep"], "base": spec.base}
    doc["axes"] = {path: _plain(values) for path, values in spec.axes.items()}
    write_record(
        out,
        doc,
        header="The sweep as run (base made absolute); rerun with: xbar sweep config.toml "
        "--out DIR",
        source=str(Path(spec.source).resolve()),
        kind=spec.kind,
        axes=list(spec.axes),
        points=len(spec.points),
        base_sha256=_sha256(spec.base),
        argv=argv,
    )


def _sha256(path: str | Path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _refuse_changed_sweep(spec: SweepSpec, out: Path) -> None:
    """Refuse to resume into ``out`` a sweep other than the one its records are of: the kind,
    how the axes combine, the axes and their values, the base config (its path and the hash of
    its contents) are compared with the stored run record, and what differs is named."""
    from xbar.tomlread import read_toml

    src = str(out)
    try:
        record = json.loads((out / "run.json").read_text(encoding="utf-8"))
        stored = read_toml(out / "config.toml")
    except (OSError, ValueError, ConfigError):
        raise ConfigError(
            "--resume: the earlier sweep's record (run.json, config.toml) cannot be read; "
            "use --overwrite or another --out",
            source=src,
        ) from None
    old_sweep, old_axes = stored.get("sweep", {}), stored.get("axes", {})
    new_axes = {path: _plain(values) for path, values in spec.axes.items()}
    diff = []
    if record.get("kind", old_sweep.get("kind")) != spec.kind:
        diff.append(f"kind ({record.get('kind')!r} -> {spec.kind!r})")
    if old_sweep.get("combine", "grid") != spec.combine:
        diff.append(f"combine ({old_sweep.get('combine', 'grid')!r} -> {spec.combine!r})")
    if str(old_sweep.get("base")) != spec.base:
        diff.append(f"base ({old_sweep.get('base')} -> {spec.base})")
    elif record.get("base_sha256") is None:
        diff.append("base (the earlier record has no hash of its contents to compare)")
    elif record["base_sha256"] != _sha256(spec.base):
        diff.append(f"base (the contents of {spec.base} changed)")
    if list(old_axes) != list(new_axes):
        diff.append(f"axes ({', '.join(old_axes)} -> {', '.join(new_axes)})")
    else:
        diff += [f"axes.{p} (values)" for p in new_axes if old_axes[p] != new_axes[p]]
    if diff:
        raise ConfigError(
            "--resume: this is not the sweep the folder holds; differs in "
            + "; ".join(diff)
            + ". Use --overwrite or another --out",
            source=src,
        )


def run_sweep(
    spec: SweepSpec,
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    overwrite: bool = False,
    progress: bool = True,
    on_record: Callable[[dict], None] | None = None,
    argv: Sequence[str] | None = None,
):
    """Run every point of ``spec`` not already done; returns ``(table, n_failed)``.

    Writes the run record (:func:`write_sweep_record`: what ``xbar sweep plot`` reads), a
    record per point and the tables.

    Parameters
    ----------
    spec
        From :func:`xbar.sweeps.spec.load_sweep`.
    out
        Output folder.
    workers
        Local worker processes (default: the machine's cores); with ``scheduler = "local"``
        the number of Dask workers.
    scheduler
        ``None`` for local processes, ``"local"`` for a Dask ``LocalCluster``, or a Dask
        scheduler address ``tcp://HOST:PORT``.
    resume
        Keep the points already done in ``out`` and run the rest.
    overwrite
        Remove an earlier sweep's records and tables from ``out`` first.  Without ``resume``
        or ``overwrite`` a folder holding an earlier sweep's records is refused.
    argv
        The command's arguments after ``xbar``, for the run record (``None``: not from the
        command line).

    Raises
    ------
    ConfigError
        Before anything is written: the run record or a table would replace the sweep file
        or its base config (:func:`xbar.records.refuse_input_targets`); the folder holds an
        earlier sweep and neither ``resume`` nor ``overwrite`` is given, or both are.
    """
    out = Path(out)
    sweep_in: str | None = spec.source
    own = resume and (out / "run.json").is_file()  # the folder's own run record
    if own and Path(spec.source).resolve() == (out / "config.toml").resolve():
        sweep_in = None  # resuming from that record: it is rewritten as it is
    refuse_input_targets(out, {"sweep file": sweep_in, "base config": spec.base}, files=SWEEP_FILES)
    if workers is not None and not (
        isinstance(workers, int) and not isinstance(workers, bool) and 1 <= workers <= MAX_WORKERS
    ):
        raise ConfigError(
            f"--workers ({workers}) must be an integer in [1, {MAX_WORKERS}]", source=str(out)
        )
    workers = workers or os.cpu_count() or 1
    folder = records_dir(out)
    earlier = folder.is_dir() and any(folder.glob("*.json"))
    if resume and overwrite:
        raise ConfigError("give --resume or --overwrite, not both", source=str(out))
    if earlier and not (resume or overwrite):
        raise ConfigError(
            "holds an earlier sweep's records (points/); use --resume to continue "
            "it or --overwrite to replace it",
            source=str(out),
        )
    if resume and earlier:
        _refuse_changed_sweep(spec, out)
    if overwrite and earlier:  # set aside until the sweep ends (put back if it fails)
        from xbar.setaside import remove_earlier

        written = (folder.name, *SWEEP_FILES, "summary.md")
        names = [p.name for pattern in written for p in out.glob(pattern)]
        remove_earlier(out, names, written)
    folder.mkdir(parents=True, exist_ok=True)
    write_sweep_record(spec, out, argv)
    done = (
        {pid for pid, r in read_records(out).items() if r.get("status") == "done"}
        if resume
        else set()
    )
    todo = [p for p in spec.points if p.point_id not in done]
    workers = max(1, min(workers, len(todo)))  # no idle processes
    commit = git_commit()
    stream = _local(todo, workers) if scheduler is None else _dask(todo, scheduler, workers)
    first = next(stream, None)  # the pool exists (and its first point is submitted) from here
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(spec.points),
            initial=len(spec.points) - len(todo),
            unit="point",
            desc="sweep",
            leave=False,
        )
    if first is not None:
        stream = itertools.chain([first], stream)
    running: set[str] = set()
    n_failed = 0
    last_table = time.monotonic()
    try:
        for ev in stream:
            if "started" in ev:
                running.add(ev["started"])
            else:
                running.discard(ev["point_id"])
                rec = _record(ev, commit)
                _atomic_write(folder / f"{rec['point_id']}.json", json.dumps(rec, default=str))
                n_failed += rec["status"] != "done"
                if on_record is not None:
                    on_record(rec)
                if bar is not None:
                    bar.update(1)
                if time.monotonic() - last_table > 5.0:
                    write_tables(out, spec)
                    last_table = time.monotonic()
            if bar is not None:
                bar.set_postfix_str(f"running {len(running)}, failed {n_failed}")
    finally:
        if bar is not None:
            bar.close()
        table = write_tables(out, spec)
    return table, n_failed

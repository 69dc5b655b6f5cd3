"""``xbar sweep``: run a sweep of xbar jobs; ``xbar sweep plot``: draw and summarise one."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from xbar.commands.argtypes import positive_int
from xbar.errors import ConfigError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``sweep`` to the ``xbar`` parser."""
    p = subparsers.add_parser(
        "sweep",
        help="run a sweep of jobs over config fields and seeds (locally or on Dask)",
        description="xbar sweep SWEEP.toml --out DIR runs every point of the sweep and writes "
        "DIR/points/<id>.json as each finishes, DIR/results.csv, DIR/results.parquet, "
        "DIR/summary.md and a figure; xbar sweep plot DIR draws a metric against an axis "
        "(mean and 95 % CI over seeds). Exit status: 0, or the number of failed points.",
    )
    p.add_argument(
        "target",
        metavar="SWEEP",
        help="a sweep TOML file, or the word 'plot' to draw an existing sweep folder",
    )
    p.add_argument(
        "folder",
        nargs="?",
        type=Path,
        metavar="DIR",
        help="with 'plot': the sweep's output folder (default: none)",
    )
    p.add_argument(
        "--out", type=Path, metavar="DIR", help="output folder (required to run; default: none)"
    )
    p.add_argument(
        "--workers",
        type=positive_int,
        metavar="N",
        help="worker processes, at most 256 and never more than the points left "
        f"(default: the cores, {os.cpu_count()})",
    )
    p.add_argument(
        "--scheduler",
        metavar="SCHEDULER",
        help="run on Dask: 'local' starts a LocalCluster, an address "
        "tcp://HOST:PORT joins a running scheduler (default: local worker "
        "processes, no Dask)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the points already done in DIR and run the others (default: off)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an earlier sweep's records in DIR (without --resume or "
        "--overwrite a used folder is refused)",
    )
    p.add_argument(
        "--x",
        metavar="AXIS",
        help="plot: the axis on the x axis (default: the sweep's first numeric axis "
        "other than seed)",
    )
    p.add_argument(
        "--y",
        metavar="METRIC",
        help="plot: the metric drawn (default: the sweep kind's main metric)",
    )
    p.add_argument(
        "--hue",
        metavar="AXIS",
        help="plot: one line per value of this axis (default: another axis of the "
        "sweep, or the rule when there are several)",
    )
    p.add_argument(
        "--no-progress", action="store_true", help="no progress bar (default: a bar on a terminal)"
    )
    p.set_defaults(func=cmd_sweep, writes_folder=True)  # with --out: held locked


def _check_scheduler(s: str | None) -> None:
    if s is None or s == "local":
        return
    from urllib.parse import urlparse

    u = urlparse(s)
    if u.scheme != "tcp" or not u.hostname or u.port is None:
        raise ConfigError("must be 'local' or tcp://HOST:PORT", source="--scheduler", value=s)


def _report(out: Path, table, spec_axes: list[str], kind: str, x=None, y=None, hue=None):
    from xbar.sweeps import report

    if table.empty or "status" not in table or not (table["status"] == "done").any():
        return None
    dx, dy, dh = report.default_plot_args(table, spec_axes, kind)
    x, y, hue = x or dx, y or dy, hue or dh
    if hue == x:
        hue = None
    name = f"plot_{y}_vs_{x}".replace(",", "+").replace("/", "_")
    png = report.plot(table, out / f"{name}.png", x=x, y=y, hue=hue, source=str(out))
    metrics = [m for m in report.DEFAULT_METRICS[kind] if m in table.columns]
    (out / "summary.md").write_text(
        report.summary_markdown(table, spec_axes, metrics or [y]), encoding="utf-8"
    )
    return png


def cmd_sweep(args: argparse.Namespace) -> int:
    """Handler of ``xbar sweep``."""
    _check_scheduler(args.scheduler)
    if args.target == "plot":
        return _cmd_plot(args)
    if args.folder is not None:
        raise ConfigError(
            f"unexpected argument {str(args.folder)!r}; the output folder goes after --out",
            source="xbar sweep",
        )
    if args.out is None:
        raise ConfigError("--out DIR is required to run a sweep", source="xbar sweep")
    from xbar.sweeps.engine import run_sweep
    from xbar.sweeps.spec import load_sweep

    spec = load_sweep(args.target)  # every point validated before anything is written
    print(
        f"{Path(spec.source).name}: {len(spec.points)} points of kind {spec.kind} "
        f"({spec.combine} over {', '.join(spec.axes)}) -> {args.out}",
        flush=True,
    )
    t0 = time.perf_counter()
    table, n_failed = run_sweep(
        spec,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        overwrite=args.overwrite,
        progress=not args.no_progress and sys.stderr.isatty(),
        argv=getattr(args, "argv", None),
    )
    png = _report(args.out, table, list(spec.axes), spec.kind)
    n_done = int((table.drop_duplicates("point_id")["status"] == "done").sum()) if len(table) else 0
    print(
        f"{n_done} of {len(spec.points)} points done, {n_failed} failed "
        f"({time.perf_counter() - t0:.1f} s); wrote {args.out / 'results.csv'}, "
        f"results.parquet" + (f", summary.md, {png.name}" if png else "")
    )
    if n_failed:
        failed = table[table["status"] == "failed"].drop_duplicates("point_id")
        for _, r in failed.head(5).iterrows():
            print(f"failed {r['point_id']}: {r['error']}", file=sys.stderr)
    return min(n_failed, 100)


def _cmd_plot(args: argparse.Namespace) -> int:
    import pandas as pd

    folder = args.folder
    if folder is None:
        raise ConfigError("xbar sweep plot needs the sweep's folder", source="xbar sweep plot")
    path = folder / "results.parquet"
    if not path.is_file():
        raise ConfigError(
            f"no results.parquet in {folder}: is it a sweep's --out folder?", source=str(folder)
        )
    try:
        table = pd.read_parquet(path)
    except Exception as exc:  # pyarrow raises its own types for a damaged file
        raise ConfigError(f"cannot be read as Parquet ({exc})", source=str(path)) from None
    if args.y in table.columns and not pd.api.types.is_numeric_dtype(table[args.y]):
        raise ConfigError(f"--y ({args.y!r}) is not numeric: it cannot be averaged")
    from xbar.records import read_record

    meta = read_record(folder)
    if meta is None:  # a folder written before sweeps had the common run record
        try:
            meta = json.loads((folder / "sweep.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            meta = {}
    try:
        kind, axes = meta["kind"], list(meta["axes"])
    except (KeyError, TypeError):
        raise ConfigError(f"no readable run.json in {folder}", source=str(folder)) from None
    png = _report(folder, table, axes, kind, x=args.x, y=args.y, hue=args.hue)
    if png is None:
        raise ConfigError("no finished point to draw", source=str(folder))
    print(f"wrote {png} and {folder / 'summary.md'}")
    return 0

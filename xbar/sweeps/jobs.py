"""What one sweep point runs, and the metrics it returns.

* ``run`` -- :func:`xbar.experiments.sequential.run_experiment` on the point's experiment
  config (figures and pulse records off, in a scratch folder); one row per rule, seed and
  synapses with every metric of the last task's row of ``metrics.csv``.
* ``array`` -- every read of the point's array config by exact nodal analysis and ideally;
  one row with the column-current error of the nodal read against the ideal one
  (``max_rel_error``, ``mean_rel_error``), the mean column current and the solve time.
* ``device`` -- ``xbar device simulate`` as a config (``[device] card, protocol, cells,
  points, seed``); one row with the cells' conductance at the end (mean, spread) and the
  mean response of each stimulus phase.

:func:`execute` runs any of them and never raises: a failure is a row with ``status =
"failed"`` and the error's first line, so a sweep goes on.
"""

from __future__ import annotations

import math
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from xbar import schema
from xbar.errors import ConfigError
from xbar.schema import spec

#: Columns of a ``run`` point's metrics that name the row rather than measure it.
RUN_KEYS = ("rule", "seed", "synapses")


@dataclass(frozen=True)
class DeviceTable:
    """A device job of a sweep (``kind = "device"``): a cell population through a protocol."""

    card: str = field(
        metadata=spec(
            "Device card: a shipped card's name or a .toml path (relative to the "
            "base file's folder)."
        )
    )
    protocol: str = field(
        metadata=spec('Protocol, as for xbar device simulate (e.g. "h2:60s,air:60s").')
    )
    cells: int = field(default=16, metadata=spec("Cells simulated.", lo=1, hi=1_000_000))
    points: int = field(default=60, metadata=spec("Points per phase.", lo=2, hi=100_000))
    seed: int = field(
        default=0, metadata=spec("Seed of the cells' spread and noise.", lo=0, hi=2**63 - 1)
    )


@dataclass(frozen=True)
class DeviceJobFile:
    """A device job's base file: one ``[device]`` table."""

    device: DeviceTable = field(metadata=spec("The device job."))


def device_job_from_dict(doc: dict, *, source: str, base_dir: Path) -> dict[str, Any]:
    """Validate a ``device`` job config; returns ``card, protocol, cells, points, seed`` and
    the parsed ``phases``."""
    from xbar.devices.cards import load_card
    from xbar.devices.cells import CellArray
    from xbar.devices.protocol import parse_protocol

    dev = schema.build(DeviceJobFile, doc, source=source, error=ConfigError, what="table").device
    local = Path(base_dir) / dev.card
    card = load_card(str(local) if local.suffix == ".toml" and local.is_file() else dev.card)
    cells = CellArray.create(card, (1,), rng=0)
    return {
        "card": card,
        "protocol": dev.protocol,
        "cells": dev.cells,
        "points": dev.points,
        "seed": dev.seed,
        "phases": parse_protocol(dev.protocol, conditions=cells.conditions),
    }


def _run_rows(doc: dict, base_dir: Path) -> list[dict]:
    import dataclasses

    from xbar.experiments.config import config_from_dict
    from xbar.experiments.sequential import run_experiment

    cfg = config_from_dict(doc, source=str(base_dir / "base.toml"), base_dir=base_dir)
    cfg = dataclasses.replace(cfg, figures=False)
    if cfg.synapses is not None and cfg.synapses.record_pulses:
        cfg = dataclasses.replace(
            cfg, synapses=dataclasses.replace(cfg.synapses, record_pulses=False)
        )
    with tempfile.TemporaryDirectory(prefix="xbar-sweep-") as tmp:
        rows = run_experiment(cfg, tmp, progress=False)
    last = len(cfg.tasks) - 1
    out = []
    for r in rows:
        if r["task"] != last:
            continue
        row = {k: r[k] for k in RUN_KEYS if k in r}
        for k, v in r.items():
            if k in RUN_KEYS or k in ("task", "classes_seen"):
                continue
            row[k] = _number(v)
        out.append(row)
    return out


def _number(v):
    if v == "" or v is None:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


def _array_rows(doc: dict, base_dir: Path) -> list[dict]:
    from xbar.array.config import array_config_from_dict
    from xbar.array.reads import ideal_element_read
    from xbar.array.tiledread import tiled_read

    cfg = array_config_from_dict(doc, path=base_dir / "base.toml")
    t0 = time.perf_counter()
    actual = tiled_read(cfg, cfg.v_V)  # each tile its own array; one tile: the whole
    solve_s = time.perf_counter() - t0
    ideal = ideal_element_read(cfg.params, cfg.g_S, cfg.v_V, cfg.iv)
    scale = np.abs(ideal)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(scale > 0, np.abs(actual - ideal) / scale, 0.0)
    return [
        {
            "rows": cfg.params.rows,
            "cols": cfg.params.cols,
            "max_rel_error": float(rel.max()),
            "mean_rel_error": float(rel.mean()),
            "mean_current_A": float(np.mean(actual)),
            "ideal_mean_current_A": float(np.mean(ideal)),
            "solve_s": solve_s,
        }
    ]


def _device_rows(doc: dict, base_dir: Path) -> list[dict]:
    from xbar.devices.cells import CellArray
    from xbar.devices.simulate import simulate_protocol

    job = device_job_from_dict(doc, source=str(base_dir / "base.toml"), base_dir=base_dir)
    cells = CellArray.create(job["card"], (job["cells"],), rng=job["seed"])
    trace, cycles = simulate_protocol(cells, job["phases"], points_per_phase=job["points"])
    g_end = cells.conductance().ravel()
    row = {
        "g_end_mean_S": float(g_end.mean()),
        "g_end_std_S": float(g_end.std()),
        "response_end_mean": float(trace.groupby("cell")["response"].last().mean()),
    }
    if len(cycles):
        for ph, grp in cycles.groupby("phase"):
            row[f"delta_phase{int(ph)}"] = float(grp["delta"].mean())
    return [row]


JOBS = {"run": _run_rows, "array": _array_rows, "device": _device_rows}


def execute(point) -> dict:
    """Run one point; returns ``{"point_id", "rows", "status", "error", "wall_s"}``.

    Never raises for a failing job: ``status`` is ``"failed"`` and ``error`` the
    exception's type and first line.
    """
    import warnings

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            rows = JOBS[point.kind](point.doc, Path(point.base_dir))
        status, error = "done", ""
    except Exception as exc:  # noqa: BLE001 - a point's failure is a result
        rows, status = [], "failed"
        first = (str(exc).splitlines() or [""])[0]
        error = f"{type(exc).__name__}: {first}"[:500]
        if not isinstance(exc, ValueError):
            tb = traceback.extract_tb(exc.__traceback__)
            if tb:
                error += f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})"
    return {
        "point_id": point.point_id,
        "rows": rows,
        "status": status,
        "error": error,
        "wall_s": time.perf_counter() - t0,
    }

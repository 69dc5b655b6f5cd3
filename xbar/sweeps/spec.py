"""Sweep files: a base config, its job kind, and axes over its fields.

::

    [sweep]
    base = "sequential_digits.toml"   # relative to the sweep file
    kind = "run"                      # run | array | device
    combine = "grid"                  # grid | zip | random (then samples = N, seed = S)
    [axes]
    seed = [0, 1, 2]
    "network.n_exc" = [9, 18]
    "asp.tau_leak_s" = { start = 1e2, stop = 1e5, num = 4, log = true }

An axis is a dotted path into the base config (``seed`` runs the base with that one
seed), or several paths joined by commas that all take each value
(``"array.rows,array.cols" = [64, 128]`` for square arrays), and its values: a list,
``{start, stop, num[, log]}`` (``num`` values, linear or log-spaced, ends included) or
``{start, stop, step}`` (``stop`` included when on the grid).  Every point's config is
built and validated by its job kind's own loader before anything runs, so a bad path or
value is a :class:`ConfigError` naming the axis.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from xbar import schema
from xbar.errors import ConfigError, InputError
from xbar.schema import spec
from xbar.tomlread import read_toml

KINDS = ("run", "array", "device")
COMBINES = ("grid", "zip", "random")
MAX_POINTS = 100_000


@dataclass(frozen=True)
class Point:
    """One job of a sweep: its kind, its full config document and the axis values that made it.

    Attributes
    ----------
    point_id
        Hash of the kind and the resolved document (16 hex digits): the same config, the
        same id, in any sweep.
    kind
        ``run``, ``array`` or ``device``.
    doc
        The job's config, as a TOML document (a dict).
    base_dir
        The folder the base config's relative paths are read from.
    values
        ``{axis path: value}``.
    """

    point_id: str
    kind: str
    doc: dict = field(repr=False)
    base_dir: str
    values: dict


@dataclass(frozen=True)
class SweepTable:
    """What a sweep varies: its base config, the kind of job and how axes combine."""

    base: str = field(
        metadata=spec(
            "The base config every point starts from (relative to the sweep file's "
            "folder): an experiment config (kind run), an array config (array) or a "
            "device card (device)."
        ),
    )
    kind: str = field(
        default="run",
        metadata=spec(
            "The job of each point: an xbar run, an array solve, or a device simulation.",
            choices=KINDS,
        ),
    )
    combine: str = field(
        default="grid",
        metadata=spec(
            'How the axes combine: every combination ("grid"), element by element '
            '("zip", equal lengths), or "samples" random draws ("random").',
            choices=COMBINES,
        ),
    )
    samples: int | None = field(
        default=None,
        metadata=spec('With combine = "random": the number of points.', lo=1, hi=MAX_POINTS),
    )
    seed: int = field(
        default=0, metadata=spec('With combine = "random": the seed of the draws.', lo=0)
    )

    def check(self) -> list[tuple[str, str]]:
        """``samples`` is given exactly when ``combine = "random"``; ``base`` is not empty."""
        if not self.base:
            return [("base", "must name the base config file")]
        if self.combine == "random" and self.samples is None:
            return [
                ("samples", f"combine = 'random' needs samples, an integer in [1, {MAX_POINTS}]")
            ]
        if self.combine != "random" and self.samples is not None:
            return [("samples", "is only for combine = 'random'")]
        return []


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep file (:func:`load_sweep` builds it).

    Attributes
    ----------
    source
        The sweep file.
    kind
        What a point runs: ``"run"``, ``"array"`` or ``"device"``.
    base
        The base config every point changes, an absolute path.
    combine
        How the axes combine: ``"grid"``, ``"zip"`` or ``"random"``.
    axes
        Dotted config path -> its values.
    points
        The expanded points, in order.
    """

    source: str
    kind: str
    base: str
    combine: str
    axes: dict[str, list]
    points: tuple[Point, ...]


def _axis_values(path: str, axis: Any, source: str) -> list:
    where = f"axes.{path}"
    if isinstance(axis, list):
        if not axis:
            raise ConfigError("must list at least one value", source=source, field=where)
        return list(axis)
    if isinstance(axis, dict):
        keys = set(axis)
        num_like = {"start", "stop", "num", "log"}
        step_like = {"start", "stop", "step"}
        for k in ("start", "stop"):
            if k not in axis:
                raise ConfigError(f"a range needs {k}", source=source, field=where)
            v = axis[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(
                    f"{k} must be a finite number (got {v!r})", source=source, field=where
                )
        start, stop = axis["start"], axis["stop"]
        if "num" in axis and keys <= num_like:
            num = axis["num"]
            if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= MAX_POINTS:
                raise ConfigError(
                    f"num must be an integer in [1, {MAX_POINTS}] (got {num!r})",
                    source=source,
                    field=where,
                )
            log = axis.get("log", False)
            if not isinstance(log, bool):
                raise ConfigError(
                    f"log must be true or false (got {log!r})", source=source, field=where
                )
            if log:
                if start <= 0 or stop <= 0:
                    raise ConfigError(
                        "a log range needs start > 0 and stop > 0", source=source, field=where
                    )
                vals = np.geomspace(start, stop, num)
            else:
                vals = np.linspace(start, stop, num)
        elif "step" in axis and keys <= step_like:
            step = axis["step"]
            if (
                isinstance(step, bool)
                or not isinstance(step, (int, float))
                or step == 0
                or not math.isfinite(step)
                or (stop - start) / step < 0
            ):
                raise ConfigError(
                    f"step must be a finite number that goes from start to stop (got {step!r})",
                    source=source,
                    field=where,
                )
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            if n > MAX_POINTS:
                raise ConfigError(
                    f"gives {n} values; at most {MAX_POINTS}", source=source, field=where
                )
            vals = start + step * np.arange(n)
        else:
            raise ConfigError(
                "a range is {start, stop, num[, log]} or {start, stop, step} "
                f"(got keys {', '.join(sorted(keys))})",
                source=source,
                field=where,
            )
        ints = all(isinstance(axis.get(k, 0), int) for k in ("start", "stop", "step"))
        if ints and "num" not in axis:
            return [int(round(v)) for v in vals]
        return [float(v) for v in vals]
    raise ConfigError(
        f"must be a list of values or a range table (got {axis!r})", source=source, field=where
    )


def _set_path(doc: dict, path: str, value: Any, kind: str) -> None:
    if "," in path:  # a linked axis: every path gets the value
        for part in path.split(","):
            _set_path(doc, part.strip(), value, kind)
        return
    if path == "seed":
        if kind == "run":
            doc.setdefault("experiment", {})["seeds"] = [value]
        elif kind == "array":
            doc.setdefault("cells", {})["seed"] = value
        else:
            doc.setdefault("device", {})["seed"] = value
        return
    parts = path.split(".")
    node = doc
    for p in parts[:-1]:
        nxt = node.setdefault(p, {})
        if not isinstance(nxt, dict):
            raise ConfigError(
                f"{p!r} is a value, not a table, in the base config", field=f"axes.{path}"
            )
        node = nxt
    node[parts[-1]] = value


def point_id(kind: str, doc: dict) -> str:
    """16 hex digits of the SHA-256 of the kind and the canonical JSON of ``doc``."""
    text = json.dumps({"kind": kind, "doc": doc}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _combine(axes: dict[str, list], how: str, samples: int | None, seed: int, source: str):
    names = list(axes)
    if how == "grid":
        return [
            dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(axes[n] for n in names))
        ]
    if how == "zip":
        lengths = {n: len(v) for n, v in axes.items()}
        if len(set(lengths.values())) > 1:
            raise ConfigError(
                "zipped axes must have equal lengths (got "
                + ", ".join(f"{n}: {k}" for n, k in lengths.items())
                + ")",
                source=source,
                field="axes",
            )
        return [
            dict(zip(names, combo, strict=True))
            for combo in zip(*(axes[n] for n in names), strict=True)
        ]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(samples):
        out.append({n: axes[n][int(rng.integers(len(axes[n])))] for n in names})
    return out


def _validator(kind: str):
    if kind == "run":
        from xbar.experiments.config import config_from_dict

        def check(doc, base_dir, source):
            config_from_dict(copy.deepcopy(doc), source=source, base_dir=base_dir)
    elif kind == "array":
        from xbar.array.config import array_config_from_dict

        def check(doc, base_dir, source):
            array_config_from_dict(copy.deepcopy(doc), path=base_dir / Path(source).name)
    else:
        from xbar.sweeps.jobs import device_job_from_dict

        def check(doc, base_dir, source):
            device_job_from_dict(doc, source=source, base_dir=base_dir)

    return check


def load_sweep(path: str | Path) -> SweepSpec:
    """Read a sweep file, expand its points and validate every point's config.

    Parameters
    ----------
    path
        The sweep TOML file.

    Returns
    -------
    SweepSpec
        The sweep, its points expanded.

    Raises
    ------
    ConfigError
        Naming the sweep field or axis (and the base config's field) that is wrong.
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ConfigError(f"sweep file not found: {path}", source=source)
    doc = read_toml(path)
    schema.check_keys(doc, ("sweep", "axes"), source=source, error=ConfigError, what="table")
    if "sweep" not in doc:
        raise ConfigError("is required: a table [sweep]", source=source, field="sweep")
    sw = schema.build(SweepTable, doc["sweep"], source=source, prefix="sweep", error=ConfigError)
    kind, combine, samples, rseed, base = sw.kind, sw.combine, sw.samples, sw.seed, sw.base
    base_path = (path.resolve().parent / base).resolve()
    if not base_path.is_file():
        raise ConfigError(f"base config not found: {base_path}", source=source, field="sweep.base")
    base_doc = read_toml(base_path)
    axes_doc = doc.get("axes", {})
    if not isinstance(axes_doc, dict) or not axes_doc:
        raise ConfigError("needs at least one axis", source=source, field="axes")
    axes = {p: _axis_values(p, v, source) for p, v in axes_doc.items()}
    for p, vals in axes.items():
        if p == "seed":
            for v in vals:
                if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                    raise ConfigError(
                        f"seeds must be integers >= 0 (got {v!r})", source=source, field="axes.seed"
                    )
    _refuse_shared_paths(axes, kind, source)
    n_points = _point_count(axes, combine, samples)
    if n_points > MAX_POINTS:  # counted from the axes' lengths, before any point is built
        raise ConfigError(
            f"gives {n_points} points; at most {MAX_POINTS}", source=source, field="axes"
        )
    combos = _combine(axes, combine, samples, rseed, source)
    check = _validator(kind)
    base_dir = base_path.parent
    points = []
    seen: set[str] = set()
    for values in combos:
        pdoc = copy.deepcopy(base_doc)
        for p, v in values.items():
            try:
                _set_path(pdoc, p, v, kind)
            except ConfigError as exc:
                raise ConfigError(exc.message, source=source, field=f"axes.{p}") from None
        try:
            check(pdoc, base_dir, str(base_path))
        except InputError as exc:
            bad = _axis_of(exc, values)
            raise ConfigError(
                f"{bad} = {values.get(bad, '?')!r} gives an invalid {kind} config: {exc}",
                source=source,
                field=f"axes.{bad}",
            ) from None
        pid = point_id(kind, pdoc)
        if pid in seen:
            continue
        seen.add(pid)
        points.append(Point(pid, kind, pdoc, str(base_dir), dict(values)))
    return SweepSpec(source, kind, str(base_path), combine, axes, tuple(points))


#: The config path the ``seed`` axis sets, by sweep kind.
SEED_PATHS = {"run": "experiment.seeds", "array": "cells.seed", "device": "device.seed"}


def _point_count(axes: dict[str, list], combine: str, samples: int | None) -> int:
    """The points the axes give (``grid``: the product of their lengths, ``zip``: their
    length, ``random``: ``samples``), without building them."""
    if combine == "grid":
        return math.prod(len(v) for v in axes.values())
    if combine == "zip":
        return max(len(v) for v in axes.values())
    return int(samples or 0)


def _refuse_shared_paths(axes: dict[str, list], kind: str, source: str) -> None:
    """Refuse two axes that set one config path (or a path and a table holding it): their
    values would overwrite each other, mislabelling points or collapsing them into one; and
    an axis that lists one value twice (two points that are one)."""
    owner: dict[str, str] = {}
    for axis, values in axes.items():
        for part in axis.split(","):
            path = SEED_PATHS.get(kind, "seed") if part.strip() == "seed" else part.strip()
            for other, by in owner.items():
                if path == other or path.startswith(other + ".") or other.startswith(path + "."):
                    raise ConfigError(
                        f"axes {by!r} and {axis!r} both set {min(path, other, key=len)}: one "
                        "path, one axis (link paths that move together as 'a,b')",
                        source=source,
                        field=f"axes.{axis}",
                    )
            owner[path] = axis
        seen: set[str] = set()
        for v in values:
            key = json.dumps(v, sort_keys=True, default=str)
            if key in seen:
                raise ConfigError(
                    f"lists {v!r} twice (two points would be one)",
                    source=source,
                    field=f"axes.{axis}",
                )
            seen.add(key)


def _axis_of(exc: InputError, values: dict) -> str:
    """The axis the loader's complaint is about (its field), else the first axis."""
    fld = getattr(exc, "field", None) or ""
    seed_fields = ("experiment.seeds", "cells.seed", "device.seed")
    for p in values:
        paths = [q.strip() for q in p.split(",")]
        if any(fld == q or fld.startswith(q + ".") for q in paths) or (
            p == "seed" and fld in seed_fields
        ):
            return p
    for p in values:  # a loader that names the field without its table
        if fld and p.split(".")[-1] == fld.split(".")[-1]:
            return p
    return next(iter(values))

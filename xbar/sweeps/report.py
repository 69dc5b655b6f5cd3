"""Sweep figures and summaries: a metric against an axis, mean and 95 % CI over seeds."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from xbar.errors import ConfigError

#: Metrics drawn by default, in order of preference, per job kind.
DEFAULT_METRICS = {
    "run": ("acc_seen", "acc_seen_cl"),
    "array": ("max_rel_error", "mean_rel_error"),
    "device": ("g_end_mean_S", "response_end_mean"),
}


def mean_ci(values: np.ndarray) -> tuple[float, float, int]:
    """Mean, half-width of its 95 % Student-t interval and count of the finite ``values``
    (a paired comparison: the values are the per-seed differences).

    Parameters
    ----------
    values
        Numbers; NaN and infinities are left out.

    Returns
    -------
    mean, half_width, n
        NaN half-width for one value; NaN mean and 0 for none.
    """
    from scipy import stats

    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    n = v.size
    if n == 0:
        return float("nan"), float("nan"), 0
    if n == 1:
        return float(v[0]), float("nan"), 1
    half = float(stats.t.ppf(0.975, n - 1) * v.std(ddof=1) / np.sqrt(n))
    return float(v.mean()), half, n


def groups(table, keys: list[str], metric: str):
    """``[(key values, mean, half-width, n)]`` of ``metric`` over the rows of each group."""
    out = []
    done = table[table["status"] == "done"] if "status" in table else table
    if not keys:
        return [((), *mean_ci(done[metric].to_numpy()))]
    for k, df in done.groupby(keys, sort=True, dropna=False):
        k = k if isinstance(k, tuple) else (k,)
        out.append((k, *mean_ci(df[metric].to_numpy())))
    return out


def _check_column(table, name: str, what: str, source: str) -> None:
    if name not in table.columns:
        cols = [
            c
            for c in table.columns
            if c not in ("point_id", "status", "error", "xbar_version", "git_commit")
        ]
        raise ConfigError(
            f"no {what} {name!r} in the results; columns: {', '.join(cols)}",
            source=source,
            value=name,
        )


def plot(
    table, out_png: Path, *, x: str, y: str, hue: str | None = None, source: str = "results"
) -> Path:
    """Draw ``y`` against ``x`` (mean and 95 % CI over the other rows, seeds above all), one
    line per ``hue`` value; returns the PNG's path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _check_column(table, x, "axis", source)
    _check_column(table, y, "metric", source)
    if hue is not None:
        _check_column(table, hue, "axis", source)
    from pandas.api.types import is_numeric_dtype

    fig, ax = plt.subplots(figsize=(6, 4))
    numeric_x = is_numeric_dtype(table[x])
    cats = sorted(table[x].dropna().unique(), key=str)
    if hue is None:
        hues = [None]
    elif is_numeric_dtype(table[hue]):
        hues = sorted(table[hue].dropna().unique())
    else:
        hues = sorted(table[hue].dropna().unique(), key=str)
    split_rules = (
        "rule" in table.columns and hue != "rule" and x != "rule" and table["rule"].nunique() > 1
    )
    rules = sorted(table["rule"].dropna().unique()) if split_rules else [None]
    styles = ["-", "--", ":", "-."]
    for h, r in itertools.product(hues, rules):
        sub = table if h is None else table[table[hue] == h]
        if r is not None:
            sub = sub[sub["rule"] == r]
        g = groups(sub, [x], y)
        if not g:
            continue
        keys = [k[0] for k, *_ in g]
        xs = (
            np.array(keys, dtype=float)
            if numeric_x
            else np.array([cats.index(k) for k in keys], dtype=float)
        )
        m = np.array([r[1] for r in g])
        half = np.array([r[2] for r in g])
        order = np.argsort(xs)
        parts = ([] if h is None else [f"{hue} = {h}"]) + ([] if r is None else [str(r)])
        label = ", ".join(parts) or None
        color = f"C{hues.index(h) % 10}"
        ax.errorbar(
            xs[order],
            m[order],
            yerr=np.nan_to_num(half[order]),
            marker="o",
            capsize=3,
            label=label,
            color=color,
            linestyle=styles[rules.index(r) % len(styles)],
        )
    if numeric_x:
        vals = table[x].dropna().to_numpy(dtype=float)
        if vals.size and vals.min() > 0 and vals.max() / vals.min() >= 100:
            ax.set_xscale("log")
    else:
        ax.set_xticks(range(len(cats)), [str(c) for c in cats])
    ax.set(xlabel=x, ylabel=y)
    ax.set_title(f"{y} against {x}\n(mean and 95 % CI over seeds)", fontsize=10)
    if hue is not None or split_rules:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)
    return out_png


def summary_markdown(table, axes: list[str], metrics: list[str]) -> str:
    """The table of means and 95 % CIs of ``metrics`` over seeds for every combination of the
    other axes (and ``rule``/``synapses`` for run sweeps)."""
    keys = [a for a in axes if a != "seed" and a in table.columns]
    keys += [k for k in ("rule", "synapses") if k in table.columns and k not in keys]
    metrics = [m for m in metrics if m in table.columns]
    head = "| " + " | ".join(keys + [f"{m} (mean ± 95 % CI, n)" for m in metrics]) + " |"
    lines = [head, "|" + "---|" * (len(keys) + len(metrics))]
    per = {m: {k: (mean, half, n) for k, mean, half, n in groups(table, keys, m)} for m in metrics}

    def order(t):
        return tuple(
            (0, float(v), "") if isinstance(v, (int, float, np.number)) else (1, 0.0, str(v))
            for v in t
        )

    for k in sorted(next(iter(per.values()), {}), key=order):
        cells = [str(v) for v in k]
        for m in metrics:
            mean, half, n = per[m].get(k, (float("nan"), float("nan"), 0))
            cells.append(
                f"{mean:.4g} ± {half:.2g} ({n})" if np.isfinite(half) else f"{mean:.4g} ({n})"
            )
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def default_plot_args(table, axes: list[str], kind: str) -> tuple[str, str, str | None]:
    """The axis, metric and hue a sweep is drawn with when none is given."""
    x_axes = [a for a in axes if a != "seed"] or ["seed"]
    from pandas.api.types import is_numeric_dtype

    numeric = [a for a in x_axes if a in table.columns and is_numeric_dtype(table[a])]
    x = (numeric or x_axes)[0]
    y = next((m for m in DEFAULT_METRICS[kind] if m in table.columns), None)
    if y is None:
        y = next(
            c
            for c in table.columns
            if is_numeric_dtype(table[c]) and c not in axes and c != "wall_s"
        )
    others = [a for a in x_axes if a != x]
    hue = (
        others[0]
        if others
        else ("rule" if "rule" in table.columns and table["rule"].nunique() > 1 else None)
    )
    return x, y, hue

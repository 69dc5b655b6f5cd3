"""Figures of device behaviour (matplotlib imported only when a figure is drawn)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from xbar.devices.protocol import Phase

MAX_CELLS_DRAWN = 50
#: A drawn series longer than this is drawn as its min/max envelope over half as many bins
#: (a line of millions of samples looks the same at the figure's resolution and takes
#: seconds to draw).
MAX_POINTS_DRAWN = 20_000
#: More stimulus phases than this are shaded as merged spans: two spans closer than
#: ``1 / MAX_SPANS_DRAWN`` of the time axis (below the figure's pixel) are drawn as one.
MAX_SPANS_DRAWN = 2_000


def envelope(x: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS_DRAWN):
    """``(x, y)`` reduced to each bin's smallest and largest ``y`` in their order along ``x``
    (``max_points / 2`` bins of consecutive samples); unchanged when no longer than
    ``max_points``.  The first and last samples are kept."""
    x, y = np.asarray(x), np.asarray(y)
    n = y.size
    if n <= max_points:
        return x, y
    bins = max_points // 2
    edges = np.linspace(0, n, bins + 1).astype(np.int64)
    lo = np.minimum.reduceat(y, edges[:-1])
    hi = np.maximum.reduceat(y, edges[:-1])
    # the sample index of each bin's min and max: the first match after the bin's start
    which = np.repeat(np.arange(bins), np.diff(edges))
    i_lo = np.flatnonzero(y == lo[which])
    i_hi = np.flatnonzero(y == hi[which])
    keep = np.zeros(n, dtype=bool)
    keep[i_lo[np.unique(which[i_lo], return_index=True)[1]]] = True
    keep[i_hi[np.unique(which[i_hi], return_index=True)[1]]] = True
    keep[[0, n - 1]] = True
    return x[keep], y[keep]


def merged_spans(spans: list[tuple[float, float]], t_end: float, max_spans: int = MAX_SPANS_DRAWN):
    """``(start, width)`` spans in time order, those closer than ``t_end / max_spans`` joined
    (unchanged when there are at most ``max_spans``)."""
    if len(spans) <= max_spans:
        return spans
    gap = t_end / max_spans
    out = [list(spans[0])]
    for start, width in spans[1:]:
        last = out[-1]
        if start - (last[0] + last[1]) < gap:
            last[1] = start + width - last[0]
        else:
            out.append([start, width])
    return [tuple(s) for s in out]


def _time_axis(t_end_s: float) -> tuple[float, str]:
    for scale, unit in ((3600.0, "h"), (60.0, "min"), (1.0, "s"), (1e-3, "ms")):
        if t_end_s >= 3 * scale:
            return scale, unit
    return 1e-6, "us"


def plot_trace(
    trace: pd.DataFrame, phases: list[Phase], stimulus: str | None, path: Path, *, title: str
) -> None:
    """Conductance against time with the stimulus phases shaded (cf. the paper's Fig. 2b, S2);
    ``trace`` has the columns ``time_s, conductance_S`` and, for several cells, ``cell``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_end = float(sum(p.duration_s for p in phases))
    scale, unit = _time_axis(t_end)
    fig, ax = plt.subplots(figsize=(9, 3.6), constrained_layout=True)
    starts = np.concatenate([[0.0], np.cumsum([p.duration_s for p in phases])[:-1]])
    spans = [
        (a / scale, p.duration_s / scale)
        for a, p in zip(starts, phases, strict=True)
        if p.condition == stimulus
    ]
    spans = merged_spans(spans, t_end / scale)
    if spans:  # one collection however many phases (was one patch a phase)
        ax.broken_barh(
            spans, (0, 1), transform=ax.get_xaxis_transform(), color="tab:orange", alpha=0.18, lw=0
        )
    t_all = trace["time_s"].to_numpy()
    g_all = trace["conductance_S"].to_numpy()
    cell = trace["cell"].to_numpy() if "cell" in trace else np.zeros(t_all.size, np.int64)
    cells = pd.unique(cell)
    many = len(cells) > 1
    for c in cells[:MAX_CELLS_DRAWN]:
        mine = cell == c if many else slice(None)
        t_drawn, g_drawn = envelope(t_all[mine], g_all[mine])
        ax.plot(
            t_drawn / scale,
            g_drawn * 1e6,
            lw=0.8 if many else 1.4,
            alpha=0.5 if many else 1.0,
            color="tab:blue",
        )
    if many:
        mean = trace.groupby("time_s")["conductance_S"].mean()
        t_drawn, g_drawn = envelope(mean.index.to_numpy(), mean.to_numpy())
        ax.plot(t_drawn / scale, g_drawn * 1e6, color="k", lw=1.4, label="mean")
        ax.legend(loc="best")
    ax.set_xlabel(f"time ({unit})")
    ax.set_ylabel("conductance (uS)")
    shade = f"; shaded: {stimulus}" if stimulus else ""
    ax.set_title(f"{title}{shade}")
    ax.set_xlim(0, t_end / scale)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_pulses(table: pd.DataFrame, path: Path, *, title: str) -> None:
    """Conductance against pulse number (LTP then LTD)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6), constrained_layout=True)
    cells = table["cell"].unique()
    many = len(cells) > 1
    for c in cells[:MAX_CELLS_DRAWN]:
        d = table[table["cell"] == c]
        ax.plot(
            d["pulse"],
            d["conductance_S"] * 1e6,
            lw=0.8,
            alpha=0.5 if many else 1.0,
            color="tab:blue",
            marker=None if many else ".",
            ms=3,
        )
    first_dep = table.loc[table["polarity"] < 0, "pulse"]
    if len(first_dep):
        ax.axvline(first_dep.min() - 0.5, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("pulse number")
    ax.set_ylabel("conductance (uS)")
    ax.set_title(f"{title}: potentiation then depression")
    ax.set_xlim(0, max(1, int(np.max(table["pulse"]))))
    fig.savefig(path, dpi=120)
    plt.close(fig)

"""Weight-map figures like the paper's Fig. 3: one tile per excitatory neuron."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def weight_grid(w: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Tile the columns of ``w`` (``(n_inputs, n_exc)``) into one image, 1-px gaps (NaN)."""
    h, wd = shape
    n = w.shape[1]
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    grid = np.full((rows * (h + 1) - 1, cols * (wd + 1) - 1), np.nan)
    for j in range(n):
        r, c = divmod(j, cols)
        grid[r * (h + 1) : r * (h + 1) + h, c * (wd + 1) : c * (wd + 1) + wd] = w[:, j].reshape(
            h, wd
        )
    return grid


def save_weight_map(
    w: np.ndarray,
    shape: tuple[int, int],
    path: str | Path,
    *,
    title: str = "",
    labels: np.ndarray | None = None,
) -> None:
    """Write the weight map of ``w`` to ``path`` (PNG), each tile scaled to its own maximum.

    ``labels``, if given, are the neurons' assigned classes, printed on the tiles.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.asarray(w, dtype=np.float64)
    peak = w.max(axis=0, keepdims=True)
    wn = w / np.where(peak > 0, peak, 1.0)
    grid = weight_grid(wn, shape)
    n = w.shape[1]
    cols = math.ceil(math.sqrt(n))
    size = min(12.0, 1.0 + 0.9 * cols)
    fig, ax = plt.subplots(figsize=(size, size * grid.shape[0] / grid.shape[1] + 0.4))
    ax.imshow(grid, cmap="hot_r", vmin=0, vmax=1, interpolation="nearest")
    if labels is not None and cols <= 15:
        h, wd = shape
        for j in range(n):
            r, c = divmod(j, cols)
            ax.text(
                c * (wd + 1) + 0.5,
                r * (h + 1) + 0.5,
                str(int(labels[j])) if labels[j] >= 0 else "-",
                color="tab:blue",
                fontsize=8,
                va="top",
                ha="left",
            )
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def save_conductance_histogram(
    g_S: np.ndarray, path: str | Path, *, window_S: tuple[float, float], title: str = ""
) -> None:
    """Histogram of a crossbar's cell conductances (µS) with the mapping window marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = np.asarray(g_S, dtype=np.float64).ravel() * 1e6
    lo, hi = window_S[0] * 1e6, window_S[1] * 1e6
    fig, ax = plt.subplots(figsize=(5.0, 3.2))
    ax.hist(g, bins=60, range=(min(lo, g.min()), max(hi, g.max())), color="tab:blue")
    for x in (lo, hi):
        ax.axvline(x, color="0.4", lw=0.8, ls="--")
    ax.set_xlabel("conductance (µS)")
    ax.set_ylabel("cells")
    ax.set_yscale("log")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def save_pulse_map(
    counts: np.ndarray, shape: tuple[int, int], path: str | Path, *, title: str = ""
) -> None:
    """Pulses taken by each weight cell, ``(n_inputs, n_exc)``, tiled like a weight map
    (log colour scale, one scale for all tiles)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.colors as mcolors
    import matplotlib.pyplot as plt

    counts = np.asarray(counts, dtype=np.float64)
    grid = weight_grid(counts + 1.0, shape)
    n = counts.shape[1]
    cols = math.ceil(math.sqrt(n))
    size = min(12.0, 1.5 + 0.9 * cols)
    fig, ax = plt.subplots(figsize=(size, size * grid.shape[0] / grid.shape[1] + 0.4))
    im = ax.imshow(
        grid,
        cmap="viridis",
        interpolation="nearest",
        norm=mcolors.LogNorm(vmin=1.0, vmax=max(2.0, float(np.nanmax(grid)))),
    )
    fig.colorbar(im, ax=ax, shrink=0.8, label="pulses + 1")
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)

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


#: How :func:`weight_map_figure` states its colour scale (in the colour bar's label).
TILE_SCALE_LABEL = "weight / the tile's own maximum"


def weight_map_figure(
    w: np.ndarray,
    shape: tuple[int, int],
    *,
    title: str = "",
    labels: np.ndarray | None = None,
):
    """The weight map of ``w`` as a matplotlib figure, each tile scaled to its own maximum.

    Parameters
    ----------
    w
        Weights, shape ``(n_inputs, n_exc)``; column ``j`` is neuron ``j``'s tile.
    shape
        ``(height, width)`` of one tile (``height * width == n_inputs``).
    title
        First title line; a second line states the scale and the largest weight.
    labels
        The neurons' assigned classes (``-1``: none), printed on the tiles (up to 15
        tiles a row).

    Returns
    -------
    matplotlib.figure.Figure
        The map and a colour bar labelled :data:`TILE_SCALE_LABEL`.

    Raises
    ------
    ValueError
        If ``w`` is not 2-D with ``height * width`` rows.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = np.asarray(w, dtype=np.float64)
    h, wd = shape
    if w.ndim != 2 or w.shape[0] != h * wd:
        raise ValueError(
            f"w must be (n_inputs, n_exc) with n_inputs = {h} x {wd}; got shape {w.shape}"
        )
    peak = w.max(axis=0, keepdims=True)
    wn = w / np.where(peak > 0, peak, 1.0)
    grid = weight_grid(wn, shape)
    n = w.shape[1]
    cols = math.ceil(math.sqrt(n))
    # wide enough for the two title lines beside the colour bar, however few the tiles
    size = min(12.0, max(6.4, 2.0 + 0.9 * cols))
    fig, ax = plt.subplots(figsize=(size, (size - 1.4) * grid.shape[0] / grid.shape[1] + 1.0))
    im = ax.imshow(grid, cmap="hot_r", vmin=0, vmax=1, interpolation="nearest")
    if labels is not None and cols <= 15:
        for j in range(n):
            r, c = divmod(j, cols)
            ax.text(
                c * (wd + 1) + 0.3,
                r * (h + 1) + 0.3,
                str(int(labels[j])) if labels[j] >= 0 else "-",
                color="black",
                fontsize=9,
                fontweight="bold",
                va="top",
                ha="left",
                bbox={"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.8},
            )
    ax.set_axis_off()
    largest = float(np.nanmax(peak)) if w.size else 0.0
    scale = f"each tile scaled to its own maximum (largest weight {largest:.3g})"
    ax.set_title(f"{title}\n{scale}" if title else scale, fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8, label=TILE_SCALE_LABEL)
    fig.tight_layout()
    return fig


def save_weight_map(
    w: np.ndarray,
    shape: tuple[int, int],
    path: str | Path,
    *,
    title: str = "",
    labels: np.ndarray | None = None,
) -> None:
    """Write the weight map of ``w`` to ``path`` (PNG): :func:`weight_map_figure`."""
    import matplotlib.pyplot as plt

    fig = weight_map_figure(w, shape, title=title, labels=labels)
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
    fig.colorbar(im, ax=ax, shrink=0.8, label="pulses + 1 (one scale for all tiles)")
    ax.set_axis_off()
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)

"""A saved pulse schedule (``pulses.parquet``) as drive waveforms for a transient netlist.

:func:`word_line_waveforms` turns the pulse trains recorded for chosen cells in a time
window into one piecewise-linear waveform per word line: each train of ``count`` pulses
of width ``w`` starting at ``t`` is ``count`` rectangular pulses at ``t, t + 2w, ...``
(amplitude ``polarity * amplitude_V``, edges ``w / 100``); trains that would overlap on
one word line are laid end to end.  SNO gate-leak intervals act on a gate terminal that a
two-terminal crossbar netlist does not have: they are listed, not driven.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from xbar.errors import InputError
from xbar.spice.netlist import format_value

#: Rise and fall time of a pulse edge, as a fraction of the pulse width.
EDGE_FRACTION = 0.01


@dataclass(frozen=True)
class Waveforms:
    """Drive waveforms of a schedule window.

    Attributes
    ----------
    pwl
        Word line -> ngspice ``pwl(...)`` value field (times from the window start).
    edges_s
        Word line -> the times (from the window start) of every rising edge, s.
    duration_s
        Length of the window, s (extended to the end of a train that starts in it).
    leaks
        SNO gate-leak records of the chosen cells in the window (not driven).
    min_width_s
        The narrowest pulse, s (for the transient step).
    """

    pwl: dict[int, str]
    edges_s: dict[int, list[float]]
    duration_s: float
    leaks: pd.DataFrame
    min_width_s: float


def parse_cells(text: str, rows: int, cols: int) -> list[tuple[int, int]]:
    """``"R:C,R:C,..."`` -> cells, checked against the array's ``rows x cols``.

    Raises
    ------
    InputError
        Naming the bad item and the allowed ranges.
    """
    cells = []
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        parts = item.split(":")
        if len(parts) != 2 or not all(p.strip().lstrip("-").isdigit() for p in parts):
            raise InputError(f"{item!r} is not ROW:COL (e.g. 3:5)", field="--cells", value=item)
        r, c = (int(p) for p in parts)
        if not (0 <= r < rows and 0 <= c < cols):
            raise InputError(
                f"cell {r}:{c} is outside the array (rows 0..{rows - 1}, columns 0..{cols - 1})",
                field="--cells",
                value=item,
            )
        cells.append((r, c))
    if not cells:
        raise InputError("give at least one cell ROW:COL", field="--cells")
    return cells


def word_line_waveforms(
    records: pd.DataFrame, cells: list[tuple[int, int]], t0_s: float, t1_s: float
) -> Waveforms:
    """The chosen cells' pulse trains in ``[t0, t1)`` as word-line waveforms (module notes)."""
    if not t1_s > t0_s:
        raise InputError(f"--to ({t1_s!r}) must be later than --from ({t0_s!r})", field="--to")
    chosen = pd.MultiIndex.from_tuples(cells, names=["row", "col"])
    idx = pd.MultiIndex.from_arrays([records["row"], records["col"]])
    in_time = (records["time_s"] >= t0_s) & (records["time_s"] < t1_s)
    window = records[idx.isin(chosen) & in_time]
    columns = {c for _, c in cells}
    whole = records[in_time & (records["row"] < 0) & records["col"].isin(columns)]
    leaks = pd.concat([window[window["polarity"] == 0], whole]).sort_values("time_s", kind="stable")
    trains = window[window["polarity"] != 0].sort_values("time_s", kind="stable")
    pwl: dict[int, str] = {}
    edges: dict[int, list[float]] = {}
    min_w = np.inf
    duration = float(t1_s - t0_s)
    for row, group in trains.groupby("row", sort=True):
        points = [(0.0, 0.0)]
        rises = []
        free = 0.0
        for t, count, amp, width, pol in zip(
            group["time_s"],
            group["count"],
            group["amplitude_V"],
            group["width_s"],
            group["polarity"],
            strict=True,
        ):
            start = max(t - t0_s, free)
            edge = EDGE_FRACTION * width
            level = float(pol) * float(amp)
            for k in range(int(count)):
                a = start + 2 * k * width
                points += [(a, 0.0), (a + edge, level), (a + width, level), (a + width + edge, 0.0)]
                rises.append(a)
            free = start + 2 * int(count) * width
            min_w = min(min_w, float(width))
        end = max(t1_s - t0_s, points[-1][0])
        points.append((end, 0.0))
        duration = max(duration, end)
        pwl[int(row)] = (
            "pwl("
            + " ".join(
                f"{format_value(t, what='time')} {format_value(v, what='voltage')}"
                for t, v in _monotone(points)
            )
            + ")"
        )
        edges[int(row)] = rises
    return Waveforms(pwl, edges, duration, leaks, float(min_w))


def _monotone(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """PWL points with strictly increasing times (repeated times nudged forward)."""
    out: list[tuple[float, float]] = []
    for t, v in points:
        if out and t <= out[-1][0]:
            if v == out[-1][1]:
                continue
            t = np.nextafter(out[-1][0], np.inf)
        out.append((float(t), float(v)))
    return out


def records_before(records: pd.DataFrame, t_s: float) -> pd.DataFrame:
    """The records that act before ``t_s``: every train and leak that starts before it, a
    leak interval that runs past ``t_s`` cut at ``t_s`` (so a replay gives the state at
    ``t_s``)."""
    before = records[records["time_s"] < t_s].copy()
    leak = before["polarity"] == 0
    over = leak & (before["time_s"] + before["width_s"] > t_s)
    before.loc[over, "width_s"] = t_s - before.loc[over, "time_s"]
    return before


def schedule_netlist(
    store,
    wires,
    records: pd.DataFrame,
    cells: list[tuple[int, int]],
    t0_s: float,
    t1_s: float,
    *,
    title: str,
    schedule_name: str = "the schedule",
    tile: int = 0,
):
    """A transient netlist of one array (``tile``) of a device run driving ``cells`` with
    their recorded pulses over ``[t0, t1)``.

    The store (a fresh :class:`~xbar.synapses.DeviceSynapses` of the run) replays every record
    before ``t0``; its conductances at ``t0`` and the wires (``[synapses]``, a
    :class:`~xbar.array.params.WireTable`) make the array, and the chosen cells' pulse trains
    in the window drive their word lines (:func:`word_line_waveforms`).  Netlist time 0 is
    network time ``t0``; gate-leak intervals are listed as comments, not driven.

    Parameters
    ----------
    store
        A fresh device store built as the run built it.
    wires
        The array's topology and resistances.
    records
        The run's records of one rule and seed (``pulses.parquet`` rows).
    cells
        ``(row, col)`` cells of the tile to drive (:func:`parse_cells`).
    t0_s, t1_s
        The window, s.
    title
        The netlist's title line.
    schedule_name
        The schedule file's name, for the comments.
    tile
        The array of a tiled store (:mod:`xbar.synapses.tiles`): its cells, rows and
        columns as its records name them, and its wires.

    Returns
    -------
    tuple
        ``(netlist, waveforms)``: the :class:`xbar.spice.netlist.Netlist` and the
        :class:`Waveforms`.
    """
    from xbar.spice import crossbar_netlist

    store.replay(records_before(records, t0_s))
    grid = store.tiles
    tile = grid.check_tile(tile, field="--tile")
    rows, cols = grid.rows_of(tile), grid.cols_of(tile)
    g = store.conductances(t0_s)[rows][:, cols]
    mine = records[records["tile"] == tile] if "tile" in records.columns else records
    wf = word_line_waveforms(mine, cells, t0_s, t1_s)
    # the print step; ngspice also steps to every PWL corner (a breakpoint), so each edge is
    # resolved however coarse this is
    step = wf.duration_s / 500
    net = crossbar_netlist(
        wires.crossbar(*g.shape),
        g,
        np.zeros(g.shape[0]),
        sources=wf.pwl,
        analysis=f".tran {step!r} {wf.duration_s!r}",
        title=title,
    )
    net.comments += [
        f"tile {tile} of {grid.n_tiles}: rows {rows.start}..{rows.stop - 1} of the weight "
        f"matrix, physical columns {', '.join(str(c) for c in cols)} of the store",
        f"conductances as replayed from {schedule_name} up to t = {t0_s!r} s; netlist time 0"
        f" is network time {t0_s!r} s, the window lasts {wf.duration_s!r} s",
        "cells driven: " + ", ".join(f"{r}:{c}" for r, c in cells) + " (their word lines carry "
        "the pulses; the other cells of those rows see them too, as in the array)",
    ]
    for _, leak in wf.leaks.iterrows():
        where = (
            f"column {int(leak['col'])}"
            if leak["row"] < 0
            else f"cell {int(leak['row'])}:{int(leak['col'])}"
        )
        net.comments.append(
            f"not driven: SNO gate leak of {where} at "
            f"t = {float(leak['time_s'])!r} s, bias {float(leak['amplitude_V'])!r} V for "
            f"{float(leak['width_s'])!r} s"
        )
    return net, wf

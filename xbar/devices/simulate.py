"""Drive cell arrays through condition protocols and pulse trains; tidy result tables."""

from __future__ import annotations

import numpy as np
import pandas as pd

from xbar.devices.cells import CellArray
from xbar.devices.protocol import Phase


def phase_sample_offsets_s(duration_s: float, points: int) -> np.ndarray:
    """Sample times inside a phase, in (0, duration]: linear plus log-spaced near the start.

    The log part resolves fast transients at the start of long phases.
    """
    linear = np.linspace(0.0, duration_s, points + 1)[1:]
    early = duration_s * np.logspace(-4, 0, points)
    return np.unique(np.concatenate([linear, early]))


def simulate_protocol(
    cells: CellArray, phases: list[Phase], *, points_per_phase: int = 60
) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run a protocol on a 1-D array of cells and tabulate conductance and response.

    Parameters
    ----------
    cells
        The cells, shape ``(n,)``; they are advanced in place.
    phases
        The protocol, e.g. from :func:`xbar.devices.protocol.parse_protocol`.
    points_per_phase
        Linear samples per phase (log-spaced early samples are added).

    Returns
    -------
    trace : DataFrame
        ``time_s, condition, conductance_S, response, cell``; ``response`` is
        ``(G0 - G)/G0`` against each cell's initial conductance; the first row of
        each cell is the initial state.
    cycles : DataFrame
        One row per phase of the card's stimulus condition and cell:
        ``phase, start_s, response_start, response_end, delta, cell``
        (``phase`` is the 0-based index of the phase in the protocol).
    """
    n = cells.size
    g0 = cells.conductance().reshape(n).copy()
    times = [np.zeros(1)]
    conds = [phases[0].condition]
    g_rows = [g0[None, :]]
    bounds = []  # (phase index, condition, start_s, g_start, g_end)
    t0 = 0.0
    for i, ph in enumerate(phases):
        g_start = cells.conductance().reshape(n).copy()
        offsets = phase_sample_offsets_s(ph.duration_s, points_per_phase)
        g_phase = np.empty((offsets.size, n))
        prev = 0.0
        for k, off in enumerate(offsets):
            cells.relax(off - prev, ph.condition)
            prev = off
            g_phase[k] = cells.conductance().reshape(n)
        bounds.append((i, ph.condition, t0, g_start, g_phase[-1].copy()))
        times.append(t0 + offsets)
        conds.extend([ph.condition] * offsets.size)
        g_rows.append(g_phase)
        t0 += ph.duration_s
    t = np.concatenate(times)
    g = np.concatenate(g_rows, axis=0)
    trace = pd.DataFrame(
        {
            "time_s": np.repeat(t, n),
            "condition": np.repeat(np.array(conds, dtype=object), n),
            "conductance_S": g.reshape(-1),
            "response": ((g0[None, :] - g) / g0[None, :]).reshape(-1),
            "cell": np.tile(np.arange(n), t.size),
        }
    )
    stimulus = cells.card.sno.stimulus if cells.card.model == "sno" else None
    rows = []
    for i, cond, start, gs, ge in bounds:
        if cond != stimulus:
            continue
        rs, re_ = (g0 - gs) / g0, (g0 - ge) / g0
        for c in range(n):
            rows.append((i, start, rs[c], re_[c], re_[c] - rs[c], c))
    cycles = pd.DataFrame(
        rows, columns=["phase", "start_s", "response_start", "response_end", "delta", "cell"]
    )
    return trace, cycles


#: Most pulses :func:`drive_to_mid` applies before giving up on a cell.
MID_START_MAX_PULSES = 10_000


def drive_to_mid(cells: CellArray, *, max_pulses: int = MID_START_MAX_PULSES) -> np.ndarray:
    """Pulse every cell toward the middle of its conductance window until it crosses it.

    Cells above the middle get depressing pulses, cells below potentiating ones, one
    pulse at a time across all cells at once; a cell stops at the first pulse that
    takes it to or past the middle (stuck cells, and cells still short of it after
    ``max_pulses``, stay where they are).

    Returns
    -------
    ndarray of int
        Pulses applied to each cell, shape ``cells.shape``.
    """
    g_lo, g_hi = cells.window_S
    g_mid = 0.5 * (np.asarray(g_lo) + np.asarray(g_hi))
    side = np.sign(cells.conductance() - g_mid)  # +1 above: depress
    polarity = np.broadcast_to(-side, cells.shape).astype(int)
    frozen = cells.stuck_on | cells.stuck_off
    count = np.zeros(cells.shape, np.int64)
    for _ in range(max_pulses):
        todo = (np.sign(cells.conductance() - g_mid) == side) & (side != 0) & ~frozen
        if not todo.any():
            break
        cells.apply_pulses(todo.astype(np.int64), polarity)
        count += todo
    return count


def pulse_train(
    cells: CellArray,
    potentiate: int,
    depress: int,
    *,
    amplitude_V: float | None = None,
    width_s: float | None = None,
    interval_s: float | None = None,
    start: str = "initial",
) -> pd.DataFrame:
    """Apply ``potentiate`` then ``depress`` single pulses and record the conductance.

    Parameters
    ----------
    cells
        The cells, any shape (flattened in the table); advanced in place.
    potentiate, depress
        Numbers of potentiating (+1) then depressing (-1) pulses.
    amplitude_V, width_s
        Pulse amplitude and width; ``None`` takes the card's ``[pulse]`` values.
    interval_s
        Time from one pulse's end to the next pulse, s (> 0), spent relaxing under the
        card's rest condition (:meth:`CellArray.relax`); ``None``: back to back.  Each
        row's conductance is read right after its pulse.
    start
        ``"initial"``: the cells as given; ``"mid"``: first driven to mid-window by
        :func:`drive_to_mid` (then rested for ``interval_s``), so that both
        potentiating and depressing pulses act.

    Returns
    -------
    DataFrame
        ``pulse, polarity, conductance_S, cell``; pulse 0 (polarity 0) is the start state.

    Raises
    ------
    InputError
        For an ``interval_s`` that is not a finite number > 0, or an unknown ``start``.
    """
    from xbar.errors import InputError

    if interval_s is not None and not (np.isfinite(interval_s) and interval_s > 0):
        raise InputError(
            f"must be a finite duration > 0 s (got {interval_s!r})", field="interval_s"
        )
    if start not in ("initial", "mid"):
        raise InputError(f"must be 'initial' or 'mid' (got {start!r})", field="start")
    if start == "mid":
        drive_to_mid(cells)
        if interval_s is not None:
            cells.relax(interval_s)
    n = cells.size
    pols = np.concatenate([np.ones(potentiate, int), -np.ones(depress, int)])
    g = np.empty((pols.size + 1, n))
    g[0] = cells.conductance().reshape(n)
    for k, pol in enumerate(pols, start=1):
        if interval_s is not None and k > 1:
            cells.relax(interval_s)
        cells.apply_pulses(1, pol, amplitude_V, width_s)
        g[k] = cells.conductance().reshape(n)
    pulse = np.arange(pols.size + 1)
    return pd.DataFrame(
        {
            "pulse": np.repeat(pulse, n),
            "polarity": np.repeat(np.concatenate([[0], pols]), n),
            "conductance_S": g.reshape(-1),
            "cell": np.tile(np.arange(n), pulse.size),
        }
    )

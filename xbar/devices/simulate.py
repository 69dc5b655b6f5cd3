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


def pulse_train(
    cells: CellArray,
    potentiate: int,
    depress: int,
    *,
    amplitude_V: float | None = None,
    width_s: float | None = None,
) -> pd.DataFrame:
    """Apply ``potentiate`` then ``depress`` single pulses and record the conductance.

    Returns
    -------
    DataFrame
        ``pulse, polarity, conductance_S, cell``; pulse 0 (polarity 0) is the initial state.
    """
    n = cells.size
    pols = np.concatenate([np.ones(potentiate, int), -np.ones(depress, int)])
    g = np.empty((pols.size + 1, n))
    g[0] = cells.conductance().reshape(n)
    for k, pol in enumerate(pols, start=1):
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

"""Drive cell arrays through condition protocols and pulse trains; tidy result tables."""

from __future__ import annotations

import numba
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


@numba.njit(cache=True)
def _chain_affine(a, b, x0, out):  # pragma: no cover
    """``out[i]`` the state at phase ``i``'s start: ``out[0] = x0``, ``out[i+1] = a[i] out[i] +
    b[i]`` (``(phases, cells)``); returns the state after the last phase."""
    x = x0.copy()
    for i in range(a.shape[0]):
        for c in range(x.size):
            out[i, c] = x[c]
            x[c] = a[i, c] * x[c] + b[i, c]
    return x


def _phase_starts(
    cells: CellArray, phases: list[Phase]
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Each phase's start state and time since the last pulse, ``(phases, cells)`` arrays (the
    state one per state variable), the cells advanced to the protocol's end.  A phase relaxes
    each state variable by an affine map ``x -> a x + b`` (exponential relaxation toward a
    target): the maps of all phases of one condition come from two relaxations (of the states 0
    and 1, every duration at once), checked on a third, and are chained phase by phase in one
    compiled loop; a kinetics that is not affine is relaxed phase by phase instead."""
    n = cells.size
    keys = list(cells.state)
    P = len(phases)
    dur = np.array([ph.duration_s for ph in phases])
    a = {k: np.empty((P, n)) for k in keys}
    b = {k: np.empty((P, n)) for k in keys}
    probe = np.random.default_rng(0).uniform(0.1, 0.9, n)
    affine = True
    condition_of = np.array([ph.condition for ph in phases], dtype=object)
    for condition in dict.fromkeys(condition_of):
        idx = np.flatnonzero(condition_of == condition)
        dt = dur[idx][:, None]
        at = {
            v: cells.relaxed_state({k: np.full((1, n), v) for k in keys}, dt, condition)
            for v in (0.0, 1.0)
        }
        check = cells.relaxed_state({k: probe[None, :] for k in keys}, dt, condition)
        for k in keys:
            b0 = np.broadcast_to(at[0.0][k], (idx.size, n))
            a0 = np.broadcast_to(at[1.0][k], (idx.size, n)) - b0
            a[k][idx], b[k][idx] = a0, b0
            scale = np.maximum(np.abs(a0) + np.abs(b0), 1e-300)
            affine &= bool(np.all(np.abs(a0 * probe + b0 - check[k]) <= 1e-12 * scale))
    t0 = np.broadcast_to(cells.t_since_pulse_s, cells.shape).reshape(n).astype(float)
    # added phase by phase, as relaxing the cells adds each duration
    t_since = np.cumsum(np.vstack([t0[None, :], np.repeat(dur[:, None], n, axis=1)]), axis=0)
    starts = {k: np.empty((P, n)) for k in keys}
    if not affine:
        for i, ph in enumerate(phases):
            for k, v in cells.state.items():
                starts[k][i] = np.broadcast_to(v, cells.shape).reshape(n)
            cells.relax(ph.duration_s, ph.condition)
        return starts, t_since[:-1]
    ends = {}
    for k, v in cells.state.items():
        x0 = np.array(np.broadcast_to(v, cells.shape), dtype=float).reshape(n)
        ends[k] = _chain_affine(a[k], b[k], x0, starts[k])
    cells.state = {k: ends[k].reshape(cells.shape).astype(cells.state[k].dtype) for k in keys}
    cells.t_since_pulse_s = t_since[-1].reshape(cells.shape)
    return starts, t_since[:-1]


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
    # the state at each phase's start: each phase's kinetics are exact exponentials, an affine
    # map of each state variable (probed once per condition for all its phases), chained
    starts, t_since = _phase_starts(cells, phases)
    durations = np.array([ph.duration_s for ph in phases])
    names = sorted({ph.condition for ph in phases})
    code = {c: k for k, c in enumerate(names)}
    phase_code = np.array([code[ph.condition] for ph in phases], dtype=np.int64)
    offsets_of = {d: phase_sample_offsets_s(d, points_per_phase) for d in np.unique(durations)}
    sizes = np.array([offsets_of[d].size for d in durations])
    first_row = 1 + np.concatenate([[0], np.cumsum(sizes)[:-1]])  # row 0: the initial state
    g = np.empty((1 + int(sizes.sum()), n))
    g[0] = g0
    # phases of one condition and duration share their sample offsets: sampled together
    group_of = phase_code * len(offsets_of) + np.searchsorted(list(offsets_of), durations)
    for group in np.unique(group_of):
        members = np.flatnonzero(group_of == group)
        condition = names[phase_code[members[0]]]
        offsets = offsets_of[durations[members[0]]]
        for lo in range(0, members.size, 4096):  # bounded memory: 4096 phases at a time
            chunk = members[lo : lo + 4096]
            state = {k: v[chunk][:, None, :] for k, v in starts.items()}
            g_chunk = cells.present_after(
                state, t_since[chunk][:, None, :], offsets[None, :, None], condition
            )
            g[(first_row[chunk][:, None] + np.arange(offsets.size)).reshape(-1)] = g_chunk.reshape(
                -1, n
            )
    starts_s = np.concatenate([[0.0], np.cumsum(durations)])
    t = np.concatenate(
        [
            [0.0],
            np.repeat(starts_s[:-1], sizes) + np.concatenate([offsets_of[d] for d in durations]),
        ]
    )
    cond_codes = np.concatenate([[phase_code[0]], np.repeat(phase_code, sizes)])
    ends = g[first_row + sizes - 1]  # (phases, cells)
    begins = np.concatenate([g0[None, :], ends[:-1]])
    trace = pd.DataFrame(
        {
            "time_s": np.repeat(t, n),
            "condition": pd.Categorical.from_codes(np.repeat(cond_codes, n), categories=names),
            "conductance_S": g.reshape(-1),
            "response": ((g0[None, :] - g) / g0[None, :]).reshape(-1),
            "cell": np.tile(np.arange(n), t.size),
        }
    )
    stimulus = cells.card.sno.stimulus if cells.card.model == "sno" else None
    stim = np.flatnonzero(phase_code == code[stimulus]) if stimulus in code else np.empty(0, int)
    if stim.size:
        rs, re_ = (g0 - begins[stim]) / g0, (g0 - ends[stim]) / g0
        cycles = pd.DataFrame(
            {
                "phase": np.repeat(stim, n),
                "start_s": np.repeat(starts_s[stim], n),
                "response_start": rs.reshape(-1),
                "response_end": re_.reshape(-1),
                "delta": (re_ - rs).reshape(-1),
                "cell": np.tile(np.arange(n), stim.size),
            }
        )
    else:
        cycles = pd.DataFrame(
            columns=["phase", "start_s", "response_start", "response_end", "delta", "cell"]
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

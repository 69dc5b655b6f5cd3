"""Pulse records: every pulse train a device crossbar applies, and the tables they make.

:data:`RECORD` is the one declaration of a pulse record, in compiled code and on disk: a
device run's ``pulses.parquet`` has its columns, in its order (with the run's ``rule``,
``seed`` and ``task`` after ``time_s``, :data:`RUN_COLUMNS`), and a replay reads them back.  A
train is ``count`` pulses of ``amplitude_V`` and ``width_s`` at ``time_s`` on cell ``(row,
col)`` of array ``tile`` (:mod:`xbar.synapses.tiles`; 0 for an untiled store; rows and
physical columns within the tile, a reference or ``G-`` column included) with
``polarity`` +1 (potentiating) or -1; an SNO gate-leak interval is one record with
``polarity`` 0, ``count`` 1, ``amplitude_V`` the gate bias, ``width_s`` its length and
``row`` -1 when it spans a whole column.  ``phase`` is one of :data:`PHASES`.
:class:`Counters` are a store's totals of them.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import pandas as pd

from xbar.errors import DataError
from xbar.ranges import MAX_VOLTAGE_V

#: What a pulse train was for: a rule's update, a decay phase, a verify correction, or the
#: write disturb of a half-selected cell.
PHASES = ("recovery", "decay", "verify", "disturb")
PHASE_RECOVERY, PHASE_DECAY, PHASE_VERIFY, PHASE_DISTURB = range(len(PHASES))

#: One pulse train (see the module notes).
RECORD = np.dtype(
    [
        ("time_s", np.float64),
        ("image", np.int64),
        ("tile", np.int64),
        ("row", np.int64),
        ("col", np.int64),
        ("polarity", np.int64),
        ("count", np.int64),
        ("amplitude_V", np.float64),
        ("width_s", np.float64),
        ("phase", np.int64),
    ]
)

#: The columns a run adds to each record in ``pulses.parquet`` (after ``time_s``).
RUN_COLUMNS = ("rule", "seed", "task")

#: The columns of ``pulses.parquet``, in order.
PULSE_COLUMNS = [RECORD.names[0], *RUN_COLUMNS, *RECORD.names[1:]]


def records_frame(records: np.ndarray) -> pd.DataFrame:
    """A table of :data:`RECORD` records, one row each (``phase`` categorical).

    Parameters
    ----------
    records
        ``(k,)`` array of :data:`RECORD` (copied).

    Returns
    -------
    pandas.DataFrame
        Columns ``RECORD.names``: int64 and float64 but ``phase``, a categorical of
        :data:`PHASES`.
    """
    table = {name: records[name].copy() for name in RECORD.names}
    table["phase"] = pd.Categorical.from_codes(records["phase"], categories=list(PHASES))
    return pd.DataFrame(table)


def empty_records() -> pd.DataFrame:
    """A records table with no rows and the columns of :func:`records_frame`."""
    return records_frame(np.zeros(0, dtype=RECORD))


def records_array(
    table: pd.DataFrame, *, source: str | None = None, amplitude_max_V: float | None = None
) -> np.ndarray:
    """The :data:`RECORD` array of a records table (as :func:`records_frame` makes, or the
    rows of ``pulses.parquet``), for a replay.

    Parameters
    ----------
    table
        Holds at least the columns ``RECORD.names``; ``phase`` as names of :data:`PHASES`.
    source
        The file the table came from, for messages.
    amplitude_max_V
        The largest amplitude (pulse or gate bias) the store can apply, V; ``None``: not
        checked.

    Returns
    -------
    numpy.ndarray
        ``(len(table),)`` of :data:`RECORD`.

    Raises
    ------
    DataError
        A value no schedule can hold (:func:`check_schedule`).
    """
    if "tile" not in table.columns:  # a schedule of an untiled store, written before tiles
        table = table.assign(tile=0)
    check_schedule(table, source=source, amplitude_max_V=amplitude_max_V)
    out = np.zeros(len(table), dtype=RECORD)
    for name in RECORD.names:
        if name == "phase":  # known names (check_schedule)
            codes = table["phase"].astype(str).map({p: k for k, p in enumerate(PHASES)})
            out["phase"] = codes.to_numpy(np.int64)
        else:
            out[name] = table[name].to_numpy(RECORD[name])
    return out


#: How far (s, relative above 1 s) a record may precede the one before it: times made by
#: different sums of the same steps (a rest's end, the next image's start) differ in the last bit.
TIME_ORDER_TOL_S = 1e-9

#: The integer columns of a record.
INTEGER_COLUMNS = tuple(n for n in RECORD.names if RECORD[n].kind == "i" and n != "phase")


def _first_bad(table: pd.DataFrame, bad: np.ndarray, column: str, rule: str, source) -> None:
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise DataError(
            f"(row {table.index[k]}) is {table[column].iloc[k]!r}: {rule}",
            source=source,
            field=column,
        )


def check_schedule(
    table: pd.DataFrame, *, source: str | None = None, amplitude_max_V: float | None = None
) -> None:
    """Refuse a pulse schedule with a value no schedule can hold, naming the column and the
    first bad row: the columns of :data:`RECORD`, numbers where numbers belong; integer
    ``image``, ``tile``, ``row``, ``col``, ``count``, ``polarity``; ``count >= 0``;
    ``polarity`` in {-1, 0, +1}; ``row >= 0`` (-1 only for a whole column's leak interval,
    ``polarity`` 0), ``tile, col >= 0``; ``time_s`` finite, ``>= 0`` and in order (to
    :data:`TIME_ORDER_TOL_S`); ``width_s`` finite and ``> 0``; ``amplitude_V`` finite, and for
    a pulse ``>= 0`` and at most ``amplitude_max_V``; ``phase`` one of :data:`PHASES`.
    (Whether a cell lies inside the store's tiles is the replay's check, which knows them.)

    Raises
    ------
    DataError
        Naming the column, the row and the rule broken.
    """
    missing = [name for name in RECORD.names if name not in table.columns]
    if missing:
        raise DataError(f"is not a pulse schedule (missing columns {missing})", source=source)
    values = {}
    for name in RECORD.names:
        if name == "phase":
            continue
        col = table[name]
        if not (pd.api.types.is_numeric_dtype(col) and not pd.api.types.is_bool_dtype(col)):
            raise DataError(
                f"must hold numbers (the column holds {col.dtype})",
                source=source,
                field=name,
            )
        values[name] = col.to_numpy(np.float64)
    for name in INTEGER_COLUMNS:
        v = values[name]
        _first_bad(table, ~np.isfinite(v) | (v != np.round(v)), name, "not an integer", source)
    _first_bad(table, values["count"] < 0, "count", "counts are >= 0", source)
    pol = values["polarity"]
    _first_bad(
        table, ~np.isin(pol, (-1.0, 0.0, 1.0)), "polarity", "polarity is -1, 0 or +1", source
    )
    row = values["row"]
    whole_column = (row == -1) & (pol == 0)
    _first_bad(
        table, (row < 0) & ~whole_column, "row", "rows are >= 0 (-1: a column's leak)", source
    )
    for name in ("tile", "col"):
        _first_bad(table, values[name] < 0, name, f"{name}s are >= 0", source)
    _first_bad(table, values["image"] < -1, "image", "images are >= 0 (-1: before any)", source)
    t = values["time_s"]
    _first_bad(table, ~np.isfinite(t) | (t < 0), "time_s", "times are finite and >= 0", source)
    back = np.diff(t) < -TIME_ORDER_TOL_S * np.maximum(1.0, np.abs(t[1:]))
    rule = "earlier than the row before (out of order)"
    _first_bad(table, np.r_[False, back], "time_s", rule, source)
    w = values["width_s"]
    _first_bad(table, ~np.isfinite(w) | (w <= 0), "width_s", "widths are finite and > 0", source)
    a = values["amplitude_V"]
    _first_bad(table, ~np.isfinite(a), "amplitude_V", "amplitudes are finite", source)
    pulse = pol != 0  # a leak interval's amplitude is its gate bias
    bad = pulse & ((a < 0) | (a > MAX_VOLTAGE_V))
    rule = f"a pulse's amplitude is in [0, {MAX_VOLTAGE_V:g}] V"
    if amplitude_max_V is not None:
        bad |= pulse & (a > amplitude_max_V * (1 + 1e-12))
        rule = f"a pulse's amplitude is in [0, {amplitude_max_V:g}] V, the store's"
    _first_bad(table, bad, "amplitude_V", rule, source)
    phase = table["phase"].astype(str)
    _first_bad(
        table, ~phase.isin(PHASES).to_numpy(), "phase", f"one of {', '.join(PHASES)}", source
    )


@dataclass(frozen=True)
class Counters:
    """Pulses and energy of a store since it was built.

    Attributes
    ----------
    pulses_program
        Programming pulses (the rules' updates and their verify corrections).
    pulses_decay
        Leak pulses and leak intervals of the decay phase.
    pulses_verify
        Verify corrections (also in ``pulses_program``).
    pulses_disturb
        Half-amplitude pulses of half-selected cells (V/2 scheme).
    e_program_J
        Energy of every programming, decay and disturb pulse, J.
    e_read_J
        Energy of the training reads and the verify reads, J.
    capped
        Updates whose count was cut at ``max_pulses``.
    verify_failed
        Verified updates that missed ``verify_tol`` after every correction.
    """

    pulses_program: int
    pulses_decay: int
    pulses_verify: int
    pulses_disturb: int
    e_program_J: float
    e_read_J: float
    capped: int
    verify_failed: int

    def minus(self, other: Counters) -> Counters:
        """The counts between ``other`` (earlier) and these."""
        return Counters(*(a - b for a, b in zip(self.as_tuple(), other.as_tuple(), strict=True)))

    def as_tuple(self) -> tuple:
        """The fields in order."""
        return tuple(getattr(self, f.name) for f in fields(self))

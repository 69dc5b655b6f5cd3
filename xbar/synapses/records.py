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


def records_array(table: pd.DataFrame, *, source: str | None = None) -> np.ndarray:
    """The :data:`RECORD` array of a records table (as :func:`records_frame` makes, or the
    rows of ``pulses.parquet``), for a replay.

    Parameters
    ----------
    table
        Holds at least the columns ``RECORD.names``; ``phase`` as names of :data:`PHASES`.
    source
        The file the table came from, for messages.

    Returns
    -------
    numpy.ndarray
        ``(len(table),)`` of :data:`RECORD`.

    Raises
    ------
    DataError
        A column is missing or a phase is unknown.
    """
    if "tile" not in table.columns:  # a schedule of an untiled store, written before tiles
        table = table.assign(tile=0)
    missing = [name for name in RECORD.names if name not in table.columns]
    if missing:
        raise DataError(f"is not a pulse schedule (missing columns {missing})", source=source)
    out = np.zeros(len(table), dtype=RECORD)
    for name in RECORD.names:
        if name == "phase":
            codes = table["phase"].astype(str).map({p: k for k, p in enumerate(PHASES)})
            if codes.isna().any():
                bad = table["phase"].astype(str)[codes.isna()].iloc[0]
                raise DataError(
                    f"phase {bad!r} is not one of {', '.join(PHASES)}",
                    source=source,
                    field="phase",
                )
            out["phase"] = codes.to_numpy(np.int64)
        else:
            out[name] = table[name].to_numpy(RECORD[name])
    return out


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

"""Large tables written as CSV through pyarrow's writer.

pandas formats every float through Python (about 10 s per million rows of four columns);
pyarrow's C++ writer is an order of magnitude faster and writes each float as the shortest
decimal that reads back to the same double, so nothing is lost.  The header is written
unquoted, as pandas writes it; a table whose strings need quoting goes through pandas.  A large
table is formatted in chunks of :data:`CHUNK_ROWS` rows by several threads at once (Arrow's
writer releases the GIL) and written in order: the same bytes as one call.
"""

from __future__ import annotations

import os
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd

#: Rows formatted per chunk (tens of MB of text); a table this long or shorter is one chunk.
CHUNK_ROWS = 1_000_000


def write_csv(frame: pd.DataFrame, path: Path) -> None:
    """Write ``frame`` (no index) to ``path`` as comma-separated values.

    Parameters
    ----------
    frame
        Columns of numbers, strings or booleans (written ``true``/``false``); NaN is written
        as an empty field.
    path
        The file written (replaced).
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    table = pa.Table.from_pandas(frame, preserve_index=False)
    options = pacsv.WriteOptions(include_header=False, quoting_style="none")

    def text(start: int) -> pa.Buffer:
        out = pa.BufferOutputStream()
        pacsv.write_csv(table.slice(start, CHUNK_ROWS), out, write_options=options)
        return out.getvalue()

    starts = range(0, table.num_rows, CHUNK_ROWS)
    threads = min(len(starts), _cpus())
    try:
        with open(path, "wb") as f:
            f.write((",".join(map(str, frame.columns)) + "\n").encode())
            if threads <= 1:
                pacsv.write_csv(table, f, write_options=options)
                return
            with ThreadPoolExecutor(threads) as pool:
                pending: deque = deque()
                for start in starts:  # at most two chunks a thread in memory
                    pending.append(pool.submit(text, start))
                    if len(pending) >= 2 * threads:
                        f.write(pending.popleft().result())
                while pending:
                    f.write(pending.popleft().result())
    except pa.ArrowInvalid:  # a string that needs quotes (a comma in a name): pandas quotes it
        frame.to_csv(path, index=False, float_format="%.17g")


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1

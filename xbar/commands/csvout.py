"""Large tables written as CSV through pyarrow's writer.

pandas formats every float through Python (about 10 s per million rows of four columns);
pyarrow's C++ writer is an order of magnitude faster and writes each float as the shortest
decimal that reads back to the same double, so nothing is lost.  The header is written
unquoted, as pandas writes it; a table whose strings need quoting goes through pandas.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd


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
    try:
        with open(path, "wb") as f:
            f.write((",".join(map(str, frame.columns)) + "\n").encode())
            pacsv.write_csv(table, f, write_options=options)
    except pa.ArrowInvalid:  # a string that needs quotes (a comma in a name): pandas quotes it
        frame.to_csv(path, index=False, float_format="%.17g")

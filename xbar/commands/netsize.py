"""How large a netlist ``xbar netlist`` writes: the estimate it refuses a netlist on."""

from __future__ import annotations

import math

from xbar.errors import ConfigError

#: The largest netlist ``xbar netlist`` writes unless ``--max-mb`` says more, MB.
NETLIST_MAX_MB = 200.0
#: Bytes a crossing of the array takes in a netlist: its cell and two wire segments.
NETLIST_BYTES_PER_CELL = 120


def check_max_mb(max_mb: float) -> None:
    """Refuse a ``--max-mb`` that is no size (callers check it before any work)."""
    if not (math.isfinite(max_mb) and max_mb > 0):
        raise ConfigError(f"--max-mb ({max_mb!r}) must be a finite size > 0")


def check_netlist_size(rows: int, cols: int, extra_bytes: float, max_mb: float) -> None:
    """Refuse, before it is built, a netlist estimated above ``max_mb``."""
    check_max_mb(max_mb)
    mb = (NETLIST_BYTES_PER_CELL * rows * cols + extra_bytes) / 1e6
    if mb > max_mb:
        raise ConfigError(
            f"the netlist of a {rows} x {cols} array would be about {mb:.0f} MB, above "
            f"--max-mb ({max_mb:g}); raise --max-mb to write it"
        )

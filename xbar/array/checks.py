"""Input checks of the crossbar solvers: conductances, read voltages, driven rows.

Each check raises :class:`~xbar.errors.DataError` naming the argument, the offending
entry and the allowed range, and returns the input as the array the solvers use.
"""

from __future__ import annotations

import numpy as np

from xbar.array.params import MAX_CONDUCTANCE_S, MAX_VOLTAGE_V, CrossbarParams
from xbar.errors import DataError


def check_conductances(params: CrossbarParams, g_S: np.ndarray, *, name: str = "g_S") -> np.ndarray:
    """Validate ``(rows, cols)`` cell conductances (finite, >= 0); return them as float."""
    g = np.asarray(g_S, dtype=float)
    if g.shape != params.shape:
        raise DataError(
            f"must have shape (rows, cols) = {params.shape} (got {g.shape})",
            field=name,
            value=g.shape,
        )
    bad = ~np.isfinite(g)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise DataError(f"must be finite (got {g[i, j]} at [{i}, {j}])", field=name, value=g[i, j])
    if (g < 0).any():
        i, j = np.argwhere(g < 0)[0]
        raise DataError(f"must be >= 0 S (got {g[i, j]} at [{i}, {j}])", field=name, value=g[i, j])
    if (g > MAX_CONDUCTANCE_S).any():
        i, j = np.argwhere(g > MAX_CONDUCTANCE_S)[0]
        raise DataError(
            f"= {float(g[i, j]):g} S at [{i}, {j}] is outside the supported range "
            f"0 to {MAX_CONDUCTANCE_S:g} S",
            field=name,
            value=float(g[i, j]),
        )
    return g


def check_voltages(params: CrossbarParams, v_V: np.ndarray, *, name: str = "v_V") -> np.ndarray:
    """Validate read voltages, ``(rows,)`` or ``(reads, rows)``, finite; return them 2-D."""
    v = np.asarray(v_V, dtype=float)
    if v.ndim == 1:
        v = v[None, :]
    if v.ndim != 2 or v.shape[1] != params.rows:
        raise DataError(
            f"must have shape (reads, rows) with rows = {params.rows} (got {np.shape(v_V)})",
            field=name,
            value=np.shape(v_V),
        )
    if not np.isfinite(v).all():
        k, i = np.argwhere(~np.isfinite(v))[0]
        raise DataError(f"must be finite (got {v[k, i]} at [{k}, {i}])", field=name, value=v[k, i])
    if (np.abs(v) > MAX_VOLTAGE_V).any():
        k, i = np.argwhere(np.abs(v) > MAX_VOLTAGE_V)[0]
        raise DataError(
            f"= {float(v[k, i]):g} V at [{k}, {i}] is outside the supported range "
            f"-{MAX_VOLTAGE_V:g} to {MAX_VOLTAGE_V:g} V",
            field=name,
            value=float(v[k, i]),
        )
    return v


def check_rows_on(params: CrossbarParams, rows_on) -> np.ndarray:
    """The boolean mask of driven word lines (all when ``rows_on`` is ``None``), checked."""
    if rows_on is None:
        return np.ones(params.rows, bool)
    mask = np.asarray(rows_on)
    if mask.shape != (params.rows,) or mask.dtype != bool:
        raise DataError(
            f"must be a boolean array of shape ({params.rows},) (got {mask.dtype} {mask.shape})",
            field="rows_on",
        )
    if params.topology != "1T1R" and not mask.all():
        raise DataError(
            "switching rows off needs access transistors (topology 1T1R)", field="rows_on"
        )
    return mask

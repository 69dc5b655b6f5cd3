"""Input checks of the crossbar solvers: conductances, read voltages, driven rows.

Each check raises :class:`~xbar.errors.DataError` naming the argument, the offending
entry and the allowed range, and returns the input as the array the solvers use.
"""

from __future__ import annotations

import numpy as np

from xbar.array.params import CrossbarParams
from xbar.errors import DataError
from xbar.ranges import MAX_CONDUCTANCE_S, MAX_VOLTAGE_V


def _refuse_first(bad: np.ndarray, values: np.ndarray, message: str, name: str) -> None:
    """Raise :class:`DataError` at the first entry where ``bad`` holds: ``message`` is
    formatted with that entry's ``value`` and ``at`` (its index)."""
    if bad.any():
        index = tuple(int(k) for k in np.argwhere(bad)[0])
        value = float(values[index])
        at = ", ".join(map(str, index))
        raise DataError(message.format(value=value, at=f"[{at}]"), field=name, value=value)


def check_conductances(params: CrossbarParams, g_S: np.ndarray, *, name: str = "g_S") -> np.ndarray:
    """Validate ``(rows, cols)`` cell conductances (finite, >= 0); return them as float."""
    g = np.asarray(g_S, dtype=float)
    if g.shape != params.shape:
        raise DataError(
            f"must have shape (rows, cols) = {params.shape} (got {g.shape})",
            field=name,
            value=g.shape,
        )
    _refuse_first(~np.isfinite(g), g, "must be finite (got {value} at {at})", name)
    _refuse_first(g < 0, g, "must be >= 0 S (got {value} at {at})", name)
    outside = (
        f"= {{value:g}} S at {{at}} is outside the supported range 0 to {MAX_CONDUCTANCE_S:g} S"
    )
    _refuse_first(g > MAX_CONDUCTANCE_S, g, outside, name)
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
    _refuse_first(~np.isfinite(v), v, "must be finite (got {value} at {at})", name)
    lim = MAX_VOLTAGE_V
    outside = f"= {{value:g}} V at {{at}} is outside the supported range -{lim:g} to {lim:g} V"
    _refuse_first(np.abs(v) > lim, v, outside, name)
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

"""Current–voltage laws of a crossbar cell, elementwise over the whole array.

A law maps the cell conductance ``g_S`` (its small-signal conductance at 0 V)
and the voltage across the cell ``v_V`` to the cell current and to the
differential conductance ``dI/dV`` that Newton iterations need.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xbar.errors import ConfigError


@dataclass(frozen=True)
class OhmicIV:
    """A linear cell: ``I = G·V``."""

    linear = True

    def current(self, g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
        """Cell current in A, elementwise (shapes broadcast)."""
        return g_S * v_V

    def didv(self, g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
        """Differential conductance in S, elementwise."""
        return np.broadcast_to(g_S, np.broadcast_shapes(np.shape(g_S), np.shape(v_V))).copy()


#: Beyond ``|V| = SINH_ARG_MAX·v_nl`` the sinh law continues as its tangent line, so
#: Newton's trial points far outside any physical read neither overflow nor swamp the
#: wires in the Jacobian (``sinh(40)`` is 1.2e17: a cell of 1e-4 S would pass 1e11 A at
#: v_nl = 0.05 V; below it the law is exact).
SINH_ARG_MAX = 40.0


@dataclass(frozen=True)
class SinhIV:
    """A selector-like nonlinear cell: ``I = G·v_nl·sinh(V / v_nl)``.

    For ``|V| > SINH_ARG_MAX·v_nl`` (40·v_nl) the law is continued linearly with
    the slope it has there (``C¹``, monotone), so that Newton iterations never
    overflow; currents of that size (``sinh(40) ≈ 1.2e17`` times ``G·v_nl``) are
    not physical, and the netlist's B-source keeps the plain sinh.

    Attributes
    ----------
    v_nl_V
        Voltage scale of the nonlinearity, V, > 0; for ``|V| << v_nl`` the cell
        is ohmic with conductance ``G``.
    """

    v_nl_V: float
    linear = False

    def __post_init__(self) -> None:
        if not np.isfinite(self.v_nl_V) or self.v_nl_V <= 0:
            raise ConfigError(f"must be > 0 V (got {self.v_nl_V!r})", field="read.v_nl_V")

    def current(self, g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
        """Cell current in A, elementwise."""
        x = np.asarray(v_V, float) / self.v_nl_V
        xc = np.clip(x, -SINH_ARG_MAX, SINH_ARG_MAX)
        return g_S * self.v_nl_V * (np.sinh(xc) + np.cosh(xc) * (x - xc))

    def didv(self, g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
        """Differential conductance in S, elementwise."""
        x = np.clip(np.asarray(v_V, float) / self.v_nl_V, -SINH_ARG_MAX, SINH_ARG_MAX)
        return g_S * np.cosh(x)


@dataclass(frozen=True)
class SeriesIV:
    """A cell law in series with a linear access resistance (1T1R, transistor on).

    The element current ``I`` for a voltage ``V`` across the series pair solves
    ``V = I·r_on + v_cell(I)``; it is found by a vectorised scalar Newton
    iteration (monotone, so it always converges) to machine precision.

    Attributes
    ----------
    cell
        The cell's own law.
    r_on_ohm
        The access on-resistance, ohm, >= 0.
    """

    cell: OhmicIV | SinhIV
    r_on_ohm: float

    @property
    def linear(self) -> bool:  # noqa: D401
        """Whether the pair is linear."""
        return bool(self.cell.linear)

    def cell_voltage(self, g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
        """Voltage across the cell itself (V) when ``v_V`` is across the pair."""
        if self.r_on_ohm == 0:
            return np.asarray(v_V, dtype=float).copy()
        g_S, v_V = np.broadcast_arrays(np.asarray(g_S, float), np.asarray(v_V, float))
        if self.cell.linear:
            return v_V / (1.0 + g_S * self.r_on_ohm)
        u = v_V / (1.0 + g_S * self.r_on_ohm)  # the ohmic split as the start
        for _ in range(200):
            f = u + self.r_on_ohm * self.cell.current(g_S, u) - v_V
            fp = 1.0 + self.r_on_ohm * self.cell.didv(g_S, u)
            step = f / fp
            # a monotone convex-concave function: keep the iterate between 0 and v
            u_new = u - step
            u_new = np.where(np.abs(u_new) > np.abs(v_V), 0.5 * (u + v_V), u_new)
            done = np.abs(u_new - u) <= 1e-15 * np.maximum(np.abs(v_V), 1e-300)
            u = u_new
            if np.all(done):
                break
        return u

    def current(self, g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
        """Current through the pair in A, elementwise."""
        return self.cell.current(g_S, self.cell_voltage(g_S, v_V))

    def didv(self, g_S: np.ndarray, v_V: np.ndarray) -> np.ndarray:
        """Differential conductance of the pair in S, elementwise."""
        gd = self.cell.didv(g_S, self.cell_voltage(g_S, v_V))
        return gd / (1.0 + gd * self.r_on_ohm)


def iv_from_card(card) -> OhmicIV | SinhIV:
    """The read law of a device card (``card.read.iv`` is ``"ohmic"`` or ``"sinh"``).

    The array layer uses the card's nominal ``read.v_nl_V`` for every cell; a
    device-to-device spread of ``read.v_nl_V`` in a ``CellArray`` is not carried
    into array reads or netlists (the cells' conductances are).

    Parameters
    ----------
    card
        A loaded :class:`~xbar.devices.Card`.

    Returns
    -------
    OhmicIV or SinhIV
        The law.
    """
    read = getattr(card, "read", None)
    kind = getattr(read, "iv", "ohmic") if read is not None else "ohmic"
    if kind == "ohmic":
        return OhmicIV()
    if kind == "sinh":
        return SinhIV(float(read.v_nl_V))
    raise ConfigError(f"unknown read law {kind!r}; expected 'ohmic' or 'sinh'", field="read.iv")

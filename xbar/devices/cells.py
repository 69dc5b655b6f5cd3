"""A whole array of device cells, advanced as NumPy arrays.

:class:`CellArray` is the one interface every device model is driven through:

* :meth:`CellArray.relax` -- let time pass under a condition (gas, gate rest);
* :meth:`CellArray.apply_pulses` -- programming pulses, with count, polarity,
  amplitude and width each an array broadcastable to the cells;
* :meth:`CellArray.conductance` -- the conductance the cells present;
* :meth:`CellArray.current` -- the current at a read voltage (ohmic or the
  card's sinh I-V), with read noise.

The physics lives in pure kernels (:mod:`xbar.devices.sno`, ``rram``, ``spin``)
over a struct-of-arrays state; the variability of
:mod:`xbar.devices.variability` is applied the same way for every model.  All
randomness comes from the one :class:`numpy.random.Generator` given at creation.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from xbar.devices import rram, sno, spin, variability
from xbar.devices.cards import Card, load_card, parameter_table
from xbar.devices.model import PulseStep, check_pulses
from xbar.errors import CardError, InputError

KERNELS: dict[str, ModuleType] = {"sno": sno, "rram": rram, "spin": spin}


class CellArray:
    """State of an array of cells of one card (any shape).

    Build with :meth:`create`.  Device-to-device parameters and stuck-at faults
    are drawn once there; cycle-to-cycle and read noise at each pulse and read.

    Parameters
    ----------
    card
        The device card.
    shape
        The array's shape.
    params
        The cells' parameters by card path (scalars, or arrays of ``shape`` where spread).
    state
        The cells' state by name (arrays of ``shape``).
    stuck_on, stuck_off
        bool arrays of ``shape``: cells stuck at the highest or lowest conductance.
    streams
        The random streams (:class:`xbar.devices.variability.Streams`).
    """

    def __init__(
        self,
        card: Card,
        shape: tuple[int, ...],
        params: dict,
        state: dict[str, np.ndarray],
        stuck_on: np.ndarray,
        stuck_off: np.ndarray,
        streams: variability.Streams,
    ) -> None:
        self.card = card
        self.shape = shape
        self.params = params
        self.state = state
        self.stuck_on = stuck_on
        self.stuck_off = stuck_off
        self.t_since_pulse_s = np.zeros(shape)
        self.streams = streams
        self._kernel = KERNELS[card.model]
        g_lo, g_hi = self._kernel.window(card, parameter_table(card))
        self._nominal_window_S = (float(g_lo), float(g_hi))

    @classmethod
    def create(
        cls,
        card: Card | str,
        shape: int | tuple[int, ...] = (),
        *,
        rng: np.random.Generator | int | None = None,
    ) -> CellArray:
        """Build an array of cells of ``card``.

        Parameters
        ----------
        card
            A :class:`Card`, or a shipped card's name or a path (loaded with ``load_card``).
        shape
            Shape of the array, e.g. ``(rows, cols)``; ``()`` is one cell.
        rng
            Generator (or seed) for every random draw of these cells.

        Examples
        --------
        >>> cells = CellArray.create("rram", (2, 3), rng=0)
        >>> cells.conductance().shape
        (2, 3)
        """
        if not isinstance(card, Card):
            card = load_card(card)
        shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
        streams = variability.Streams.from_generator(np.random.default_rng(rng))
        params = variability.sample_parameters(card, shape, streams=streams)
        _check_sampled_window(card, params)
        kernel = KERNELS[card.model]
        state = kernel.init_state(card, params, shape)
        stuck_on, stuck_off = variability.sample_faults(card, shape, rng=streams.faults)
        return cls(card, shape, params, state, stuck_on, stuck_off, streams)

    # ------------------------------------------------------------------ properties

    @property
    def size(self) -> int:
        """Number of cells."""
        return int(np.prod(self.shape, dtype=int))

    @property
    def window_S(self) -> tuple[np.ndarray | float, np.ndarray | float]:
        """Per-cell ``(g_min_S, g_max_S)`` (scalars unless the window is spread)."""
        return self._kernel.window(self.card, self.params)

    @property
    def g_min_S(self) -> float:
        """The card's nominal lowest conductance."""
        return self._nominal_window_S[0]

    @property
    def g_max_S(self) -> float:
        """The card's nominal highest conductance."""
        return self._nominal_window_S[1]

    @property
    def levels(self) -> int:
        """Number of distinguishable conductance levels (0 = continuous)."""
        return self.card.variability.levels

    @property
    def conditions(self) -> tuple[str, ...]:
        """Conditions :meth:`relax` accepts."""
        return self._kernel.conditions(self.card)

    # ------------------------------------------------------------------ dynamics

    def relax(self, dt_s: float, condition: str | None = None) -> None:
        """Let ``dt_s`` seconds pass under ``condition``.

        Parameters
        ----------
        dt_s
            Duration, s (>= 0).
        condition
            One of :attr:`conditions`; ``None`` is the card's rest condition
            (``sno.rest_condition``, or ``"rest"`` for non-volatile cells).

        Raises
        ------
        InputError
            For a negative duration or a condition the card does not define.
        """
        if not np.isfinite(dt_s) or dt_s < 0:
            raise InputError(f"must be a finite duration >= 0 s (got {dt_s!r})", field="dt_s")
        condition = self._check_condition(condition)
        self.state = self._kernel.relax(self.card, self.params, self.state, dt_s, condition)
        self.t_since_pulse_s = self.t_since_pulse_s + dt_s

    def relaxed_state(self, state: dict, dt_s, condition: str) -> dict[str, np.ndarray]:
        """States ``state`` (arrays broadcastable against this array's shape) after ``dt_s``
        (broadcastable against them) under ``condition`` (checked by the caller), in closed
        form; this array's own state is left as it is."""
        return self._kernel.relax(self.card, self.params, state, dt_s, condition)

    def present_after(self, state: dict, t_since_pulse_s, dt_s, condition: str) -> np.ndarray:
        """The conductances states ``state`` (this array's cells in other states: arrays
        broadcastable against its shape, e.g. ``(k, *shape)``) present after ``dt_s`` (any
        shape broadcastable against them) under ``condition`` (checked by the caller), with
        ``t_since_pulse_s`` since their last pulse; the kinetics in closed form."""
        new = self.relaxed_state(state, dt_s, condition)
        shape = np.broadcast_shapes(np.shape(dt_s), *(np.shape(v) for v in state.values()))
        g = np.broadcast_to(self._kernel.conductance(self.card, self.params, new), shape)
        g_min, g_max = self.window_S
        return variability.present(
            self.card,
            g,
            g_min_S=g_min,
            g_max_S=g_max,
            t_since_pulse_s=t_since_pulse_s + dt_s,
            stuck_on=self.stuck_on,
            stuck_off=self.stuck_off,
        )

    def _check_condition(self, condition: str | None) -> str:
        """``condition``, or the rest condition for ``None``; refused if the card lacks it."""
        if condition is None:
            condition = self._rest_condition()
        if condition not in self.conditions:
            raise CardError(
                f"condition {condition!r} is not defined by this card "
                f"(defined: {', '.join(self.conditions)})",
                source=self.card.source or self.card.name,
            )
        return condition

    def _rest_condition(self) -> str:
        if self.card.model == "sno":
            if not self.card.sno.rest_condition:
                raise CardError(
                    "names no rest condition: pass a condition or set sno.rest_condition",
                    source=self.card.source or self.card.name,
                    field="sno.rest_condition",
                )
            return self.card.sno.rest_condition
        return "rest"

    def apply_pulses(
        self,
        count,
        polarity,
        amplitude_V=None,
        width_s=None,
    ) -> None:
        """Apply programming pulses, each argument broadcastable to the cells.

        Parameters
        ----------
        count
            Non-negative integer number of pulses per cell.
        polarity
            ``+1`` potentiates (conductance up), ``-1`` depresses.
        amplitude_V, width_s
            Pulse amplitude (magnitude, V) and width (s); ``None`` takes the card's
            ``[pulse]`` defaults.

        Notes
        -----
        The pulses are applied one at a time across all cells at once (a loop over
        the pulse index, never over cells), so state dependence and per-pulse
        cycle noise are exact.  Stuck cells do not change.
        """
        self.require_pulses()
        count = _as_cells(count, self.shape, "count")
        if not np.all(np.isfinite(count)) or np.any(count < 0) or np.any(count != np.round(count)):
            raise InputError("must be non-negative integers", field="count")
        polarity = _as_cells(polarity, self.shape, "polarity")
        if not np.all(np.isin(polarity, (-1, 0, 1))):
            raise InputError("must be +1 (potentiate), -1 (depress) or 0", field="polarity")
        amplitude_V = self._pulse_default(amplitude_V, "amplitude_V")
        width_s = self._pulse_default(width_s, "width_s")
        count = count.astype(np.int64)
        pulsed = (count > 0) & (polarity != 0)
        frozen = self.stuck_on | self.stuck_off
        n_max = int(count.max(initial=0))
        for k in range(n_max):
            active = (count > k) & (polarity != 0) & ~frozen
            noise = variability.pulse_noise(self.card, self.shape, rng=self.streams.cycle)
            step = PulseStep(active, polarity, amplitude_V, width_s, noise, self.streams.switching)
            self.state = self._kernel.pulse(self.card, self.params, self.state, step)
        self.t_since_pulse_s = np.where(pulsed, 0.0, self.t_since_pulse_s)

    def require_pulses(self) -> None:
        """Raise :class:`CardError` unless the card describes pulse-driven operation."""
        check_pulses(self._kernel, self.card)

    def _pulse_default(self, value, name: str) -> np.ndarray:
        if value is None:
            if self.card.pulse is None:
                raise CardError(
                    f"has no [pulse] table: pass {name} explicitly or add pulse.{name}",
                    source=self.card.source or self.card.name,
                    field="pulse",
                )
            value = getattr(self.card.pulse, name)
        arr = _as_cells(value, self.shape, name)
        if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise InputError("must be finite and > 0", field=name)
        return arr

    # ------------------------------------------------------------------ reading

    def conductance(self) -> np.ndarray:
        """Noise-free conductance the cells present (levels, drift, faults applied), S."""
        g_min, g_max = self.window_S
        g = self._kernel.conductance(self.card, self.params, self.state)
        return variability.present(
            self.card,
            g,
            g_min_S=g_min,
            g_max_S=g_max,
            t_since_pulse_s=self.t_since_pulse_s,
            stuck_on=self.stuck_on,
            stuck_off=self.stuck_off,
        )

    def read_conductance(self) -> np.ndarray:
        """One read of the conductances, with the card's read noise, S."""
        return variability.read_noise(self.card, self.conductance(), rng=self.streams.read)

    def current(self, v_V, g_S: np.ndarray | None = None) -> np.ndarray:
        """Cell current at voltage ``v_V`` (broadcast to the cells), A.

        Parameters
        ----------
        v_V
            Voltage across each cell.
        g_S
            Conductances to use (e.g. one noisy snapshot from :meth:`read_conductance`
            kept fixed through a Newton solve); ``None`` draws a new read.

        Notes
        -----
        For a consistent nonlinear solve take one ``g = read_conductance()`` and
        pass it to both :meth:`current` and :meth:`didv`.
        """
        g = self.read_conductance() if g_S is None else g_S
        v = np.asarray(v_V, dtype=float)
        if self.card.read.iv == "ohmic":
            return g * v
        v_nl = self.params["read.v_nl_V"]
        return g * v_nl * np.sinh(v / v_nl)

    def didv(self, v_V, g_S: np.ndarray | None = None) -> np.ndarray:
        """Differential conductance ``dI/dV`` at ``v_V``, S (for Newton iterations).

        ``g_S`` as in :meth:`current`; ``None`` uses the noise-free conductance.
        """
        g = self.conductance() if g_S is None else g_S
        v = np.asarray(v_V, dtype=float)
        if self.card.read.iv == "ohmic":
            return np.broadcast_to(g, np.broadcast_shapes(np.shape(g), v.shape)).copy()
        return g * np.cosh(v / self.params["read.v_nl_V"])

    def copy(self) -> CellArray:
        """An independent copy (state, parameters, faults; the random streams are shared)."""
        out = CellArray(
            self.card,
            self.shape,
            dict(self.params),
            {k: v.copy() for k, v in self.state.items()},
            self.stuck_on.copy(),
            self.stuck_off.copy(),
            self.streams,
        )
        out.t_since_pulse_s = self.t_since_pulse_s.copy()
        return out


def _as_cells(value, shape: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    try:
        return np.broadcast_to(arr, shape)
    except ValueError:
        raise InputError(
            f"has shape {arr.shape}, which does not broadcast to the cells' shape {shape}",
            field=name,
        ) from None


def _check_sampled_window(card: Card, params: dict) -> None:
    g_min, g_max = KERNELS[card.model].window(card, params)
    bad = np.asarray((g_min >= g_max) | (g_min <= 0))
    if bad.any():
        raise CardError(
            f"device-to-device spread is too large: {int(bad.sum())} cell(s) get an empty or "
            "non-positive conductance window (need 0 < g_min < g_max); reduce the sigma",
            source=card.source or card.name,
            field="variability.spread",
        )

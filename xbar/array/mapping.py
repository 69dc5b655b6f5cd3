"""Explicit, invertible maps between weights and conductances, and DAC/ADC models.

Weights ``W[i, j]`` (input ``i`` -> output ``j``) become conductances within a
device window ``[g_min_S, g_max_S]``, optionally snapped to ``levels`` equally
spaced values.  Two schemes:

* :class:`DifferentialMapping` — each weight is a pair of cells,
  ``w ∝ G+ − G−``; the array has ``2·cols`` columns (``G+`` columns first, then
  ``G−``), and the output of column j is ``I+_j − I−_j``.
* :class:`ReferenceMapping` — one cell per weight plus one reference column at
  the window's midpoint (with levels: the level nearest it); the output of
  column j is ``I_j − I_ref``.

Both are linear: ``to_conductance`` then ``to_weight`` returns the weights
(clipped to ``[-w_max, w_max]``, and rounded to the levels when there are levels),
and ``output_weighted(I)`` turns the array's column currents into ``V @ W``
units: for an ideal read ``output_weighted(V @ G) == V @ W`` exactly up to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xbar.devices.variability import quantize
from xbar.errors import ConfigError, DataError

__all__ = ["ADC", "DAC", "DifferentialMapping", "ReferenceMapping", "quantize"]


def _check_window(g_min_S: float, g_max_S: float, levels: int, w_max: float) -> None:
    """Validate a mapping's conductance window, level count and weight range."""
    if not (np.isfinite(g_min_S) and np.isfinite(g_max_S)) or g_min_S < 0 or g_max_S <= g_min_S:
        raise ConfigError(
            "conductance window must satisfy 0 <= g_min_S < g_max_S "
            f"(got {g_min_S!r}, {g_max_S!r})",
            field="g_min_S",
        )
    if (
        isinstance(levels, bool)
        or not isinstance(levels, (int, np.integer))
        or levels < 0
        or levels == 1
    ):
        raise ConfigError(
            f"must be 0 (continuous) or an integer >= 2 (got {levels!r})", field="levels"
        )
    if not np.isfinite(w_max) or w_max <= 0:
        raise ConfigError(f"must be > 0 (got {w_max!r})", field="w_max")


def _check_weights(w: np.ndarray) -> np.ndarray:
    w = np.asarray(w, dtype=float)
    if w.ndim != 2:
        raise DataError(
            f"weights must be a 2-D (inputs, outputs) array (got shape {w.shape})", field="w"
        )
    if not np.isfinite(w).all():
        raise DataError("weights must be finite", field="w")
    return w


@dataclass(frozen=True)
class _WeightWindow:
    """The fields, checks and ``from_cells`` both weight mappings share."""

    g_min_S: float
    g_max_S: float
    w_max: float = 1.0
    levels: int = 0

    def __post_init__(self) -> None:
        _check_window(self.g_min_S, self.g_max_S, self.levels, self.w_max)

    @classmethod
    def from_cells(cls, cells, *, w_max: float = 1.0):
        """The mapping for a device array (``xbar.devices.CellArray``) or anything with
        ``g_min_S``, ``g_max_S`` and ``levels``: the card's window and levels."""
        return cls(
            float(cells.g_min_S), float(cells.g_max_S), w_max=w_max, levels=int(cells.levels or 0)
        )


@dataclass(frozen=True)
class DifferentialMapping(_WeightWindow):
    """Weight ``w`` as a differential pair ``G+ − G−`` within a window.

    ``G± = g_min + max(±w, 0)·(g_max − g_min)/w_max`` so that
    ``w = (G+ − G−)·w_max/(g_max − g_min)``; one cell of each pair sits at ``g_min``.

    Attributes
    ----------
    g_min_S, g_max_S
        The cells' conductance window, S.
    w_max
        The weight magnitude mapped to a full-window difference, > 0.
    levels
        Conductance levels of a cell, 0 for continuous.
    """

    @property
    def scale_S(self) -> float:
        """Conductance per unit weight, S."""
        return (self.g_max_S - self.g_min_S) / self.w_max

    def to_conductance(self, w: np.ndarray) -> np.ndarray:
        """``(rows, cols)`` weights -> ``(rows, 2·cols)`` conductances ``[G+ | G−]``, S."""
        w = np.clip(_check_weights(w), -self.w_max, self.w_max)
        gp = self.g_min_S + np.maximum(w, 0.0) * self.scale_S
        gm = self.g_min_S + np.maximum(-w, 0.0) * self.scale_S
        g = np.concatenate([gp, gm], axis=1)
        return quantize(g, self.g_min_S, self.g_max_S, self.levels)

    def to_weight(self, g_S: np.ndarray) -> np.ndarray:
        """``(rows, 2·cols)`` conductances -> ``(rows, cols)`` weights."""
        g = np.asarray(g_S, float)
        if g.ndim != 2 or g.shape[1] % 2:
            raise DataError(
                f"expected (rows, 2*cols) conductances (got shape {g.shape})", field="g_S"
            )
        c = g.shape[1] // 2
        return (g[:, :c] - g[:, c:]) / self.scale_S

    def output_weighted(self, i_A: np.ndarray) -> np.ndarray:
        """Column currents ``(..., 2·cols)`` -> weighted sums ``(..., cols)``, V·weight."""
        i = np.asarray(i_A, float)
        c = i.shape[-1] // 2
        return (i[..., :c] - i[..., c:]) / self.scale_S


@dataclass(frozen=True)
class ReferenceMapping(_WeightWindow):
    """Weight ``w`` as one cell against a reference column at the window midpoint.

    ``G = g_ref + w·scale``; the array has ``cols + 1`` columns, the last one
    the reference (every cell at ``g_ref``), and the output is ``I_j − I_ref``.
    Continuous cells: ``g_ref`` is the window midpoint and
    ``scale = (g_max − g_min)/(2·w_max)``.  With ``levels``, ``g_ref`` is the
    level nearest the midpoint (the lower of the two middle levels when
    ``levels`` is even) and ``scale = min(g_max − g_ref, g_ref − g_min)/w_max``,
    so ``±w_max`` map onto levels and round-trip; an even count then leaves the
    top level unused.  ``levels = 2`` cannot hold a signed weight against a
    level reference and is refused.

    Attributes
    ----------
    g_min_S, g_max_S, w_max, levels
        As :class:`DifferentialMapping`.
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.levels == 2:
            raise ConfigError(
                "a reference mapping needs levels = 0 or >= 3: with 2 levels the reference "
                "sits on g_min or g_max and no signed weight fits (got 2); "
                "use DifferentialMapping",
                field="levels",
            )

    @property
    def scale_S(self) -> float:
        """Conductance per unit weight, S."""
        g_ref = self.g_ref_S
        return min(self.g_max_S - g_ref, g_ref - self.g_min_S) / self.w_max

    @property
    def g_ref_S(self) -> float:
        """Conductance of the reference cells, S: the window midpoint, or with levels the
        level nearest it (the lower middle level for an even count)."""
        if not self.levels:
            return 0.5 * (self.g_min_S + self.g_max_S)
        step = (self.g_max_S - self.g_min_S) / (self.levels - 1)
        return self.g_min_S + ((self.levels - 1) // 2) * step

    def to_conductance(self, w: np.ndarray) -> np.ndarray:
        """``(rows, cols)`` weights -> ``(rows, cols + 1)`` conductances, reference last, S."""
        w = np.clip(_check_weights(w), -self.w_max, self.w_max)
        g = self.g_ref_S + w * self.scale_S
        g = quantize(g, self.g_min_S, self.g_max_S, self.levels)
        ref = np.full((w.shape[0], 1), self.g_ref_S)
        return np.concatenate([g, ref], axis=1)

    def to_weight(self, g_S: np.ndarray) -> np.ndarray:
        """``(rows, cols + 1)`` conductances -> ``(rows, cols)`` weights."""
        g = np.asarray(g_S, float)
        if g.ndim != 2 or g.shape[1] < 2:
            raise DataError(
                f"expected (rows, cols + 1) conductances (got shape {g.shape})", field="g_S"
            )
        return (g[:, :-1] - g[:, -1:]) / self.scale_S

    def output_weighted(self, i_A: np.ndarray) -> np.ndarray:
        """Column currents ``(..., cols + 1)`` -> weighted sums ``(..., cols)``."""
        i = np.asarray(i_A, float)
        return (i[..., :-1] - i[..., -1:]) / self.scale_S


@dataclass(frozen=True)
class DAC:
    """Digital-to-analogue converter driving the word lines.

    A code ``k`` in ``[0, 2**bits − 1]`` gives ``v_min_V + k·LSB``; ``to_voltage``
    of a real input in ``[0, 1]`` rounds to the nearest code.

    Attributes
    ----------
    bits
        Resolution, 1..32.
    v_min_V, v_max_V
        Output range, V.
    """

    bits: int = 8
    v_min_V: float = 0.0
    v_max_V: float = 0.2

    def __post_init__(self) -> None:
        _check_converter("dac", self.bits, "v_min_V", self.v_min_V, "v_max_V", self.v_max_V)

    @property
    def lsb_V(self) -> float:
        """Voltage of one code step, V."""
        return (self.v_max_V - self.v_min_V) / (2**self.bits - 1)

    def code(self, x: np.ndarray) -> np.ndarray:
        """Inputs in ``[0, 1]`` (clipped) -> integer codes."""
        x = np.clip(np.asarray(x, float), 0.0, 1.0)
        return np.round(x * (2**self.bits - 1)).astype(np.int64)

    def voltage(self, code: np.ndarray) -> np.ndarray:
        """Integer codes -> word-line voltages, V."""
        return self.v_min_V + np.asarray(code, float) * self.lsb_V

    def to_voltage(self, x: np.ndarray) -> np.ndarray:
        """Inputs in ``[0, 1]`` -> quantised voltages, V."""
        return self.voltage(self.code(x))

    def to_input(self, v_V: np.ndarray) -> np.ndarray:
        """Voltages -> inputs in ``[0, 1]`` (inverse of :meth:`to_voltage` on codes)."""
        return (np.asarray(v_V, float) - self.v_min_V) / (self.v_max_V - self.v_min_V)


def _check_converter(kind: str, bits, lo_name: str, lo, hi_name: str, hi) -> None:
    """Validate a converter's resolution and range (shared by :class:`DAC` and :class:`ADC`)."""
    if isinstance(bits, bool) or not isinstance(bits, (int, np.integer)) or not 1 <= bits <= 32:
        raise ConfigError(f"must be an integer in 1..32 (got {bits!r})", field=f"{kind}.bits")
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        raise ConfigError(
            f"needs {lo_name} < {hi_name} (got {lo!r}, {hi!r})", field=f"{kind}.{hi_name}"
        )


@dataclass(frozen=True)
class ADC:
    """Analogue-to-digital converter on the sense amplifiers' outputs.

    A current ``I`` becomes the code ``round((I − i_min)/LSB)`` clipped to
    ``[0, 2**bits − 1]``; optional Gaussian input-referred noise of
    ``noise_A`` (A, standard deviation) is added first from ``rng``.

    Attributes
    ----------
    bits
        Resolution, 1..32.
    i_min_A, i_max_A
        Input range, A.
    noise_A
        Input-referred noise, A, >= 0.
    """

    bits: int = 8
    i_min_A: float = 0.0
    i_max_A: float = 1e-4
    noise_A: float = 0.0

    def __post_init__(self) -> None:
        _check_converter("adc", self.bits, "i_min_A", self.i_min_A, "i_max_A", self.i_max_A)
        if not np.isfinite(self.noise_A) or self.noise_A < 0:
            raise ConfigError(f"must be >= 0 A (got {self.noise_A!r})", field="adc.noise_A")

    @property
    def lsb_A(self) -> float:
        """Current of one code step, A."""
        return (self.i_max_A - self.i_min_A) / (2**self.bits - 1)

    def convert(self, i_A: np.ndarray, *, rng=None) -> np.ndarray:
        """Currents -> integer codes.

        Parameters
        ----------
        i_A
            Currents, A, any shape.
        rng
            Seed or ``numpy.random.Generator`` of the noise; required (keyword-only)
            when ``noise_A > 0``, ignored otherwise.

        Raises
        ------
        ConfigError
            When ``noise_A > 0`` and no ``rng`` is given (a hidden global or fresh
            stream would make reads irreproducible).
        """
        i = np.asarray(i_A, float)
        if self.noise_A > 0:
            if rng is None:
                raise ConfigError(
                    f"ADC.convert needs an explicit rng= (seed or Generator) when noise_A > 0 "
                    f"(noise_A={self.noise_A!r})",
                    field="adc.noise_A",
                )
            i = i + np.random.default_rng(rng).normal(0.0, self.noise_A, i.shape)
        k = np.round((i - self.i_min_A) / self.lsb_A)
        return np.clip(k, 0, 2**self.bits - 1).astype(np.int64)

    def to_current(self, code: np.ndarray) -> np.ndarray:
        """Codes -> the currents they stand for, A."""
        return self.i_min_A + np.asarray(code, float) * self.lsb_A

"""Device model cards: TOML on disk, frozen dataclasses in memory.

:func:`load_card` is the only way in.  It accepts a shipped card's name
(``"sno_gas"``) or a path, parses the TOML, validates every field (type,
range, unknown keys, cross-field rules) and returns a :class:`Card`.  Any
problem raises :class:`xbar.errors.CardError` naming the file, the field path
and the allowed range, before any simulation starts.

A card has these tables::

    [card]          name, model ("sno", "rram" or "spin"), description; a card that
                    ``xbar device derive`` wrote: derived_from, time_scale, and
                    [card.assumptions] (what its source could not give, with reasons)
    [sno] | [rram] | [spin]   the physics of that model (exactly one)
    [read]          read voltage and I-V law
    [pulse]         default programming pulse (amplitude, width)
    [variability]   device-to-device spread, cycle noise, read noise, levels,
                    stuck-at faults, drift
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from xbar.devices.cardmodels import (  # noqa: F401  (re-exported: the cards' model tables)
    RramParams,
    SnoCondition,
    SnoGate,
    SnoParams,
    SpinParams,
)
from xbar.errors import CardError
from xbar.ranges import MAX_VOLTAGE_V
from xbar.resources import device_models_dir
from xbar.schema import build, closest, field_rule, numeric_paths, spec
from xbar.schemadoc import documented

MODELS = ("sno", "rram", "spin")


@dataclass(frozen=True)
class Assumptions:
    """What a derived card assumes where its source card's data say nothing (each with its
    reason), written by ``xbar device derive``."""

    retention: str = field(default="", metadata=spec("Retention while the gate floats."))
    pulse_width: str = field(default="", metadata=spec("The programming pulse's width."))
    amplitude_law: str = field(default="", metadata=spec("How the rates depend on amplitude."))
    conductance: str = field(default="", metadata=spec("The cell's conductance scale."))


@dataclass(frozen=True)
class CardInfo:
    """Identification of a card."""

    name: str = field(metadata=spec("Short name of the card, e.g. 'sno_gas'."))
    model: str = field(metadata=spec("Device model the card parametrises.", choices=MODELS))
    description: str = field(default="", metadata=spec("One line shown by `xbar devices`."))
    derived_from: str = field(
        default="",
        metadata=spec("The card this one was derived from by `xbar device derive` ('' = none)."),
    )
    time_scale: float = field(
        default=1.0,
        metadata=spec(
            "Time compression F of a derived card: its rates are the source's divided by F "
            "(1 = not compressed).",
            lo=0,
            lo_open=True,
        ),
    )
    assumptions: Assumptions | None = field(
        default=None, metadata=spec("What a derived card assumes, with the reasons.")
    )


# --------------------------------------------------------------------------- common


@dataclass(frozen=True)
class ReadSpec:
    """How the cell is read.

    ``iv = "ohmic"``: ``I = G V``.  ``iv = "sinh"``: ``I = G v_nl_V sinh(V / v_nl_V)``,
    ohmic for ``|V| << v_nl_V`` and super-linear above (sneak-path studies).
    """

    v_read_V: float = field(
        default=0.1, metadata=spec("Read voltage.", unit="V", lo=0, lo_open=True)
    )
    iv: str = field(default="ohmic", metadata=spec("I-V law.", choices=("ohmic", "sinh")))
    v_nl_V: float = field(
        default=0.25,
        metadata=spec("Nonlinearity voltage of the sinh law.", unit="V", lo=0, lo_open=True),
    )


@dataclass(frozen=True)
class PulseDefaults:
    """Default programming pulse."""

    amplitude_V: float = field(
        metadata=spec("Pulse amplitude.", unit="V", lo=0, lo_open=True, hi=MAX_VOLTAGE_V)
    )
    width_s: float = field(metadata=spec("Pulse width.", unit="s", lo=0, lo_open=True))


@dataclass(frozen=True)
class Spread:
    """Device-to-device spread of one parameter (``sigma`` relative to the nominal).

    ``normal``: ``p (1 + sigma z)``; ``lognormal``: ``p exp(sigma z)``;
    ``uniform``: ``p (1 + sigma u)``, ``u`` uniform with unit variance.
    Values are clipped into the parameter's allowed range.
    """

    sigma: float = field(metadata=spec("Relative spread.", lo=0))
    distribution: str = field(
        default="normal", metadata=spec("Distribution.", choices=("normal", "lognormal", "uniform"))
    )


@dataclass(frozen=True)
class Variability:
    """Non-idealities, all off by default.

    ``spread`` keys are dotted paths of numeric card fields, e.g.
    ``"sno.conditions.h2.k_fast_per_s"`` or ``"rram.g_max_S"``.
    """

    spread: dict[str, Spread] = field(
        default_factory=dict, metadata=spec("Device-to-device spread per parameter path.")
    )
    cycle_noise: float = field(
        default=0.0, metadata=spec("Relative std of each pulse's state change.", lo=0)
    )
    read_noise: float = field(
        default=0.0, metadata=spec("Relative std of the conductance at each read.", lo=0)
    )
    levels: int = field(
        default=0, metadata=spec("Distinguishable conductance levels (0 = continuous).", lo=0)
    )
    stuck_on_fraction: float = field(
        default=0.0,
        metadata=spec("Fraction of cells stuck at the highest conductance.", lo=0, hi=1),
    )
    stuck_off_fraction: float = field(
        default=0.0, metadata=spec("Fraction of cells stuck at the lowest conductance.", lo=0, hi=1)
    )
    drift_nu: float = field(
        default=0.0, metadata=spec("Drift exponent: G (1 + t/t0)^-nu since the last pulse.", lo=0)
    )
    drift_t0_s: float = field(
        default=1.0, metadata=spec("Drift reference time.", unit="s", lo=0, lo_open=True)
    )


@documented
@dataclass(frozen=True)
class Card:
    """A validated device model card."""

    card: CardInfo = field(metadata=spec("Identification."))
    read: ReadSpec = field(default_factory=ReadSpec, metadata=spec("Read."))
    pulse: PulseDefaults | None = field(default=None, metadata=spec("Default pulse."))
    variability: Variability = field(default_factory=Variability, metadata=spec("Variability."))
    sno: SnoParams | None = field(default=None, metadata=spec("SNO kinetics."))
    rram: RramParams | None = field(default=None, metadata=spec("RRAM physics."))
    spin: SpinParams | None = field(default=None, metadata=spec("Spin-cell physics."))
    source: str = field(default="", init=False, compare=False)

    @property
    def name(self) -> str:
        """The card's name."""
        return self.card.name

    @property
    def model(self) -> str:
        """``"sno"``, ``"rram"`` or ``"spin"``."""
        return self.card.model

    @property
    def params(self) -> SnoParams | RramParams | SpinParams:
        """The model section (``card.sno``, ``card.rram`` or ``card.spin``)."""
        return getattr(self, self.card.model)


def shipped_cards() -> list[Path]:
    """Paths of the cards shipped in ``device_models/``, sorted by name.

    Returns
    -------
    list of pathlib.Path
        The card files.
    """
    return sorted(device_models_dir().glob("*.toml"))


def resolve_card_path(name_or_path: str | Path) -> Path:
    """Turn a shipped card's name or a path into a path.

    Raises
    ------
    CardError
        If neither a file of that path nor a shipped card of that name exists.
    """
    p = Path(name_or_path)
    if p.is_file():
        return p
    stem = p.name[:-5] if p.name.endswith(".toml") else p.name
    shipped = device_models_dir() / f"{stem}.toml"
    if not p.parent.parts and shipped.is_file():
        return shipped
    names = ", ".join(c.stem for c in shipped_cards())
    raise CardError(
        f"no card file {str(name_or_path)!r} and no shipped card of that name (shipped: {names})",
        source=str(name_or_path),
    )


def load_card(name_or_path: str | Path) -> Card:
    """Load and validate a device model card.

    Parameters
    ----------
    name_or_path
        A shipped card's name (``"sno_gas"``, ``"rram"``, ...) or a path to a TOML file.

    Returns
    -------
    Card
        The validated, frozen card.

    Raises
    ------
    CardError
        Naming the file, the field path and the allowed range, for any unknown,
        missing, mistyped or out-of-range field, or a TOML syntax error.

    Examples
    --------
    >>> load_card("rram").model
    'rram'
    """
    path = resolve_card_path(name_or_path)
    source = str(path)
    from xbar.tomlread import read_toml

    data = read_toml(path, error=CardError)
    return card_from_mapping(data, source=source)


def card_from_mapping(data: dict[str, Any], *, source: str = "<card>") -> Card:
    """Validate a parsed card table (as :func:`load_card` does after parsing)."""
    _hint_unquoted_spread_paths(data, source)
    card = build(Card, data, source=source)
    _check_cross_fields(card, source)
    object.__setattr__(card, "source", source)
    return card


def _hint_unquoted_spread_paths(data: dict[str, Any], source: str) -> None:
    variability = data.get("variability")
    spread = variability.get("spread") if isinstance(variability, dict) else None
    if not isinstance(spread, dict):
        return
    for key, value in spread.items():
        if key in MODELS + ("read",) and isinstance(value, dict) and "sigma" not in value:
            raise CardError(
                "looks like an unquoted parameter path: write the table header as "
                f'[variability.spread."{key}.<parameter>"], the path in quotes',
                source=source,
                field=f"variability.spread.{key}",
            )


def _check_cross_fields(card: Card, source: str) -> None:
    model = card.card.model
    present = [m for m in MODELS if getattr(card, m) is not None]
    if getattr(card, model) is None:
        raise CardError(f"is required for card.model = {model!r}", source=source, field=model)
    for other in present:
        if other != model:
            raise CardError(
                f"does not belong in a card with card.model = {model!r} (remove the table)",
                source=source,
                field=other,
            )
    v = card.variability
    if v.levels == 1:
        raise CardError(
            "must be 0 (continuous) or >= 2 (got 1)", source=source, field="variability.levels"
        )
    if v.stuck_on_fraction + v.stuck_off_fraction > 1:
        raise CardError(
            "stuck_on_fraction + stuck_off_fraction must be <= 1 "
            f"(got {v.stuck_on_fraction} + {v.stuck_off_fraction})",
            source=source,
            field="variability",
        )
    paths = parameter_table(card)
    for key in v.spread:
        if key in paths and not math.isfinite(paths[key]):
            raise CardError(
                f"cannot spread a parameter whose nominal value is {paths[key]}",
                source=source,
                field=f"variability.spread.{key}",
            )
        if key not in paths:
            raise CardError(
                f"names no numeric parameter of this card{closest(key, paths)}",
                source=source,
                field=f"variability.spread.{key}",
            )
    if model == "sno":
        _check_sno(card.sno, source)
    elif model == "rram":
        _check_rram(card.rram, source)
    else:
        _check_spin(card.spin, source)


def _check_sno(p: SnoParams, source: str) -> None:
    from xbar.devices.protocol import CONDITION_NAME

    if not p.conditions:
        raise CardError("must define at least one condition", source=source, field="sno.conditions")
    for name in p.conditions:
        if not CONDITION_NAME.match(name):
            raise CardError(
                "is not a usable condition name: letters, digits, '_' and '-', starting with a "
                "letter or '_' (protocols must be able to name it)",
                source=source,
                field=f"sno.conditions.{name}",
            )
    if p.amp_fast + p.amp_slow >= 1:
        raise CardError(
            f"amp_fast + amp_slow must be < 1 so the conductance stays positive "
            f"(got {p.amp_fast} + {p.amp_slow})",
            source=source,
            field="sno",
        )
    if p.stimulus not in p.conditions:
        raise CardError(
            f"must name a condition of sno.conditions ({', '.join(p.conditions)}); "
            f"got {p.stimulus!r}",
            source=source,
            field="sno.stimulus",
        )
    g = p.gate
    if g is not None:
        if bool(g.dope) != bool(g.undope):
            raise CardError(
                "name both the doping and the undoping condition, or neither (then k0_fast_per_s "
                "and k0_slow_per_s give the pulse law)",
                source=source,
                field="sno.gate.dope" if not g.dope else "sno.gate.undope",
            )
        for key in ("dope", "undope"):
            name = getattr(g, key)
            if name and name not in p.conditions:
                raise CardError(
                    f"must name a condition of sno.conditions ({', '.join(p.conditions)}); "
                    f"got {name!r}",
                    source=source,
                    field=f"sno.gate.{key}",
                )
        if not g.dope:
            for key in ("k0_fast_per_s", "k0_slow_per_s"):
                if not getattr(g, key) > 0:
                    raise CardError(
                        "must be > 0 when the gate names no dope/undope conditions",
                        source=source,
                        field=f"sno.gate.{key}",
                    )
    if p.rest_condition and p.rest_condition not in p.conditions:
        raise CardError(
            f"must be '' or a condition of sno.conditions ({', '.join(p.conditions)}); "
            f"got {p.rest_condition!r}",
            source=source,
            field="sno.rest_condition",
        )


def _require(ok: bool, message: str, source: str, field: str) -> None:
    """Raise :class:`CardError` with ``message`` at ``field`` unless ``ok``."""
    if not ok:
        raise CardError(message, source=source, field=field)


def _check_rram(p: RramParams, source: str) -> None:
    lo, hi = p.g_min_S, p.g_max_S
    _require(lo < hi, f"g_min_S must be < g_max_S (got {lo:g} >= {hi:g})", source, "rram.g_min_S")
    _require(
        not p.g_initial_S or lo <= p.g_initial_S <= hi,
        f"must be 0 or in [g_min_S, g_max_S] = [{lo:g}, {hi:g}] (got {p.g_initial_S:g})",
        source,
        "rram.g_initial_S",
    )


def _check_spin(p: SpinParams, source: str) -> None:
    lo, hi = p.g_ap_S, p.g_p_S
    _require(lo < hi, f"g_ap_S must be < g_p_S (got {lo:g} >= {hi:g})", source, "spin.g_ap_S")
    _require(
        p.mode != "binary" or p.positions == 2,
        f"must be 2 for mode = 'binary' (got {p.positions})",
        source,
        "spin.positions",
    )
    _require(
        p.initial_position < p.positions,
        f"must be in [0, positions - 1] = [0, {p.positions - 1}] (got {p.initial_position})",
        source,
        "spin.initial_position",
    )


def parameter_table(card: Card) -> dict[str, float]:
    """Every per-cell numeric parameter (model section and I-V law), by full dotted path.

    The read voltage is a property of the circuit, not of a cell, and is not listed.
    """
    out = numeric_paths(card.params, card.model)
    out.update(numeric_paths(card.read, "read"))
    out.pop("read.v_read_V", None)
    return out


def parameter_rule(card: Card, path: str):
    """The allowed range (and whether ``inf`` is allowed) of a numeric parameter path."""
    return field_rule(card, path)

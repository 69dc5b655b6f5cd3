"""A synapse card from a film card: the film's H2/air kinetics, time-compressed.

A film card (``sno_gas``, or one ``xbar device fit`` wrote from measurements) has two dopant
reservoirs with a doping condition (its ``stimulus``, H2) and an undoping one (its
``rest_condition``, air).  Electrolyte gating moves the same protons by a field instead of by
gas exchange, orders of magnitude faster (Supp. I).  :func:`derive_synapse` writes the
synapse that assumption gives:

* the same two reservoirs, amplitudes (``amp_fast``, ``amp_slow``) and targets;
* every rate divided by the time scale ``F`` (``t_synapse = F t_film``): condition ``dope``
  is the film's doping condition, ``undope`` its undoping one;
* a gate whose doping pulse (polarity -1) is ``dope`` for the pulse width and whose undoping
  pulse (+1) is ``undope`` (``[sno.gate] dope``, ``undope``): back-to-back pulses of width
  ``w`` are the film's exposure for ``w / F``, so a pulsed synapse habituates as the film does;
* what the film's data cannot say, written as ``[card.assumptions]`` with its reason: the
  retention while the gate floats (``hold``: the undoping kinetics slowed so that the fast
  reservoir's time constant is ``retention_s``), the pulse width, the amplitude law (the
  rates times ``exp((|V| - v_ref)/v_slope)``, ``v_ref`` the pulse amplitude) and the
  conductance scale (the film's amplitude ratio kept, its pristine conductance rescaled).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from xbar.devices.cards import Card, card_from_mapping
from xbar.errors import CardError, InputError
from xbar.schema import to_mapping

#: The derived card's conditions: doping pulses, undoping pulses, the gate floating.
DOPE, UNDOPE, HOLD = "dope", "undope", "hold"


@dataclasses.dataclass(frozen=True)
class SynapseAssumptions:
    """What a derived synapse assumes where the film says nothing.

    Attributes
    ----------
    width_s
        Programming pulse width, s.
    amplitude_V
        Programming pulse amplitude (the amplitude at which a pulse is exactly the film's
        exposure), V.
    v_slope_V
        Voltage of an e-fold change of the rates away from ``amplitude_V``, V.
    retention_s
        Time constant of the fast reservoir's loss while the gate floats, s.
    g_pristine_S
        The synapse's undoped conductance (``None``: the film's), S.
    """

    width_s: float = 1.0e-5
    amplitude_V: float = 1.0
    v_slope_V: float = 0.25
    retention_s: float = 36000.0
    g_pristine_S: float | None = None


def _positive(value: float, name: str) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise InputError(f"must be a finite number > 0 (got {value!r})", field=name)
    return float(value)


def _film_conditions(film: Card) -> tuple[str, str]:
    """The film's doping and undoping conditions, checked."""
    source = film.source or film.name
    if film.model != "sno" or film.sno is None:
        raise CardError(
            f"is {film.model!r}: only an SNO card has the two-reservoir kinetics a synapse is "
            "derived from",
            source=source,
            field="card.model",
        )
    s = film.sno
    dope, undope = s.stimulus, s.rest_condition
    if not undope:
        raise CardError(
            "names no undoping condition (the film's recovery, e.g. 'air'): a synapse needs "
            "both its doping (sno.stimulus) and its undoping kinetics",
            source=source,
            field="sno.rest_condition",
        )
    if dope == undope:
        raise CardError(
            f"is the stimulus {dope!r} too: the doping and undoping conditions must differ",
            source=source,
            field="sno.rest_condition",
        )
    d, u = s.conditions[dope], s.conditions[undope]
    dope_level = s.amp_fast * d.target_fast + s.amp_slow * d.target_slow
    undope_level = s.amp_fast * u.target_fast + s.amp_slow * u.target_slow
    if not dope_level > undope_level:
        raise CardError(
            f"condition {dope!r} (sno.stimulus) must dope more than {undope!r} (its targets "
            f"give a conductance drop of {dope_level:.3g} against {undope_level:.3g})",
            source=source,
            field="sno.stimulus",
        )
    return dope, undope


def derive_synapse(
    film: Card,
    time_scale: float,
    *,
    name: str = "sno_synapse",
    assumptions: SynapseAssumptions | None = None,
) -> Card:
    """The synapse card of ``film`` at time scale ``time_scale`` (module notes): the card of
    :func:`synapse_table`, whose arguments and errors it shares."""
    table = synapse_table(film, time_scale, name=name, assumptions=assumptions)
    return card_from_mapping(table, source=f"derived from {film.name}")


def synapse_table(
    film: Card,
    time_scale: float,
    *,
    name: str = "sno_synapse",
    assumptions: SynapseAssumptions | None = None,
) -> dict[str, Any]:
    """The synapse card of ``film`` at time scale ``time_scale`` as a TOML table (module
    notes; what ``xbar device derive`` writes).

    Parameters
    ----------
    film
        An SNO card with a doping (``sno.stimulus``) and an undoping (``sno.rest_condition``)
        condition.
    time_scale
        ``F`` > 0: a synapse second is ``1 / F`` film seconds; every rate is divided by ``F``.
    name
        The derived card's name.
    assumptions
        Pulse, retention and conductance choices (defaults :class:`SynapseAssumptions`).

    Returns
    -------
    dict
        The synapse card's tables (``[card] derived_from``, ``time_scale``,
        ``[card.assumptions]``; ``[variability]`` only as far as the film has any).

    Raises
    ------
    CardError
        ``film`` is not an SNO card with both conditions.
    InputError
        ``time_scale`` or an assumption is not a finite positive number.
    """
    f = _positive(time_scale, "--time-scale")
    a = assumptions or SynapseAssumptions()
    for key in ("width_s", "amplitude_V", "v_slope_V", "retention_s"):
        _positive(getattr(a, key), "--" + key.replace("_", "-"))
    dope, undope = _film_conditions(film)
    s = film.sno
    g0 = s.g_pristine_S if a.g_pristine_S is None else _positive(a.g_pristine_S, "--g-pristine-S")
    d, u = s.conditions[dope], s.conditions[undope]
    slow_down = 1.0 / (a.retention_s * u.k_fast_per_s)  # film rates -> floating-gate rates

    def scaled(c, factor):
        return {
            "k_fast_per_s": c.k_fast_per_s * factor,
            "k_slow_per_s": c.k_slow_per_s * factor,
            "target_fast": c.target_fast,
            "target_slow": c.target_slow,
        }

    renamed = {dope: DOPE, undope: UNDOPE}
    spread = {}
    for key, value in film.variability.spread.items():
        parts = key.split(".")
        if key.startswith("sno.conditions."):
            if parts[2] not in renamed:
                continue
            parts[2] = renamed[parts[2]]
        spread[".".join(parts)] = to_mapping(value)
    # the film's variability as it wrote it: only what differs from no variability
    defaults = to_mapping(dataclasses.replace(film.variability, spread={}))
    blank = to_mapping(type(film.variability)())
    variability = {k: v for k, v in defaults.items() if k != "spread" and v != blank.get(k)}
    if spread:
        variability["spread"] = spread
    source_name = film.name
    table: dict[str, Any] = {
        "card": {
            "name": name,
            "model": "sno",
            "description": f"SmNiO3 synapse derived from {source_name}: its kinetics "
            f"time-compressed by F = {f:g}",
            "derived_from": source_name,
            "time_scale": f,
            "assumptions": {
                "retention": f"the gate floating: the {undope} kinetics slowed to a fast-reservoir "
                f"time constant of {a.retention_s:g} s (the film is always in a gas; an "
                "electrolyte with no field applied exchanges protons far more slowly)",
                "pulse_width": f"{a.width_s:g} s, at which one pulse moves the fast reservoir "
                f"{100 * (1 - math.exp(-d.k_fast_per_s / f * a.width_s)):.2g}% of its way "
                "(doping): fine weight steps",
                "amplitude_law": f"at {a.amplitude_V:g} V a pulse is exactly the film's exposure; "
                f"the rates change e-fold per {a.v_slope_V:g} V (ionic hopping over a barrier "
                "the field lowers; not measured)",
                "conductance": f"the film's amplitude ratio, pristine {g0:g} S"
                + (" (the film's)" if a.g_pristine_S is None else f" (film {s.g_pristine_S:g} S)")
                + ": a cell's area sets its conductance, not its kinetics",
            },
        },
        "sno": {
            "g_pristine_S": g0,
            "amp_fast": s.amp_fast,
            "amp_slow": s.amp_slow,
            "initial_fast": 0.0,
            "initial_slow": 0.0,
            "stimulus": DOPE,
            "rest_condition": HOLD,
            "conditions": {
                DOPE: scaled(d, 1.0 / f),
                UNDOPE: scaled(u, 1.0 / f),
                HOLD: scaled(u, slow_down),
            },
            "gate": {
                "dope": DOPE,
                "undope": UNDOPE,
                "v_ref_V": a.amplitude_V,
                "v_slope_V": a.v_slope_V,
            },
        },
        "pulse": {"amplitude_V": a.amplitude_V, "width_s": a.width_s},
        "read": to_mapping(film.read),
        "variability": variability,
    }
    card_from_mapping(table, source=f"derived from {source_name}")  # checks the whole card
    return table


def habituation(
    film: Card, synapse: Card, *, cycles: int = 15, dope_pulses: int = 500, undope_pulses: int = 167
) -> tuple[np.ndarray, np.ndarray]:
    """Habituation of a derived synapse beside its film's: the per-cycle response.

    The synapse takes ``cycles`` pairs of back-to-back trains, ``dope_pulses`` doping pulses
    then ``undope_pulses`` undoping ones, at its card's pulse; the film the same exposures,
    ``n w / F`` of its doping then its undoping condition.  The response of a cycle is the
    rise of ``(G0 - G) / G0`` over its doping phase, ``G0`` the pristine cell's conductance.

    Parameters
    ----------
    film, synapse
        The film card and the card :func:`derive_synapse` made of it.
    cycles, dope_pulses, undope_pulses
        The protocol (default: the film's 30 min H2 / 10 min air at the shipped time scale).

    Returns
    -------
    film_response, synapse_response : ndarray
        ``(cycles,)`` each.
    """
    from xbar.devices.cells import CellArray

    f = synapse.card.time_scale
    w = synapse.pulse.width_s
    dope, undope = _film_conditions(film)
    film_cells = CellArray.create(film, (1,))
    syn_cells = CellArray.create(synapse, (1,))
    g0_film = float(film_cells.conductance()[0])
    g0_syn = float(syn_cells.conductance()[0])
    out_film = np.empty(cycles)
    out_syn = np.empty(cycles)
    for k in range(cycles):
        start_f = float(film_cells.conductance()[0])
        start_s = float(syn_cells.conductance()[0])
        film_cells.relax(dope_pulses * w / f, dope)
        syn_cells.apply_pulses(dope_pulses, -1)
        out_film[k] = (start_f - float(film_cells.conductance()[0])) / g0_film
        out_syn[k] = (start_s - float(syn_cells.conductance()[0])) / g0_syn
        film_cells.relax(undope_pulses * w / f, undope)
        syn_cells.apply_pulses(undope_pulses, 1)
    return out_film, out_syn

"""The model tables of a device card: ``[sno]``, ``[rram]``, ``[spin]`` (schema records).

:mod:`xbar.devices.cards` assembles them into a :class:`~xbar.devices.cards.Card` and checks
the rules between fields; each record here documents its fields' units and ranges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from xbar.schema import spec

# --------------------------------------------------------------------------- SNO


@dataclass(frozen=True)
class SnoCondition:
    """One environment (gas) or gate condition of an SNO cell.

    Each dopant reservoir ``x`` (fast: surface exchange, slow: bulk diffusion)
    relaxes first-order toward its target: ``dx/dt = k (x_target - x)``.
    """

    k_fast_per_s: float = field(
        metadata=spec("Rate of the fast (surface) reservoir.", unit="1/s", lo=0, lo_open=True)
    )
    k_slow_per_s: float = field(
        metadata=spec("Rate of the slow (bulk) reservoir.", unit="1/s", lo=0, lo_open=True)
    )
    target_fast: float = field(
        metadata=spec("Doping the fast reservoir relaxes to (0 undoped, 1 full).", lo=0, hi=1)
    )
    target_slow: float = field(
        metadata=spec("Doping the slow reservoir relaxes to (0 undoped, 1 full).", lo=0, hi=1)
    )


@dataclass(frozen=True)
class SnoGate:
    """Electrically gated (pulse-driven) operation of an SNO cell (Supp. I).

    A pulse of polarity +1 pulls protons out (undoping, conductance up), -1 drives them in
    (doping, conductance down).  With ``dope`` and ``undope`` naming conditions (a synapse
    derived from a film: the doping condition is the film's H2, the undoping one its air),
    a pulse of amplitude ``V`` and width ``w`` is that condition's exposure for ``w`` with
    every rate times ``exp((|V| - v_ref_V) / v_slope_V)``.  Otherwise both reservoirs relax
    toward 0 (+1) or 1 (-1) at ``k = k0 * exp((|V| - v_ref_V) / v_slope_V)``.

    Leak regime (optional, ``k_leak_per_s > 0``): with the gate held at a small bias
    ``V`` against the equilibrium of a baseline doping, both reservoirs relax
    toward that baseline at ``k_leak sinh(V / v_slope_V) / sinh(v_ref_V / v_slope_V)``
    (zero at zero bias; the exponential law above at high bias).
    """

    v_ref_V: float = field(metadata=spec("Reference gate amplitude.", unit="V", lo=0, lo_open=True))
    v_slope_V: float = field(
        metadata=spec("Voltage for an e-fold change of the rates.", unit="V", lo=0, lo_open=True)
    )
    k0_fast_per_s: float = field(
        default=0.0,
        metadata=spec(
            "Fast-reservoir rate at |V| = v_ref_V (when the gate names no conditions).",
            unit="1/s",
            lo=0,
        ),
    )
    k0_slow_per_s: float = field(
        default=0.0,
        metadata=spec(
            "Slow-reservoir rate at |V| = v_ref_V (when the gate names no conditions).",
            unit="1/s",
            lo=0,
        ),
    )
    dope: str = field(
        default="",
        metadata=spec("Condition a doping pulse (polarity -1) applies ('' = use k0_*)."),
    )
    undope: str = field(
        default="",
        metadata=spec("Condition an undoping pulse (polarity +1) applies ('' = use k0_*)."),
    )
    k_leak_per_s: float = field(
        default=0.0,
        metadata=spec(
            "Leak regime: rate at which both reservoirs relax toward a baseline doping with the "
            "gate biased at |V| = v_ref_V, k_leak sinh(V/v_slope_V)/sinh(v_ref_V/v_slope_V) at "
            "bias V (0: no leak regime; a synapse then forgets with leak pulses).",
            unit="1/s",
            lo=0,
        ),
    )


@dataclass(frozen=True)
class SnoParams:
    """Two-reservoir proton-doping kinetics of a SmNiO3 cell.

    Conductance ``G = g_pristine_S * (1 - amp_fast*x_fast - amp_slow*x_slow)``,
    so within a constant condition the response ``(G0 - G)/G0`` of a pristine
    cell is exactly ``C - A1 exp(-k1 t) - A2 exp(-k2 t)`` (Methods).
    """

    g_pristine_S: float = field(
        metadata=spec("Conductance of the undoped film.", unit="S", lo=0, lo_open=True)
    )
    amp_fast: float = field(
        metadata=spec("Relative conductance drop at full fast-reservoir doping.", lo=0, hi=1)
    )
    amp_slow: float = field(
        metadata=spec("Relative conductance drop at full slow-reservoir doping.", lo=0, hi=1)
    )
    stimulus: str = field(
        metadata=spec("The condition counted as a stimulus in cycles.csv (e.g. 'h2').")
    )
    conditions: dict[str, SnoCondition] = field(
        metadata=spec("Named conditions (environments or gate states).")
    )
    initial_fast: float = field(
        default=0.0, metadata=spec("Initial fast-reservoir doping.", lo=0, hi=1)
    )
    initial_slow: float = field(
        default=0.0, metadata=spec("Initial slow-reservoir doping.", lo=0, hi=1)
    )
    rest_condition: str = field(
        default="",
        metadata=spec("Condition a gated cell relaxes under between pulses ('' = none)."),
    )
    gate: SnoGate | None = field(default=None, metadata=spec("Pulse-driven operation."))


# --------------------------------------------------------------------------- RRAM


@dataclass(frozen=True)
class RramParams:
    """Filamentary RRAM cell: non-volatile, bounded, nonlinear pulse response.

    With ``x = (G - g_min_S) / (g_max_S - g_min_S)`` and pulse strength
    ``s = (w / width_ref_s) * exp((|V| - v_ref_V) / v_slope_V)``, one pulse changes

    * potentiation: ``dG = +s * dg_pot_S * exp(-nl_pot * x)``
    * depression:   ``dG = -s * dg_dep_S * exp(-nl_dep * (1 - x))``

    clipped to ``[g_min_S, g_max_S]``; ``nl = 0`` is linear.  With
    ``abrupt_set`` a potentiating pulse of ``|V| >= v_set_V`` sets the cell to
    ``g_max_S`` at once (gradual reset stays).  Between pulses the filament
    relaxes toward ``g_min_S`` with time constant ``retention_tau_s``.
    """

    g_min_S: float = field(metadata=spec("Lowest conductance (HRS).", unit="S", lo=0, lo_open=True))
    g_max_S: float = field(
        metadata=spec("Highest conductance (LRS).", unit="S", lo=0, lo_open=True)
    )
    dg_pot_S: float = field(
        metadata=spec("Potentiation step at G = g_min_S, reference pulse.", unit="S", lo=0)
    )
    dg_dep_S: float = field(
        metadata=spec("Depression step at G = g_max_S, reference pulse.", unit="S", lo=0)
    )
    nl_pot: float = field(default=0.0, metadata=spec("Potentiation nonlinearity.", lo=0))
    nl_dep: float = field(default=0.0, metadata=spec("Depression nonlinearity.", lo=0))
    g_initial_S: float = field(
        default=0.0, metadata=spec("Initial conductance (0 = g_min_S).", unit="S", lo=0)
    )
    v_ref_V: float = field(
        default=1.0, metadata=spec("Reference pulse amplitude.", unit="V", lo=0, lo_open=True)
    )
    v_slope_V: float = field(
        default=0.2,
        metadata=spec("Amplitude for an e-fold change of the step.", unit="V", lo=0, lo_open=True),
    )
    width_ref_s: float = field(
        default=1e-7, metadata=spec("Reference pulse width.", unit="s", lo=0, lo_open=True)
    )
    abrupt_set: bool = field(default=False, metadata=spec("Abrupt (one-pulse) set."))
    v_set_V: float = field(
        default=1.0, metadata=spec("Set threshold for abrupt_set.", unit="V", lo=0, lo_open=True)
    )
    retention_tau_s: float = field(
        default=math.inf,
        metadata=spec(
            "Retention time constant (inf = none).", unit="s", lo=0, lo_open=True, allow_inf=True
        ),
    )


# --------------------------------------------------------------------------- spin


@dataclass(frozen=True)
class SpinParams:
    """Domain-wall MTJ (or binary stochastic MTJ).

    The wall sits at one of ``positions`` places ``p = 0 .. positions-1``; the
    conductance is the parallel combination of the two domains,
    ``G = g_ap_S + (g_p_S - g_ap_S) * p / (positions - 1)``.  Each pulse moves
    the wall one place in its polarity's direction (+1 toward parallel) with
    probability ``P = 1 - exp(-w / tau)``, ``tau = tau0_s * exp(delta * (1 - |V|/v_c_V))``
    (thermally assisted switching).  ``mode = "binary"`` is a stochastic MTJ
    with two states.
    """

    g_p_S: float = field(metadata=spec("Parallel-state conductance.", unit="S", lo=0, lo_open=True))
    g_ap_S: float = field(
        metadata=spec("Antiparallel-state conductance.", unit="S", lo=0, lo_open=True)
    )
    mode: str = field(
        default="domain_wall", metadata=spec("Device kind.", choices=("domain_wall", "binary"))
    )
    positions: int = field(default=16, metadata=spec("Wall positions (binary: 2).", lo=2))
    initial_position: int = field(default=0, metadata=spec("Initial wall position.", lo=0))
    tau0_s: float = field(
        default=1e-9, metadata=spec("Attempt time at |V| = v_c_V.", unit="s", lo=0, lo_open=True)
    )
    delta: float = field(default=40.0, metadata=spec("Thermal stability factor.", lo=0))
    v_c_V: float = field(
        default=0.5, metadata=spec("Critical switching voltage.", unit="V", lo=0, lo_open=True)
    )

"""Trace STDP as in Diehl & Cook's reference code (``ee_input`` rule).

Traces are event driven and decay exponentially: the pre trace is set to 1 at a
pre spike (time constant ``tau_pre_s``); the post traces are set to 1 at a post
spike (``tau_post1_s`` for depression, ``tau_post2_s`` for potentiation).

- at a pre spike:  ``w <- clip(w - eta_pre * post1, 0, w_max)``
- at a post spike: ``w <- clip(w + eta_post * pre * post2_before, 0, w_max)``

where ``post2_before`` is the post trace just before this spike's reset.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from xbar.errors import ConfigError


@dataclass(frozen=True)
class STDPParams:
    """Parameters of trace STDP (Diehl & Cook 2015 reference code)."""

    tau_pre_s: float = 0.020
    """Pre-synaptic trace time constant (s), > 0."""
    tau_post1_s: float = 0.020
    """Post trace time constant used for depression at pre spikes (s), > 0."""
    tau_post2_s: float = 0.040
    """Post trace time constant used for potentiation at post spikes (s), > 0."""
    eta_pre: float = 1e-4
    """Depression step at a pre spike, per unit post1 trace, >= 0."""
    eta_post: float = 1e-2
    """Potentiation step at a post spike, per unit pre trace, >= 0."""
    w_max: float = 1.0
    """Upper weight bound, > 0 (lower bound is 0)."""

    name = "stdp"

    def validate(self, source: str | None = None) -> None:
        """Raise :class:`ConfigError` naming the first out-of-range field."""
        for f in ("tau_pre_s", "tau_post1_s", "tau_post2_s", "w_max"):
            if not getattr(self, f) > 0:
                raise ConfigError(f"must be > 0 (got {getattr(self, f)})", source=source,
                                  field=f"stdp.{f}", value=getattr(self, f))
        for f in ("eta_pre", "eta_post"):
            if not getattr(self, f) >= 0:
                raise ConfigError(f"must be >= 0 (got {getattr(self, f)})", source=source,
                                  field=f"stdp.{f}", value=getattr(self, f))


def stdp_window(delta_t_s: np.ndarray, params: STDPParams = STDPParams()) -> np.ndarray:
    """Weight change of one pre/post spike pair as a function of ``t_post - t_pre``.

    The pair terms far from the bounds: ``+eta_post * exp(-dt/tau_pre)`` when
    the post spike follows (``dt >= 0``; the rule multiplies it by the post2
    trace just before that post spike, so an isolated pair after a long silence
    does not potentiate) and ``-eta_pre * exp(dt/tau_post1)`` when the pre spike
    follows (``dt < 0``).
    """
    dt = np.asarray(delta_t_s, dtype=np.float64)
    return np.where(
        dt >= 0,
        params.eta_post * np.exp(-np.abs(dt) / params.tau_pre_s),
        -params.eta_pre * np.exp(-np.abs(dt) / params.tau_post1_s),
    )

"""Power-law weight-dependent STDP (Diehl & Cook 2015, after Querlioz et al.).

Only post spikes change weights: ``w <- clip(w + eta_post * (pre - x_tar) *
(w_max - w)**mu, 0, w_max)``.  The pre trace ``x_pre`` is *increased by 1* at
each pre spike and otherwise decays with ``tau_pre_s`` (Diehl & Cook 2015:
"every time a presynaptic spike arrives at the synapse, the trace is increased
by 1"), so it counts the recent spikes of an input
and a pixel at 63.75 Hz averages 1.275 against the target 0.4.  ``x_tar`` is
the target trace: inputs whose trace is below it at a post spike are
depressed, which disconnects pixels that rarely precede a post spike.

(The trace-STDP rule *sets* its pre trace to 1 instead, which caps it at 1:
0.56 on average for the same pixel, barely above ``x_tar``.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numba

from xbar.errors import ConfigError


@dataclass(frozen=True)
class PowerLawParams:
    """Parameters of power-law weight-dependent STDP."""

    tau_pre_s: float = 0.020
    """Pre trace time constant (s), > 0."""
    eta_post: float = 1e-2
    """Learning rate at a post spike, >= 0."""
    x_tar: float = 0.4
    """Target pre trace (the offset of Diehl & Cook's code, ``STDP_offset``), >= 0."""
    mu: float = 0.2
    """Weight-dependence exponent (``exp_ee_post`` of the reference code), >= 0."""
    w_max: float = 1.0
    """Upper weight bound, > 0."""

    name = "powerlaw"

    def validate(self, source: str | None = None) -> None:
        """Raise :class:`ConfigError` naming the first out-of-range field."""
        checks = [
            ("tau_pre_s", self.tau_pre_s > 0, "> 0"),
            ("eta_post", self.eta_post >= 0, ">= 0"),
            ("x_tar", self.x_tar >= 0, ">= 0"),
            ("mu", self.mu >= 0, ">= 0"),
            ("w_max", self.w_max > 0, "> 0"),
        ]
        for f, ok, rule in checks:
            if not ok:
                raise ConfigError(f"must be {rule} (got {getattr(self, f)})", source=source,
                                  field=f"powerlaw.{f}", value=getattr(self, f))


@numba.njit(cache=True, inline="always")
def powerlaw_step(w, pre, eta_post, x_tar, mu, w_max):
    """The weight change one post spike asks for, before clipping.  A weight at or above
    ``w_max`` (a column normalisation can scale one there) has no headroom: the factor
    ``(w_max - w)**mu`` is 0 for it, not the NaN of a negative base."""
    room = w_max - w
    return eta_post * (pre - x_tar) * (room ** mu if room > 0.0 else 0.0 ** mu)


@numba.njit(cache=True, inline="always")
def powerlaw_dw(w, pre, eta_post, x_tar, mu, w_max):
    """Weight after one post spike for a synapse of weight ``w`` and pre trace ``pre``."""
    x = w + powerlaw_step(w, pre, eta_post, x_tar, mu, w_max)
    return 0.0 if x < 0.0 else (w_max if x > w_max else x)

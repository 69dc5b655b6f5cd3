"""Learning rules for the input -> excitatory synapses.

Each rule is a small module: a frozen dataclass of its parameters (documented,
in SI units) and the compiled (numba) update functions that the network's time
step loop calls at pre- and post-synaptic spikes and over the rest period.

- :mod:`xbar.learning.stdp` -- trace STDP of Diehl & Cook's reference code.
- :mod:`xbar.learning.powerlaw` -- power-law weight-dependent STDP.
- :mod:`xbar.learning.asp` -- Adaptive Synaptic Plasticity (Zuo, Panda et al. 2017,
  Supplementary III, eqs. 1-5): recovery and decay phases.

Device-level learning (a weight change turned into programming pulses) is a
later layer; it consumes the weight changes these rules produce.
"""

from xbar.learning.asp import ASPParams
from xbar.learning.powerlaw import PowerLawParams
from xbar.learning.rules import RULE_NAMES, RuleParams, rule_from_dict
from xbar.learning.stdp import STDPParams

__all__ = [
    "ASPParams",
    "PowerLawParams",
    "RULE_NAMES",
    "RuleParams",
    "STDPParams",
    "rule_from_dict",
]

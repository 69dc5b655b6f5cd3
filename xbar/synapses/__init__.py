"""The network's weight stores: ideal weights, and crossbars of device cells.

Every store implements :class:`WeightStore` (reads, updates, decay, normalisation, the
programmed weights) and the compiled entry points of :mod:`xbar.synapses.seam`, through which
the network's loop runs on it.  :class:`IdealWeights` holds exact numbers;
:class:`DeviceSynapses` holds the weights in the conductances of a crossbar of SNO, RRAM or
spin cells (:mod:`xbar.devices`), read ideally or by exact nodal analysis (:mod:`xbar.array`),
programmed by pulses, configured by an experiment's ``[synapses]`` table
(:class:`SynapseConfig`).  This package sits below :mod:`xbar.snn` and imports nothing from it.
"""

from xbar.synapses.config import SynapseConfig, synapse_config
from xbar.synapses.device import Counters, DeviceSynapses
from xbar.synapses.ideal import IdealWeights
from xbar.synapses.interface import WeightStore

__all__ = [
    "Counters",
    "DeviceSynapses",
    "IdealWeights",
    "SynapseConfig",
    "WeightStore",
    "synapse_config",
]

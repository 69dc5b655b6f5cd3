"""Device synapses: a crossbar of device cells as the network's weight store.

This room sits above :mod:`xbar.devices` (the cells), :mod:`xbar.array` (mapping and
nodal reads) and :mod:`xbar.snn` (the network and its :class:`~xbar.snn.synapses.WeightStore`
interface): :class:`DeviceSynapses` is a weight store whose reads, updates and decay
are those of the cells, configured by an experiment's ``[synapses]`` table
(:class:`SynapseConfig`).
"""

from xbar.synapses.config import SynapseConfig, synapse_config
from xbar.synapses.store import Counters, DeviceSynapses

__all__ = ["Counters", "DeviceSynapses", "SynapseConfig", "synapse_config"]

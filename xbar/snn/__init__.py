"""The spiking network: Poisson encoding, the Diehl & Cook LIF network, evaluation."""

from xbar.snn.evaluation import assign_labels, class_accuracies, predict
from xbar.snn.network import Network, NetworkState, respond
from xbar.snn.params import NetworkParams

__all__ = [
    "Network",
    "NetworkParams",
    "NetworkState",
    "assign_labels",
    "class_accuracies",
    "predict",
    "respond",
]

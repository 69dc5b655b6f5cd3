"""xbar: spiking neural networks mapped onto memristive crossbars at device level.

Layers, each importing only the ones below it:

``xbar.devices``      vectorised device physics, model cards, variability, fitting
``xbar.array``        weight/conductance mapping, ideal and nodal crossbar reads
``xbar.spice``        netlist export and the ngspice backend
``xbar.snn``          encoders, the Diehl & Cook network, evaluation
``xbar.learning``     STDP, ASP and pulse programming
``xbar.experiments``  scenarios, sweeps, result tables and figures
``xbar.cli``          the ``xbar`` command
"""

__version__ = "0.1.0"

from xbar.numba_cache import clear_stale as _clear_stale  # noqa: E402

# A cached kernel has the code and constants of the modules it uses built in, but numba
# checks only its own file: drop the package's cached kernels when any source changed.
_clear_stale()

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

"""The ranges of physical quantities a user may give, one table for every config and command.

An array config's ``[array]`` (resistances, conductances, read voltages), an experiment's
``[synapses]`` (resistances, the pulse amplitude, ``max_pulses``), a device card's ``[pulse]``
amplitude and a pulse schedule's amplitudes check their values against these bounds.  Inside
them double precision and the solvers stay accurate; outside them a value is a typo or a unit
slip.
"""

from __future__ import annotations

#: Wire, driver, sense and access resistances, ohm (0 means none): below 1 nOhm a segment's
#: conductance (> 1e9 S) swamps every cell's in double precision.  (The solvers themselves
#: use tiny resistances internally.)
MIN_RESISTANCE_OHM = 1e-9
MAX_RESISTANCE_OHM = 1e12
#: Cell conductances, S.
MAX_CONDUCTANCE_S = 1e3
#: Read and pulse voltages, V (magnitude).
MAX_VOLTAGE_V = 1e6
#: The most pulses one update may give a cell (``[synapses] max_pulses``' upper bound): a
#: million 10 us pulses are 10 s of programming, beyond any schedule a network makes.
MAX_PULSES_PER_UPDATE = 1_000_000

"""Sweeps: one command for accuracy, variability and array studies over config fields and seeds.

:func:`~xbar.sweeps.spec.load_sweep` reads and validates a sweep file,
:func:`~xbar.sweeps.engine.run_sweep` runs its points in local processes or on Dask, and
:mod:`xbar.sweeps.report` draws and summarises the results.
"""

from xbar.sweeps.engine import run_sweep
from xbar.sweeps.spec import Point, SweepSpec, load_sweep

__all__ = ["Point", "SweepSpec", "load_sweep", "run_sweep"]

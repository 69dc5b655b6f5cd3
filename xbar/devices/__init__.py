"""Vectorised device physics: model cards, SNO / RRAM / spin cells, variability, fitting.

>>> from xbar.devices import load_card, CellArray
>>> cells = CellArray.create(load_card("sno_gas"), (3,), rng=1)
>>> cells.relax(1800.0, "h2")
"""

from xbar.devices.cards import Card, load_card, shipped_cards
from xbar.devices.cells import CellArray

__all__ = ["Card", "CellArray", "load_card", "shipped_cards"]

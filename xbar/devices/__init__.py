"""Vectorised device physics: model cards, SNO / RRAM / spin cells, variability, fitting."""

"""What a rule's compiled constants may need from the network it runs in."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NetworkTerms:
    """Network quantities a rule's constant vector may read.

    Parameters
    ----------
    w_flat
        The flat weight ``column_total / n_inputs`` of the normalised network (weight units).
    v_th_rel_V
        The excitatory threshold measured from rest, ``V_thresh - E_rest`` (V).
    """

    w_flat: float
    v_th_rel_V: float

"""How far a decay phase of leak pulses is from ASP's ideal leak, per card and history.

    python benchmarks/decay_fidelity.py [--lams 0.05,0.2,0.5,1] [--cycles 20]

ASP's decay phase asks every weight of a neuron to shrink by ``exp(-lambda)`` (Eq. 5).  On a
device crossbar with ``decay = "pulses"`` the controller applies one train of pulses toward
``w = 0`` to the whole column, its count from the nominal card at the column's mean believed
state, and each cell answers by its own kinetics.  For a 64 x 10 crossbar of each card this
prints, per history and exponent, the ideal factor ``exp(-lambda)`` and the realised factor
``w_after / w_before`` of the cells (mean and 5th-95th percentile over the cells with
``w_before > 0.02``):

* ``fresh``: the weights (uniform in [0, 0.4]) written as a doping exposure writes them (an
  SNO cell's fast reservoir filled first) and left alone;
* ``habituated``: the same weights after ``--cycles`` rounds of potentiating every weight by
  0.2 and depressing it back, so that an SNO cell's slow reservoir holds more dopant (the
  film's habituation);
* ``mixed``: rows 0-31 habituated, rows 32-63 fresh, in the same columns: one train for both
  halves, reported apart (``mixed/cycled``, ``mixed/fresh``).

A synthetic history, not a learning run.  With ``--commanded`` the same for
``decay = "commanded"``, which gives exactly ``exp(-lambda)`` on a nominal card.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

CARDS = ("sno_synapse", "rram", "spin_dw")


def realised(card: str, lam: float, history: str, cycles: int, decay: str) -> dict:
    """``w_after / w_before`` of the cells with ``w_before > 0.02``, by group of rows."""
    from xbar.synapses import DeviceSynapses, synapse_config

    cfg = synapse_config(
        {"card": card, "decay": decay, "max_pulses": 100000, "record_pulses": False},
        source="decay_fidelity",
        base_dir=None,
    )
    w0 = np.random.default_rng(0).uniform(0.0, 0.4, (64, 10))
    store = DeviceSynapses(cfg, w0, w_base=0.0, rng=1)
    cycled = np.zeros(64, bool)
    if history == "habituated":
        cycled[:] = True
    elif history == "mixed":
        cycled[:32] = True
    t = 1e-3
    if cycled.any():
        step = np.where(cycled[:, None], 0.2, 0.0) * np.ones((1, 10))
        for _ in range(cycles):
            store.update(step, t_s=t)
            store.update(-step, t_s=t + 1e-3)
            t += 2e-3
    before = store.weights().copy()
    store.decay(1e-3, np.full(10, lam), w_base=0.0, t_s=t)
    keep = store.weights() / np.where(before > 0.02, before, np.nan)
    if history == "mixed":
        return {"mixed/cycled": keep[cycled], "mixed/fresh": keep[~cycled]}
    return {history: keep}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--lams", default="0.05,0.2,0.5,1", help="exponents, comma-separated")
    ap.add_argument("--cycles", type=int, default=20, help="habituation cycles (default 20)")
    ap.add_argument("--commanded", action="store_true", help="decay = 'commanded' instead")
    a = ap.parse_args(argv)
    lams = [float(x) for x in a.lams.split(",")]
    decay = "commanded" if a.commanded else "pulses"
    print(f"decay = {decay!r}; realised w_after / w_before over the cells (64 x 10)")
    print("card         history        lambda  ideal   realised_mean  p5      p95")
    for card in CARDS:
        for history in ("fresh", "habituated", "mixed"):
            for lam in lams:
                for name, r in realised(card, lam, history, a.cycles, decay).items():
                    r = r[np.isfinite(r)]
                    print(
                        f"{card:12s} {name:14s} {lam:6.2f}  {np.exp(-lam):.4f}  {r.mean():.4f}"
                        f"         {np.percentile(r, 5):.4f}  {np.percentile(r, 95):.4f}"
                    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

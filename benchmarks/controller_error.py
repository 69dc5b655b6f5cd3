"""How far the model controller's belief parts from the cells, by spread and updates.

    python benchmarks/controller_error.py [--spreads 0.05,0.2] [--updates 5,50]

Builds a 32 x 8 crossbar of each card (``sno_synapse``, ``rram``) with a device-to-device
spread ``d2d_sigma``, applies a stream of sparse random weight changes (30 % of the weights
changed by N(0, 0.05) per update, one second apart) and prints the RMS distance between the
weights the controller believes and the cells' true ones, open loop and with ``verify``, for
the model and the oracle controller.  A synthetic update stream, not a learning run; the
tests in ``tests/synapses/test_synapses_controller.py`` hold the same quantities to bounds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def belief_error(card: str, controller: str, sigma: float, updates: int, programming: str) -> float:
    """RMS believed - true weight after ``updates`` random updates."""
    from xbar.synapses import DeviceSynapses, synapse_config

    cfg = synapse_config(
        {
            "card": card,
            "controller": controller,
            "max_pulses": 1000,
            "d2d_sigma": sigma,
            "programming": programming,
        },
        source="controller_error",
        base_dir=None,
    )
    w0 = np.random.default_rng(0).uniform(0.2, 0.8, (32, 8))
    store = DeviceSynapses(cfg, w0, w_base=0.1, rng=1)
    rng = np.random.default_rng(2)
    for k in range(updates):
        dw = np.where(rng.random(w0.shape) < 0.3, rng.normal(0.0, 0.05, w0.shape), 0.0)
        store.update(dw, t_s=1.0 + k)
    return float(np.sqrt(np.mean((store.weights() - store.believed_weights()) ** 2)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--spreads", default="0.05,0.2", help="d2d_sigma values, comma-separated")
    ap.add_argument("--updates", default="5,50", help="update counts, comma-separated")
    a = ap.parse_args(argv)
    spreads = [float(x) for x in a.spreads.split(",")]
    updates = [int(x) for x in a.updates.split(",")]
    print("card         controller programming  spread  updates  rms(believed - true)")
    for card in ("sno_synapse", "rram"):
        for controller in ("model", "oracle"):
            for programming in ("open_loop", "verify"):
                for sigma in spreads:
                    for n in updates:
                        err = belief_error(card, controller, sigma, n, programming)
                        print(
                            f"{card:<12} {controller:<10} {programming:<11} {sigma:6.3f} "
                            f"{n:8d}  {err:.4f}"
                        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""How far a tiled array's nodal read is from the weights it holds, with and without calibration.

    python benchmarks/tile_read_error.py [--rows 784] [--cols 100]
        [--tiles 784x0,392x0,196x0,98x0,196x26,98x13]

A 784 x 100 weight matrix of ``sno_synapse`` cells (reference mapping, 2.5 ohm wire segments,
1 ohm driver and sense, nodal read) is split over tiles ``ROWSxCOLS`` (weight columns per tile;
0: one array that way).  For two weight patterns -- ``dense`` (uniform in [0, 0.3], Diehl &
Cook's initial weights) and ``sparse`` (10 % of the weights at 0.8, the rest at 0, a learnt
digit's shape) -- it prints, per tiling and calibration (``none``; ``once``, fitted on the
dense pattern and kept), the mean over columns of the read column sum over the programmed one
(``colsum``, 1 is exact) and the mean absolute error of a read weight (``err``, weight units).
An SNO weight is the conductance its dopant took away from the undoped ``g_max``, so a weight
is a small difference of two large conductances and a read's IR drop shows as a per-row
offset; a row's reference cell sits at the far end of its word line, where the drop is
largest.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from xbar.synapses import DeviceSynapses, synapse_config  # noqa: E402

WIRES = {
    "card": "sno_synapse",
    "read": "nodal",
    "r_wire_row": 2.5,
    "r_wire_col": 2.5,
    "r_driver": 1.0,
    "r_sense": 1.0,
    "refresh": "update",  # every read sees the present conductances (the calibration kept)
    "record_pulses": False,
}


def measure(rows: int, cols: int, tile_rows: int, tile_cols: int, calibrate: str, seed: int):
    """``{pattern: (colsum, err)}`` of one tiling and calibration."""
    rng = np.random.default_rng(seed)
    dense = rng.random((rows, cols)) * 0.3
    sparse = np.where(rng.random((rows, cols)) < 0.1, 0.8, 0.0)
    table = {**WIRES, "tile_rows": tile_rows, "tile_cols": tile_cols, "calibrate": calibrate}
    s = DeviceSynapses(
        synapse_config(table, source="tile_read_error.py", base_dir=None), dense, rng=seed
    )
    out = {}
    for name, target in (("dense", dense), ("sparse", sparse)):
        if name == "sparse":
            s.update(target - s.believed_weights())
        w, wr = s.weights(), s.read_weights()
        out[name] = (float(np.mean(wr.sum(0) / w.sum(0))), float(np.abs(wr - w).mean()))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rows", type=int, default=784)
    ap.add_argument("--cols", type=int, default=100)
    ap.add_argument("--tiles", default="784x0,392x0,196x0,98x0,196x26,98x13")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    print("tile      calibrate  dense colsum  dense err  sparse colsum  sparse err")
    for spec in a.tiles.split(","):
        tr, tc = (int(x) for x in spec.split("x"))
        for cal in ("none", "once"):
            m = measure(a.rows, a.cols, tr, tc, cal, a.seed)
            print(
                f"{spec:<9} {cal:<10} {m['dense'][0]:>12.3f} {m['dense'][1]:>10.4f} "
                f"{m['sparse'][0]:>14.3f} {m['sparse'][1]:>11.4f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

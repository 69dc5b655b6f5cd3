"""Benchmark: ``xbar device simulate``'s protocol kernel against the number of phases.

    python benchmarks/device_simulate.py [--phases 1000 10000 100000] [--points 60]

Runs ``N/2 * (h2:30min,air:10min)`` on one ``sno_gas`` cell through
:func:`xbar.devices.simulate.simulate_protocol` (every phase in closed form, the phases
chained as affine maps) and prints, per size, one line ``phases=N seconds=T per_phase_us=U
rows=R`` (the trace table built; writing it as CSV is the command's, not timed here).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from xbar.devices import CellArray  # noqa: E402
from xbar.devices.protocol import parse_protocol  # noqa: E402
from xbar.devices.simulate import simulate_protocol  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--phases", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--points", type=int, default=60)
    a = ap.parse_args(argv)
    for n in a.phases:
        phases = parse_protocol(f"{max(1, n // 2)}*(h2:30min,air:10min)")
        cells = CellArray.create("sno_gas", (1,), rng=0)
        t0 = time.perf_counter()
        trace, _ = simulate_protocol(cells, phases, points_per_phase=a.points)
        dt = time.perf_counter() - t0
        print(
            f"phases={len(phases)} seconds={dt:.2f} per_phase_us={1e6 * dt / len(phases):.1f} "
            f"rows={len(trace)}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

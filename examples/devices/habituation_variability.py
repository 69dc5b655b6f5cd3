"""Device-variability study: how device-to-device spread of the SNO kinetics spreads habituation.

Runs 15 H2/air cycles on N cells drawn from ``sno_gas_variable.toml`` (lognormal spread of the
bulk rates and of the bulk amplitude) and prints the distribution of the habituation ratio
(response of the 15th exposure / the first) and of the recovery after a 12 h rest.

    python examples/devices/habituation_variability.py --cells 500 --seed 1 \
        --out results/variability
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from xbar.devices import CellArray, load_card
from xbar.devices.protocol import parse_protocol
from xbar.devices.simulate import simulate_protocol

HERE = Path(__file__).resolve().parent


def habituation_study(n_cells: int, seed: int) -> dict[str, np.ndarray]:
    """Habituation ratio and 12 h recovery for ``n_cells`` sampled cells."""
    card = load_card(HERE / "sno_gas_variable.toml")
    cells = CellArray.create(card, (n_cells,), rng=seed)
    phases = parse_protocol("15*(h2:30min,air:10min),air:12h,h2:30min")
    _, cycles = simulate_protocol(cells, phases, points_per_phase=4)
    delta = cycles.pivot(index="cell", columns="phase", values="delta").to_numpy()
    return {"ratio_15_to_1": delta[:, 14] / delta[:, 0], "recovery_12h": delta[:, 15] / delta[:, 0]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, default=500)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=None, help="folder for study.csv")
    args = parser.parse_args(argv)
    result = habituation_study(args.cells, args.seed)
    for name, values in result.items():
        q = np.percentile(values, [5, 50, 95])
        print(f"{name:>14}: median {q[1]:.3f}  (5%..95%: {q[0]:.3f} .. {q[2]:.3f})")
    if args.out:
        import pandas as pd

        args.out.mkdir(parents=True, exist_ok=True)
        pd.DataFrame(result).rename_axis("cell").to_csv(args.out / "study.csv")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

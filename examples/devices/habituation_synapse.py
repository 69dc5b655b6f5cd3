"""The derived SNO synapse habituates as its film does: 15 cycles side by side.

The film (``sno_gas``) breathes H2 for 30 min and air for 10 min, 15 times; the synapse
(``sno_synapse``, derived from it by ``xbar device derive --time-scale 1/360000``) takes 500
doping pulses of 10 us (the same 30 min of H2 at that time scale) and 167 undoping pulses
(10 min 1.2 s of air), 15 times.  Prints each cycle's response (the rise of (G0 - G)/G0 over
its doping phase) for both and the 15th/1st ratio, and draws them:

    python examples/devices/habituation_synapse.py --out docs/figures/habituation_synapse.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

from xbar.devices import load_card
from xbar.devices.derive import habituation


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="the figure (PNG)")
    args = parser.parse_args(argv)
    film, syn = load_card("sno_gas"), load_card("sno_synapse")
    r_film, r_syn = habituation(film, syn, cycles=15)
    print("cycle  film (30 min H2 / 10 min air)  synapse (500 doping / 167 undoping pulses)")
    for k, (a, b) in enumerate(zip(r_film, r_syn, strict=True), start=1):
        print(f"{k:5d}  {a:.4f}                         {b:.4f}")
    print(
        f"15th/1st: film {r_film[-1] / r_film[0]:.4f}, synapse {r_syn[-1] / r_syn[0]:.4f} "
        f"(time scale F = {syn.card.time_scale:.4g})"
    )
    if args.out is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5.5, 3.2))
        cycles = range(1, 16)
        ax.plot(cycles, r_film, "o-", label="film, sno_gas: 30 min H$_2$ / 10 min air")
        ax.plot(cycles, r_syn, "x--", label="synapse, sno_synapse: 500 / 167 pulses of 10 µs")
        ax.set_xlabel("cycle")
        ax.set_ylabel("response of the doping phase")
        ax.set_title("Habituation: the synapse is the film, time-compressed", fontsize=9)
        ax.legend(fontsize=7)
        fig.tight_layout()
        args.out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.out, dpi=120)
        print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

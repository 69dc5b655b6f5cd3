"""The decay phase's own contribution to ASP, from a finished ``examples/sweep_decay.toml``.

    xbar sweep examples/sweep_decay.toml --out results/sweep_decay --workers 2
    python benchmarks/decay_contribution.py results/sweep_decay [--metric acc_seen]

For each preset, data set and leak scale alpha: the mean of ``--metric`` over seeds 0-39, the
decay phase's contribution ``ASP(alpha) - ASP(alpha = 0)`` paired by seed with its 95 % CI
(Student t) on seeds 0-19 and on the held-out seeds 20-39, and the fraction of the previous
task's winners' and the other neurons' patterns the decay removed (means over tasks 1-2 and
seeds).  Then, per preset and data set, the alpha that seeds 0-19 choose (the largest
contribution) and its contribution on seeds 20-39, which chose nothing.  Prints Markdown.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from xbar.sweeps.report import mean_ci  # noqa: E402

CHOOSE = range(0, 20)
HELD_OUT = range(20, 40)


def paired(d: np.ndarray) -> tuple[float, float, float]:
    """Mean of the paired differences ``d`` and its 95 % CI (Student t)."""
    m, half, _ = mean_ci(d)
    return m, m - half, m + half


def fmt(m: float, lo: float, hi: float) -> str:
    text = f"{m:+.3f} [{lo:+.3f}, {hi:+.3f}]"
    return f"**{text}**" if lo > 0 or hi < 0 else text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path, help="the sweep's --out folder")
    ap.add_argument("--metric", default="acc_seen")
    a = ap.parse_args(argv)
    path = a.folder / "results.parquet"
    if not path.is_file():
        print(f"no results.parquet in {a.folder}: run the sweep first", file=sys.stderr)
        return 2
    t = pd.read_parquet(path)
    t = t[t["status"] == "done"]
    t["data"] = t["data.source"].str.split(":").str[0]
    key = ["asp.preset", "data"]
    print(
        f"| preset | data | alpha | {a.metric} (seeds 0-39) | decay contribution, seeds 0-19 "
        "| seeds 20-39 | removed of winners | removed of the rest |"
    )
    print("|---|---|---|---|---|---|---|---|")
    chosen = []
    for (preset, data), g in t.groupby(key, sort=True):
        base = g[g["asp.alpha"] == 0.0].set_index("seed")[a.metric]
        best = None
        for alpha, h in g.groupby("asp.alpha", sort=True):
            h = h.set_index("seed")
            row = [preset, data, f"{alpha:g}", f"{h[a.metric].mean():.3f}"]
            if alpha == 0.0:
                row += ["(baseline)", "(baseline)"]
            else:
                parts = []
                for seeds in (CHOOSE, HELD_OUT):
                    s = [k for k in seeds if k in h.index and k in base.index]
                    d = h.loc[s, a.metric].to_numpy() - base.loc[s].to_numpy()
                    parts.append(paired(d))
                row += [fmt(*parts[0]), fmt(*parts[1])]
                if best is None or parts[0][0] > best[1][0]:
                    best = (alpha, parts[0], parts[1])
            row += [
                f"{h['decay_removed_winners'].mean():.4f}",
                f"{h['decay_removed_rest'].mean():.4f}",
            ]
            print("| " + " | ".join(row) + " |")
        if best is not None:
            chosen.append((preset, data, best))
    print()
    print(
        "| preset | data | alpha chosen on seeds 0-19 | its contribution there | on seeds 20-39 |"
    )
    print("|---|---|---|---|---|")
    for preset, data, (alpha, choose, held) in chosen:
        print(f"| {preset} | {data} | {alpha:g} | {fmt(*choose)} | {fmt(*held)} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

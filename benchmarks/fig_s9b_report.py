"""The Fig. S9b comparison from a finished ``examples/sweep_fig_s9b.toml``.

    xbar sweep examples/sweep_fig_s9b.toml --out results/sweep_fig_s9b --workers 2
    python benchmarks/fig_s9b_report.py results/sweep_fig_s9b

Per ASP preset: the mean ``acc_seen`` (and the continual readout ``acc_seen_cl``) of ASP and of
power-law STDP with their 95 % CIs over the seeds, ASP − power-law paired by seed, and the
fraction of a previous winner's pattern ASP's decay removed per task
(``decay_removed_winners``); then ASP's paper − tuned, paired by seed; then the sweep's
compute time.  Prints Markdown.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from xbar.sweeps.report import mean_ci  # noqa: E402


def ci(values) -> str:
    """``mean [lo, hi]`` of ``values`` (a paired comparison: the per-seed differences)."""
    m, half, n = mean_ci(values)
    return f"{m:+.3f} [{m - half:+.3f}, {m + half:+.3f}] (n={n})"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", type=Path, help="the sweep's --out folder")
    args = ap.parse_args(argv)
    path = args.folder / "results.csv"
    if not path.is_file():
        ap.error(f"{path} not found (run the sweep first)")
    d = pd.read_csv(path)
    d = d[d["status"] == "done"]
    print("| preset | metric | ASP | power-law STDP | ASP − power-law (paired) | decay removed |")
    print("|---|---|---|---|---|---|")
    asp = {}
    for preset, g in d.groupby("asp.preset"):
        for metric in ("acc_seen", "acc_seen_cl"):
            x = g.pivot(index="seed", columns="rule", values=metric)
            m_a, h_a, _ = mean_ci(x["asp"])
            m_p, h_p, _ = mean_ci(x["powerlaw"])
            removed = g.loc[g["rule"] == "asp", "decay_removed_winners"].mean()
            print(
                f"| {preset} | {metric} | {m_a:.3f} ± {h_a:.3f} | {m_p:.3f} ± {h_p:.3f} | "
                f"{ci(x['asp'] - x['powerlaw'])} | {removed:.2f} |"
            )
        asp[preset] = g[g["rule"] == "asp"].set_index("seed")["acc_seen"]
    if {"paper", "tuned"} <= set(asp):
        print(f"\nASP paper − tuned, acc_seen: {ci(asp['paper'] - asp['tuned'])}")
    hours = d.drop_duplicates("point_id")["wall_s"].sum() / 3600
    print(f"compute: {hours:.1f} h of one worker")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

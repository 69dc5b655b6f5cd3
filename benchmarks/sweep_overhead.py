"""What a sweep costs beyond its jobs, and what a second worker buys.

    python benchmarks/sweep_overhead.py [--points 16] [--count 140] [--n-exc 9]

Runs a sweep of ``--points`` short jobs (Fig. 3 on the digits: 9 neurons, three tasks of
``--count`` images, rules ASP and power-law STDP, one seed each: a fifth of a second) with
two local worker processes and then with one, each from a fresh folder, and prints::

    points=16 workers=1,2 wall_s=W1,W2 overhead_per_point_s=O speedup_2w=S

``overhead_per_point_s`` is the time not spent inside a job, per point: the one-worker
sweep's wall time less the sum of its points' own run times, or, if larger, twice the
two-worker wall time less theirs (workers' start-up, scheduling, results travelling back,
writing each record and the tables); ``speedup_2w`` is W1 / W2, the one-worker time over the
two-worker time (larger is better; 2 is perfect).  Every worker, the single one in this
process too, computes on one core.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from xbar.sweeps import load_sweep, run_sweep  # noqa: E402

BASE = """
[experiment]
name = "short"
rules = ["asp", "powerlaw"]
seeds = [0]
[data]
source = "digits"
assign_per_class = 10
test_per_class = 10
[network]
n_exc = {n_exc}
[[tasks]]
classes = [0]
count = {count}
[[tasks]]
classes = [1]
count = {count}
[[tasks]]
classes = [2]
count = {count}
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=16)
    ap.add_argument("--count", type=int, default=140, help="images per task (default 140)")
    ap.add_argument("--n-exc", type=int, default=9, help="excitatory neurons (default 9)")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "base.toml").write_text(BASE.format(count=a.count, n_exc=a.n_exc))
        (tmp / "sweep.toml").write_text(
            f'[sweep]\nbase = "base.toml"\nkind = "run"\n[axes]\nseed = {list(range(a.points))}\n'
        )
        spec = load_sweep(tmp / "sweep.toml")
        walls, jobs = {}, {}
        for workers in (2, 1):  # two first: a fresh process forks its workers at once
            t0 = time.perf_counter()
            table, failed = run_sweep(spec, tmp / f"w{workers}", workers=workers, progress=False)
            walls[workers] = time.perf_counter() - t0
            if failed:
                print(f"{failed} points failed", file=sys.stderr)
                return 1
            jobs[workers] = table.drop_duplicates("point_id")["wall_s"].sum()
    # time not spent in a job, per point: with one worker (in this process) and with two
    # (each worker's share of the wall time); the larger is reported
    overhead = max(walls[1] - jobs[1], 2 * walls[2] - jobs[2]) / a.points
    print(
        f"points={a.points} workers=1,2 wall_s={walls[1]:.2f},{walls[2]:.2f} "
        f"overhead_per_point_s={overhead:.3f} speedup_2w={walls[1] / walls[2]:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

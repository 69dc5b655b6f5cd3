"""Benchmark: the learnt network in ngspice against xbar, spike for spike, over many test images.

    python benchmarks/network_spice.py [--images 0-19] [--rule asp] [--seed 0] [--workers 2]
        [--config examples/sequential_digits_sno.toml]

Trains the Fig. 3 digits run on SNO cells (the config's ``[experiment]`` restricted to one rule
and seed, no ideal comparison), exports each chosen test image's whole network as one netlist
(what ``xbar netlist CONFIG --network --image K`` writes), runs ``ngspice -b -r`` on each
(``--workers`` at a time) and compares the spikes as ``xbar netlist compare`` does.  Prints one
line per image (``image=K`` and the compare line) and then

    images=N same_winner=W counts_equal=E/M counts_within_1=C/M netlist_kB=… ngspice_s_per_image=…

(``M`` = images x excitatory neurons; the time is ngspice's wall time per image, the mean over
the images, with ``--workers`` of them sharing the machine).  The comparator widths of
``circuits/xbar_lif.lib`` were chosen on test images 0-19 of the default run; ``--images 20-39``
is the held-out check.  Exits 0 with a message when ngspice is absent.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))

from xbar.commands.netnetwork import compare_spikes  # noqa: E402
from xbar.experiments.config import load_config  # noqa: E402
from xbar.experiments.netexport import learnt_images  # noqa: E402
from xbar.spice import INSTALL_HINT, find_program  # noqa: E402
from xbar.spice.network import network_netlist  # noqa: E402
from xbar.spice.raw import read_raw  # noqa: E402


def image_range(text: str) -> list[int]:
    """``"0-19"`` or ``"3"`` or ``"0,5,7"`` as a list of image indices."""
    out: list[int] = []
    for part in text.split(","):
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise argparse.ArgumentTypeError(f"--images: {part!r} is not K or K-L")
        lo = int(m.group(1))
        hi = int(m.group(2)) if m.group(2) else lo
        if hi < lo:
            raise argparse.ArgumentTypeError(f"--images: {part!r} runs backwards")
        out.extend(range(lo, hi + 1))
    return list(dict.fromkeys(out))  # each image once


def one_rule_config(path: Path, rule: str, seed: int, folder: Path) -> Path:
    """A copy of the config at ``path`` with one rule, one seed and no ideal comparison."""
    text = path.read_text()
    text = re.sub(r"(?m)^rules\s*=.*$", f'rules = ["{rule}"]', text, count=1)
    text = re.sub(r"(?m)^seeds\s*=.*$", f"seeds = [{seed}]", text, count=1)
    text = re.sub(r"(?m)^compare_ideal\s*=.*$", "compare_ideal = false", text, count=1)
    data = re.search(r'(?m)^source\s*=\s*"([^"]+)"', text)
    if data and ":" in data.group(1) and not data.group(1).startswith("digits"):
        kind, rel = data.group(1).split(":", 1)  # a data path relative to the config's folder
        text = text.replace(data.group(0), f'source = "{kind}:{(path.parent / rel).resolve()}"')
    out = folder / "config.toml"
    out.write_text(text)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--images", type=image_range, default=image_range("0-19"))
    ap.add_argument("--config", type=Path, default=REPO / "examples" / "sequential_digits_sno.toml")
    ap.add_argument("--rule", default="asp")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2, help="ngspice processes at once")
    args = ap.parse_args(argv)
    if args.workers < 1:
        ap.error(f"--workers must be >= 1, got {args.workers}")
    ngspice = find_program()
    if ngspice is None:
        print(f"skipped: ngspice is not available ({INSTALL_HINT})")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cfg = load_config(one_rule_config(args.config, args.rule, args.seed, folder))
        images = learnt_images(cfg, args.images)

        def run(im):
            cir, raw = folder / f"n{im.image}.cir", folder / f"n{im.image}.raw"
            cir.write_text(network_netlist(im.circuit).render())
            t0 = time.perf_counter()
            proc = subprocess.run(
                [str(ngspice), "-b", "-r", str(raw), str(cir)], capture_output=True, text=True
            )
            if proc.returncode != 0:
                raise RuntimeError(
                    f"ngspice failed on image {im.image} (exit {proc.returncode}): "
                    f"{proc.stderr.strip()[-2000:]}"
                )
            wall = time.perf_counter() - t0
            (plot,) = [p for p in read_raw(raw) if "transient" in p.plotname.lower()]
            return compare_spikes(im, plot), wall, cir.stat().st_size

        same = equal = near = total = 0
        walls, sizes = [], []
        with ThreadPoolExecutor(args.workers) as pool:
            for im, (r, wall, size) in zip(images, pool.map(run, images), strict=True):
                xs, sp = r["xbar"], r["spice"]
                print(
                    f"image={im.image} spikes xbar={xs.tolist()} spice={sp.tolist()} "
                    f"winner_xbar={r['winner_xbar']} winner_spice={r['winner_spice']} "
                    f"max_dt_ms={r['max_dt_ms']:.3f}",
                    flush=True,
                )
                same += int(r["winner_xbar"] == r["winner_spice"])
                equal += int(np.sum(sp == xs))
                near += int(np.sum(np.abs(sp - xs) <= 1))
                total += xs.size
                walls.append(wall)
                sizes.append(size)
    print(
        f"images={len(images)} same_winner={same} counts_equal={equal}/{total} "
        f"counts_within_1={near}/{total} netlist_kB={np.mean(sizes) / 1e3:.0f} "
        f"ngspice_s_per_image={np.mean(walls):.1f}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

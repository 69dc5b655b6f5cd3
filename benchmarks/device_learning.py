"""Benchmark: training speed of the network on device synapses against ideal synapses.

    python benchmarks/device_learning.py [--n-train 300] [--n-nodal 20] [--n-exc 100] [--repeats 3]
        [--decay pulses|commanded] [--normalise gain|program]

Trains the Diehl & Cook network with ASP (N excitatory neurons, 784 MNIST inputs from
../shared/data/mnist, the same initial weights and input spikes) three ways, in one run:

* ``ideal`` -- floating-point weights (the compiled ideal path);
* ``device`` -- every synapse an ``sno_synapse`` cell of a reference-mapped crossbar
  (784 x 101), ideal read, open-loop pulse programming, noiseless card, the decay phase
  by leak pulses (``--decay commanded``: the exact exponential), the column normalisation
  by each column's digital gain (``--normalise program``: by reprogramming the cells),
  pulse records off;
* ``device_nodal`` -- the same with the exact nodal read of one 784 x 101 array with
  2.5 ohm wires (1 ohm driver and sense), the transfer matrix recomputed at every training
  image;
* ``device_tiled`` -- the same split over 196-row tiles (four 196 x 101 arrays), each
  refreshed at every training image and calibrated once.

Prints one line ``images_per_s ideal=... device=... device_nodal=... device_tiled=...
ratio_device=...`` (numba compilation excluded by a warm-up image; the nodal rates include
the refresh), then the programming and decay pulses and the programming energy per image of
the device run under each normalisation (``normalise_program``, ``normalise_gain``): what
a normalisation by gain saves.  The
ideal and device runs alternate ``--repeats`` times and each reports its best rate (the run
least disturbed by other work on the machine, as :mod:`timeit` does), so the ratio compares
like with like on a shared machine.
Exits 0 with a message when ../shared/data/mnist is absent.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(REPO))

from xbar.data import load_mnist  # noqa: E402
from xbar.learning import ASPParams  # noqa: E402
from xbar.snn import Network, NetworkParams  # noqa: E402
from xbar.synapses import DeviceSynapses, IdealWeights, synapse_config  # noqa: E402

NODAL = {
    "read": "nodal",
    "r_wire_row": 2.5,
    "r_wire_col": 2.5,
    "r_driver": 1.0,
    "r_sense": 1.0,
    "refresh": "image",
}
TILED = {**NODAL, "tile_rows": 196, "calibrate": "once"}


def rate(
    kind: str,
    images: np.ndarray,
    data,
    n_exc: int,
    seed: int,
    decay: str = "pulses",
    normalise: str = "gain",
) -> tuple[float, float, float]:
    """Training images per second of one configuration (after a one-image warm-up), and the
    programming and decay pulses and programming energy per timed image (0 on ideal
    synapses)."""
    params = NetworkParams(n_exc=n_exc)
    resolved = params.resolve(data.n_pixels, data.mean_fill)
    w0 = IdealWeights.random(data.n_pixels, n_exc, rng=np.random.default_rng(seed)).weights()
    if kind == "ideal":
        store = IdealWeights(w0)
    else:
        table = {
            "card": "sno_synapse",
            "mapping": "reference",
            "record_pulses": False,
            "decay": decay,
            "normalise": normalise,
        }
        if kind == "device_nodal":
            table.update(NODAL)
        if kind == "device_tiled":
            table.update(TILED)
        cfg = synapse_config(table, source="device_learning.py", base_dir=None)
        store = DeviceSynapses(cfg, w0, w_base=resolved.column_total / data.n_pixels, rng=seed)
    net = Network(
        params,
        data.n_pixels,
        data.max_intensity,
        ASPParams.from_preset("tuned"),  # the preset the README numbers were measured with
        rng=np.random.default_rng(seed),
        store=store,
        mean_fill=data.mean_fill,
    )
    rng = np.random.default_rng(seed + 1)
    net.train(images[:1], rng=rng)  # compile
    before = store.counters() if kind != "ideal" else None
    t0 = time.perf_counter()
    net.train(images[1:], rng=rng)
    per_s = (len(images) - 1) / (time.perf_counter() - t0)
    if before is None:
        return per_s, 0.0, 0.0
    d = store.counters().minus(before)
    k = len(images) - 1
    return per_s, (d.pulses_program + d.pulses_decay) / k, d.e_program_J / k


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n-train", type=int, default=300, help="images for ideal and device")
    ap.add_argument("--n-nodal", type=int, default=20, help="images for device_nodal")
    ap.add_argument("--n-exc", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--decay",
        choices=("pulses", "commanded"),
        default="pulses",
        help="the device runs' [synapses] decay (default pulses)",
    )
    ap.add_argument(
        "--normalise",
        choices=("gain", "program"),
        default="gain",
        help="the device runs' [synapses] normalise (default gain)",
    )
    ap.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="alternating ideal/device runs; the best of each is reported",
    )
    ap.add_argument("--mnist", type=Path, default=REPO.parent / "shared" / "data" / "mnist")
    args = ap.parse_args(argv)
    if not args.mnist.is_dir():
        print(f"skipped: MNIST not found at {args.mnist} (expected ../shared/data/mnist)")
        return 0
    data = load_mnist(args.mnist)
    images = data.images[: max(args.n_train, args.n_nodal) + 1]
    if args.repeats < 1:
        ap.error(f"--repeats must be >= 1, got {args.repeats}")
    r_ideal = r_device = 0.0
    train = images[: args.n_train + 1]
    for _ in range(args.repeats):
        r_ideal = max(r_ideal, rate("ideal", train, data, args.n_exc, args.seed)[0])
        r, pulses, energy = rate(
            "device", train, data, args.n_exc, args.seed, args.decay, args.normalise
        )
        r_device = max(r_device, r)
    nodal_images = images[: args.n_nodal + 1]
    opts = (data, args.n_exc, args.seed, args.decay, args.normalise)
    r_nodal = rate("device_nodal", nodal_images, *opts)[0]
    r_tiled = rate("device_tiled", nodal_images, *opts)[0]
    print(
        f"images_per_s ideal={r_ideal:.1f} device={r_device:.1f} device_nodal={r_nodal:.2f} "
        f"device_tiled={r_tiled:.2f} ratio_device={r_device / r_ideal:.3f}"
    )
    other = "program" if args.normalise == "gain" else "gain"
    _, pulses_o, energy_o = rate("device", train, data, args.n_exc, args.seed, args.decay, other)
    per = {args.normalise: (pulses, energy), other: (pulses_o, energy_o)}
    for name in ("program", "gain"):
        p, e = per[name]
        print(f"normalise_{name} pulses_per_image={p:.0f} e_program_per_image_J={e:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""``xbar netlist DIR/config.toml --network ...`` and ``xbar netlist compare``.

The first writes the transient netlist of a device run's learnt network presented one test
image (:mod:`xbar.experiments.netexport`, :func:`xbar.spice.network.network_netlist`); the
second reads ngspice's raw file of that netlist and compares its excitatory spikes with
xbar's.  Both run the run's ``(rule, seed)`` again up to the end of ``--task`` (same config
and seed, same network).  Exit status 2 for a bad selector, image or raw file.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from xbar.errors import ConfigError, DataError

#: Bytes of netlist per input spike (four PWL points) and per neuron (its subcircuits,
#: amplifier and synapses), for the size estimate.
BYTES_PER_SPIKE = 100
BYTES_PER_NEURON = 600


#: How ``--arrays`` writes the tiles: at circuit level, or as their exact transfer matrices.
ARRAYS = ("circuit", "transfer")


def add_selectors(p: argparse.ArgumentParser, *, network_help: str) -> None:
    """The options that pick a run's network and test image (shared by both commands)."""
    p.add_argument("--network", action="store_true", help=network_help)
    p.add_argument(
        "--task",
        type=int,
        metavar="T",
        help="with --network: the network after task T (from 0; default: the last task)",
    )
    p.add_argument(
        "--image",
        type=int,
        metavar="K",
        help="with --network: test image K, among the test images the run evaluates after "
        "--task (from 0); required with --network",
    )
    p.add_argument(
        "--arrays",
        choices=ARRAYS,
        help="with --network: 'circuit' writes every array with its cells and wires, "
        "'transfer' every array as its exact transfer matrix (one VCCS a cell; no wire nodes), "
        "except the --tile one (default: circuit, or transfer with --tile)",
    )


def register_compare(subparsers) -> None:
    """Add ``netlist-compare``, which ``xbar netlist compare`` reaches (:mod:`xbar.cli`)."""
    cmp = subparsers.add_parser(
        "netlist-compare",
        prog="xbar netlist compare",
        help="(xbar netlist compare) compare ngspice's run of a --network netlist with xbar",
        description="Read ngspice's raw file of the netlist `xbar netlist CONFIG --network "
        "...` wrote (run as `ngspice -b -r NET.raw NET.cir`) and print one line: the spike "
        "counts of every excitatory neuron in xbar and in SPICE, each one's winner (most "
        "spikes; of a tie, the first to fire; -1 when none fired) and the largest "
        "spike-time difference of matched spikes, ms.",
    )
    cmp.add_argument("config", type=Path, metavar="CONFIG", help="the device run's config.toml")
    add_selectors(cmp, network_help="compare a network netlist (the only kind compared)")
    cmp.add_argument("--rule", metavar="RULE", help="the run's rule (default: its first)")
    cmp.add_argument("--seed", type=int, metavar="SEED", help="the run's seed (default: its first)")
    cmp.add_argument(
        "--tile",
        type=int,
        metavar="K",
        help="the --tile the netlist was written with (default: none, every tile at circuit level)",
    )
    cmp.add_argument(
        "--raw", type=Path, required=True, metavar="RAW", help="ngspice's raw file; required"
    )
    cmp.set_defaults(func=cmd_compare)


def _learnt(args: argparse.Namespace):
    from xbar.experiments.config import load_config
    from xbar.experiments.netexport import learnt_images

    if not args.network:
        raise ConfigError("give --network (the only netlist compared)", field="--network")
    if args.image is None:
        raise ConfigError("--network needs --image K (a test image)", field="--image")
    cfg = load_config(args.config)
    (im,) = learnt_images(
        cfg,
        [args.image],
        rule=args.rule,
        seed=args.seed,
        task=args.task,
        tile=args.tile,
        reduce=None if args.arrays is None else args.arrays == "transfer",
        source=str(args.config),
    )
    return cfg, im


def cmd_network_netlist(args: argparse.Namespace) -> int:
    """``xbar netlist DIR/config.toml --network --image K --out NET.cir``."""
    from xbar.commands.netsize import check_max_mb, check_netlist_size
    from xbar.spice.network import network_netlist

    if args.out.resolve() == args.config.resolve():
        raise ConfigError("--out would overwrite the config", source=str(args.out), field="--out")
    check_max_mb(args.max_mb)  # before the run is trained again
    _, im = _learnt(args)
    c = im.circuit
    spikes = sum(s.size for s in c.input_steps)
    cells = sum(t.g_S.size for t in c.tiles)  # a reduced tile: one VCCS line a cell
    check_netlist_size(
        cells, 1, BYTES_PER_SPIKE * spikes * len(c.tiles) + BYTES_PER_NEURON * c.n_exc, args.max_mb
    )
    text = network_netlist(c).render()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
    print(
        f"wrote {args.out}: {len(c.tiles)} array(s){_reduced(c)}, {c.n_inputs} inputs, "
        f"{c.n_exc} excitatory neurons, test image {im.image} (class {im.label}), {spikes} "
        f"input spikes in {c.t_present_s:g} s; xbar's spikes {im.counts.tolist()}; run it with: "
        f"ngspice -b -r {args.out.with_suffix('.raw')} {args.out}"
    )
    return 0


def _reduced(c) -> str:
    """How many of the circuit's tiles are written as their transfer matrices ('' if none)."""
    n = len(c.reduced_tiles)
    return f" ({n} as transfer matrices)" if n else ""


def winner(counts: np.ndarray, times) -> int:
    """The neuron with the most spikes; of several, the one that fired first (-1: none
    fired)."""
    counts = np.asarray(counts)
    if counts.size == 0 or counts.max() == 0:
        return -1
    best = np.flatnonzero(counts == counts.max())
    return int(best[np.argmin([times[j][0] for j in best])])


def compare_spikes(im, plot) -> dict:
    """xbar's spikes of ``im`` (a :class:`~xbar.experiments.netexport.LearntImage`) against a
    raw plot of its netlist: counts, winners, the largest difference of matched spike times.

    Raises
    ------
    DataError
        The plot is not a transient of this netlist (field ``--raw``).
    """
    from xbar.spice.network import spike_times

    title = im.circuit.title
    if plot.title.strip().lower() != title.strip().lower():
        raise DataError(
            f"is the raw file of another netlist (title {plot.title!r}; the netlist of these "
            f"selectors is titled {title!r})",
            field="--raw",
        )
    try:
        t = plot.vector("time")
        latches = [plot.vector(f"v(spk_e_{j})") for j in range(im.circuit.n_exc)]
    except KeyError as exc:
        raise DataError(f"lacks a vector of the network netlist ({exc})", field="--raw") from None
    spice = [spike_times(t, q) for q in latches]
    xbar_counts = im.counts
    spice_counts = np.array([s.size for s in spice])
    dts = [
        np.max(np.abs(a[: min(a.size, b.size)] - b[: min(a.size, b.size)]))
        for a, b in zip(im.spike_times_s, spice, strict=True)
        if min(a.size, b.size)
    ]
    return {
        "xbar": xbar_counts,
        "spice": spice_counts,
        "winner_xbar": winner(xbar_counts, im.spike_times_s),
        "winner_spice": winner(spice_counts, spice),
        "max_dt_ms": 1e3 * max(dts) if dts else float("nan"),
    }


def cmd_compare(args: argparse.Namespace) -> int:
    """``xbar netlist compare DIR/config.toml --network ... --image K --raw NET.raw``."""
    from xbar.spice.raw import read_raw

    if not args.raw.is_file():
        raise DataError("raw file not found", source=str(args.raw), field="--raw")
    try:
        plots = read_raw(args.raw)
    except (DataError, ValueError, IndexError, UnicodeDecodeError) as exc:
        raise DataError(
            f"is not an ngspice raw file ({exc})", source=str(args.raw), field="--raw"
        ) from None
    tran = [p for p in plots if "transient" in p.plotname.lower()]
    if not tran:
        raise DataError("holds no transient analysis", source=str(args.raw), field="--raw")
    _, im = _learnt(args)
    try:
        r = compare_spikes(im, tran[-1])
    except DataError as exc:
        raise DataError(str(exc), source=str(args.raw), field="--raw") from None
    print(
        f"spikes xbar={r['xbar'].tolist()} spice={r['spice'].tolist()} "
        f"winner_xbar={r['winner_xbar']} winner_spice={r['winner_spice']} "
        f"max_dt_ms={r['max_dt_ms']:.3f}"
    )
    return 0

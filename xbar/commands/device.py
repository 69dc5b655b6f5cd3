"""``xbar devices`` and ``xbar device simulate|pulses|fit``."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import time
from pathlib import Path

import numpy as np

from xbar import __version__
from xbar.commands.argtypes import non_negative_int, positive_int
from xbar.devices.cards import Card, Variability, load_card, shipped_cards
from xbar.devices.cells import CellArray
from xbar.devices.protocol import parse_protocol
from xbar.errors import CardError
from xbar.tomlwrite import dumps

FLOAT_FORMAT = "%.15g"


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``devices`` and ``device ...`` to the ``xbar`` parser."""
    p = subparsers.add_parser("devices", help="list the shipped device model cards")
    p.set_defaults(func=cmd_devices)

    dev = subparsers.add_parser("device", help="simulate, pulse and fit device cells")
    sub = dev.add_subparsers(dest="device_command", metavar="ACTION")
    dev.set_defaults(func=lambda args: (dev.print_help(), 2)[1])

    sim = sub.add_parser("simulate", help="run a condition protocol on cells of a card")
    sim.add_argument("card", metavar="CARD", help="shipped card name (see `xbar devices`) or path")
    sim.add_argument(
        "--protocol",
        required=True,
        metavar="SPEC",
        help="comma-separated CONDITION:DURATION items (ms, s, min, h) and N*(...), "
        "e.g. '15*(h2:30min,air:10min)'",
    )
    sim.add_argument("--out", required=True, type=Path, metavar="DIR")
    sim.add_argument(
        "--cells",
        type=positive_int,
        metavar="N",
        help="simulate N cells sampled with the card's variability (default: one nominal cell)",
    )
    sim.add_argument(
        "--seed", type=non_negative_int, default=0, metavar="S", help="random seed (default 0)"
    )
    sim.add_argument(
        "--points",
        type=positive_int,
        default=60,
        metavar="K",
        help="linear samples per phase in trace.csv (default 60)",
    )
    sim.add_argument("--overwrite", action="store_true",
                     help="replace an earlier device run's results in DIR")
    sim.set_defaults(func=cmd_simulate)

    pul = sub.add_parser("pulses", help="apply P potentiating then D depressing pulses")
    pul.add_argument("card", metavar="CARD")
    pul.add_argument("--potentiate", required=True, type=non_negative_int, metavar="P")
    pul.add_argument("--depress", required=True, type=non_negative_int, metavar="D")
    pul.add_argument("--out", required=True, type=Path, metavar="DIR")
    pul.add_argument("--cells", type=positive_int, metavar="N")
    pul.add_argument("--seed", type=non_negative_int, default=0, metavar="S")
    pul.add_argument("--overwrite", action="store_true",
                     help="replace an earlier device run's results in DIR")
    pul.set_defaults(func=cmd_pulses)

    fit = sub.add_parser("fit", help="fit relaxation data to the SNO kinetics and write a card")
    fit.add_argument(
        "data",
        type=Path,
        metavar="DATA.csv",
        help="CSV with columns time_s,condition,conductance_S in time order",
    )
    fit.add_argument("--out", required=True, type=Path, metavar="CARD.toml")
    fit.add_argument(
        "--template",
        default="sno_gas",
        metavar="CARD",
        help="card whose conditions and targets to keep (default sno_gas)",
    )
    fit.set_defaults(func=cmd_fit)


def cmd_devices(args: argparse.Namespace) -> int:
    """Print one line per shipped card."""
    for path in shipped_cards():
        try:
            card = load_card(path)
        except CardError as exc:
            print(f"{path.stem:<12} INVALID: {exc}")
            continue
        print(f"{card.name:<12} {card.model:<5} {card.card.description}")
    return 0


def nominal(card: Card) -> Card:
    """The card with every variability switched off (the nominal device)."""
    return dataclasses.replace(card, variability=Variability())


def _cells_for(card: Card, n: int | None, seed: int) -> CellArray:
    if n is None:
        return CellArray.create(nominal(card), (1,), rng=seed)
    return CellArray.create(card, (n,), rng=seed)


#: What ``xbar device simulate`` and ``xbar device pulses`` write into their folder.
DEVICE_RUN_FILES = ("trace.csv", "cycles.csv", "trace.png", "pulses.csv", "pulses.png",
                    "run.toml", "card.toml")


def _prepare_out(out: Path, overwrite: bool) -> None:
    """Refuse a folder holding an earlier device run unless ``overwrite`` (then remove that
    run's files)."""
    from xbar.errors import ConfigError

    earlier = [n for n in DEVICE_RUN_FILES if (out / n).exists()]
    if not earlier:
        return
    if not overwrite:
        raise ConfigError(f"holds an earlier run's results ({', '.join(earlier[:3])}); use "
                          "another --out or --overwrite to replace them", source=str(out))
    for n in earlier:
        (out / n).unlink()


def _check_size(n_values: float, what: str, option: str) -> None:
    """Refuse a table of ``n_values`` float64 values (times a few working copies) that would
    not fit in memory."""
    from xbar.resources import check_fits

    check_fits(8 * 8 * n_values, f"simulating {what}", source=option)


def _write_run_info(out: Path, card: Card, argv: list[str], **fields) -> None:
    info = {
        "xbar": {"version": __version__, "command": shlex.join(["xbar", *argv])},
        "run": {"card": card.source, **{k: v for k, v in fields.items() if v is not None}},
    }
    (out / "run.toml").write_text(dumps(info, header="How these results were made."), "utf-8")
    (out / "card.toml").write_text(Path(card.source).read_text("utf-8"), "utf-8")


def cmd_simulate(args: argparse.Namespace) -> int:
    """``xbar device simulate``: trace.csv, cycles.csv, trace.png."""
    from xbar.devices.plots import plot_trace
    from xbar.devices.simulate import simulate_protocol

    card = load_card(args.card)
    n_cells = args.cells or 1
    _check_size(float(n_cells) * 40, f"{n_cells} cells", "--cells")
    cells = _cells_for(card, args.cells, args.seed)
    phases = parse_protocol(args.protocol, conditions=cells.conditions)
    _check_size(float(n_cells) * len(phases) * (args.points + 20) * 6,
                f"{n_cells} cells x {len(phases)} phases x {args.points} points", "--points")
    _prepare_out(args.out, args.overwrite)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    trace, cycles = simulate_protocol(cells, phases, points_per_phase=args.points)
    if args.cells is None:
        trace = trace.drop(columns="cell")
        cycles = cycles.drop(columns="cell")
    trace.to_csv(args.out / "trace.csv", index=False, float_format=FLOAT_FORMAT)
    cycles.to_csv(args.out / "cycles.csv", index=False, float_format=FLOAT_FORMAT)
    stimulus = card.sno.stimulus if card.model == "sno" else None
    plot_trace(
        trace.assign(cell=trace.get("cell", 0)),
        phases,
        stimulus,
        args.out / "trace.png",
        title=f"{card.name}: " + (args.protocol if len(args.protocol) <= 80
                                  else args.protocol[:77] + "..."),
    )
    _write_run_info(
        args.out, card, args.argv, protocol=args.protocol, cells=args.cells, seed=args.seed
    )
    n_cells = args.cells or 1
    print(
        f"{card.name}: {len(phases)} phases, {sum(p.duration_s for p in phases):g} s, "
        f"{n_cells} cell(s) in {time.perf_counter() - t0:.2f} s -> {args.out}"
    )
    if len(cycles):
        first = cycles[cycles.get("cell", 0) == 0] if "cell" in cycles else cycles
        deltas = np.round(first["delta"].to_numpy(), 4)
        shown = " ".join(map(str, deltas[:20])) + (f" ... ({len(deltas)} phases, all in "
                                                   "cycles.csv)" if len(deltas) > 20 else "")
        print(f"response per {stimulus} phase: {shown}")
    return 0


def cmd_pulses(args: argparse.Namespace) -> int:
    """``xbar device pulses``: pulses.csv and pulses.png."""
    from xbar.devices.plots import plot_pulses
    from xbar.devices.simulate import pulse_train

    card = load_card(args.card)
    n_cells = args.cells or 1
    _check_size(float(n_cells) * (args.potentiate + args.depress + 1) * 6,
                f"{n_cells} cells x {args.potentiate + args.depress} pulses", "--potentiate")
    cells = _cells_for(card, args.cells, args.seed)
    cells.require_pulses()
    _prepare_out(args.out, args.overwrite)
    args.out.mkdir(parents=True, exist_ok=True)
    table = pulse_train(cells, args.potentiate, args.depress)
    plot_pulses(table, args.out / "pulses.png", title=card.name)
    if args.cells is None:
        table = table.drop(columns="cell")
    table.to_csv(args.out / "pulses.csv", index=False, float_format=FLOAT_FORMAT)
    _write_run_info(
        args.out,
        card,
        args.argv,
        potentiate=args.potentiate,
        depress=args.depress,
        cells=args.cells,
        seed=args.seed,
    )
    g = table["conductance_S"].to_numpy()
    print(
        f"{card.name}: {args.potentiate} + {args.depress} pulses, conductance "
        f"{g.min():.4g} .. {g.max():.4g} S -> {args.out}"
    )
    return 0


def cmd_fit(args: argparse.Namespace) -> int:
    """``xbar device fit``: a fitted card and its per-phase table."""
    from xbar.devices.fit import fit_relaxation, write_fit
    from xbar.errors import ConfigError

    fit_csv_path = args.out.with_name(args.out.stem + ".fit.csv")
    for out in (args.out, fit_csv_path):
        for inp in (args.data, Path(args.template) if args.template else None):
            if inp is not None and Path(inp).exists() and out.resolve() == Path(inp).resolve():
                raise ConfigError(f"--out would overwrite the input {inp}", source=str(args.out),
                                  field="--out")
    template = load_card(args.template)
    import sys

    result = fit_relaxation(args.data, template=template, name=args.out.stem,
                            progress=sys.stderr.isatty())
    card_path, fit_csv = write_fit(result, args.out, data_name=args.data.name)
    print(
        f"fitted {len(result.phases)} phases, RMS response residual "
        f"{result.rms_residual:.3g} -> {card_path}, {fit_csv}"
    )
    for cond, c in result.card.sno.conditions.items():
        print(f"  {cond}: k_fast = {c.k_fast_per_s:.4g} /s, k_slow = {c.k_slow_per_s:.4g} /s")
    for key, err in result.poorly_determined.items():
        print(
            f"  note: {key} is poorly determined by these data (relative standard error "
            f"{100 * err:.3g}%); longer phases of that condition would pin it down"
        )
    return 0

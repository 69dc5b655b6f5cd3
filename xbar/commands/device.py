"""``xbar devices`` and ``xbar device simulate|pulses|fit|derive``.

``simulate`` and ``pulses`` leave the project's run record in ``--out DIR``
(:mod:`xbar.records`): ``config.toml`` is the card used, as a TOML card that the
same command takes back, and ``run.json`` the command line, version, hash and the
run's options (protocol, cells, seed, ...).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

from xbar.commands.argtypes import (
    ACTION_METAVAR,
    add_out,
    add_overwrite,
    add_seed,
    non_negative_int,
    positive_int,
    positive_seconds,
)
from xbar.commands.csvout import write_csv
from xbar.devices.cards import Card, Variability, load_card, shipped_cards
from xbar.devices.cells import KERNELS, CellArray
from xbar.devices.model import check_pulses
from xbar.devices.protocol import parse_protocol
from xbar.errors import CardError
from xbar.records import RECORD_FILES, prepare_out, refuse_input_targets, write_record

#: Where ``xbar device pulses`` starts: ``--start`` choices.
START_CHOICES = ("auto", "initial", "mid")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``devices`` and ``device ...`` to the ``xbar`` parser."""
    p = subparsers.add_parser(
        "devices",
        help="list the shipped device model cards: model, conditions, whether they take pulses",
        description="One row per shipped card: its name, model, the conditions `xbar device "
        "simulate --protocol` accepts, whether `xbar device pulses` can drive it, and its "
        "description.",
    )
    p.set_defaults(func=cmd_devices)

    dev = subparsers.add_parser("device", help="simulate, pulse and fit device cells")
    sub = dev.add_subparsers(dest="device_command", metavar=ACTION_METAVAR)
    dev.set_defaults(func=lambda args: (dev.print_help(), 2)[1])

    sim = sub.add_parser(
        "simulate",
        help="run a condition protocol on cells of a card",
        description="Run a condition protocol on one nominal cell (or --cells N sampled cells) "
        "of CARD; write DIR/trace.csv, DIR/cycles.csv, DIR/trace.png and the run record "
        "DIR/config.toml (the card) and DIR/run.json.",
    )
    sim.add_argument(
        "card", metavar="CARD", help="shipped card name (see `xbar devices`) or a card file"
    )
    sim.add_argument(
        "--protocol",
        required=True,
        metavar="SPEC",
        help="comma-separated CONDITION:DURATION items (ms, s, min, h) and N*(...), "
        "e.g. '15*(h2:30min,air:10min)'; required",
    )
    add_out(sim)
    sim.add_argument(
        "--cells",
        type=positive_int,
        metavar="N",
        help="simulate N cells sampled with the card's variability; trace.csv gets a cell "
        "column (default: one nominal cell, no cell column)",
    )
    add_seed(sim, "the sampled cells")
    sim.add_argument(
        "--points",
        type=positive_int,
        default=60,
        metavar="K",
        help="linear samples per phase in trace.csv (log-spaced early samples are added)",
    )
    add_overwrite(sim, "device run")
    sim.set_defaults(func=cmd_simulate)

    pul = sub.add_parser(
        "pulses",
        help="apply P potentiating then D depressing pulses",
        description="Apply P potentiating then D depressing gate/programming pulses to one "
        "nominal cell (or --cells N sampled cells) of CARD, with --interval seconds under the "
        "card's rest condition between pulses; write DIR/pulses.csv, DIR/pulses.png and the "
        "run record DIR/config.toml (the card) and DIR/run.json.",
    )
    pul.add_argument(
        "card", metavar="CARD", help="shipped card name (see `xbar devices`) or a card file"
    )
    pul.add_argument(
        "--potentiate",
        required=True,
        type=non_negative_int,
        metavar="P",
        help="number of potentiating (conductance up) pulses, applied first; required",
    )
    pul.add_argument(
        "--depress",
        required=True,
        type=non_negative_int,
        metavar="D",
        help="number of depressing (conductance down) pulses, applied after; required",
    )
    add_out(pul)
    pul.add_argument(
        "--cells",
        type=positive_int,
        metavar="N",
        help="pulse N cells sampled with the card's variability; pulses.csv gets "
        "a cell column (default: one nominal cell, no cell column)",
    )
    add_seed(pul, "the sampled cells and the cycle noise")
    pul.add_argument(
        "--interval",
        type=positive_seconds,
        metavar="SECONDS",
        help="time between one pulse's end and the next pulse, spent relaxing "
        "under the card's rest condition; seconds (0.002) or with a unit (2ms), "
        "> 0 (default: none, pulses back to back)",
    )
    pul.add_argument(
        "--start",
        choices=START_CHOICES,
        default="auto",
        metavar="WHERE",
        help="the state the train starts from: 'initial' (the card's initial "
        "state), 'mid' (driven by pulses to the middle of the conductance window "
        "first) or 'auto' (mid when the initial state is at the top of the "
        "window, where potentiating pulses cannot act, e.g. a pristine sno_gated "
        "cell; else initial); default: auto",
    )
    add_overwrite(pul, "device run")
    pul.set_defaults(func=cmd_pulses)

    fit = sub.add_parser(
        "fit",
        help="fit relaxation or pulse-response data to a card's model and write a card",
        description="Fit measured relaxation data (time_s,condition,conductance_S) to the "
        "two-reservoir SNO kinetics of the template card; write the fitted card CARD.toml and "
        "CARD.fit.csv (one double-exponential fit per phase). Data with a cell column (the "
        "trace.csv of `xbar device simulate --cells N`) are fitted cell by cell, each cell "
        "being one device: CARD.cell<K>.toml and CARD.cell<K>.fit.csv per cell, and "
        "CARD.cells.csv with one row of fitted values per cell (the device-to-device spread); "
        "CARD.toml itself is not written then. A mean trace is not fitted: the mean of cells "
        "with different rates follows no one device's kinetics. Pulse-response data "
        "(pulse,polarity,conductance_S and optionally cell: what `xbar device pulses` writes) "
        "are fitted cell by cell to the template's pulse law (RRAM dg_pot_S, dg_dep_S, nl_pot, "
        "nl_dep; SNO the doping and undoping conditions' rates of a derived synapse card, or the "
        "gate's k0_fast_per_s, k0_slow_per_s; spin tau0_s) at the template's "
        "[pulse] amplitude and width: CARD.toml holds the cells' median as nominal values and "
        "their spread as [variability.spread] (lognormal, robust sigma of the logarithms) and "
        "the cycle noise of the steps; CARD.cells.csv one row per cell; CARD.png data and fit.",
    )
    fit.add_argument(
        "data",
        type=Path,
        metavar="DATA",
        help="CSV with columns time_s,condition,conductance_S in time order (and optionally "
        "cell: then one fit per cell), or pulse,polarity,conductance_S (and optionally cell)",
    )
    fit.add_argument(
        "--out",
        required=True,
        type=Path,
        metavar="CARD_TOML",
        help="the fitted card's file (CARD.toml; beside it CARD.fit.csv); required",
    )
    fit.add_argument(
        "--template",
        default="sno_gas",
        metavar="CARD",
        help="card whose conditions, targets and structure the fitted card keeps (for pulse "
        "data: the model, window and pulse; e.g. rram, sno_synapse, spin_dw)",
    )
    fit.set_defaults(func=cmd_fit)

    der = sub.add_parser(
        "derive",
        help="turn an SNO film card into a synapse card: its kinetics, time-compressed",
        description="Write a synapse card from an SNO film card (shipped, e.g. sno_gas, or "
        "written by `xbar device fit`): the film's two reservoirs, amplitudes and targets with "
        "every rate divided by F; its doping condition (sno.stimulus, H2) becomes the doping "
        "pulse (polarity -1) and its undoping condition (sno.rest_condition, air) the undoping "
        "pulse (+1), so that back-to-back pulses of width w are the film's exposure for w/F. "
        "What the film cannot give (retention while the gate floats, pulse width, amplitude "
        "law, conductance scale) is written in [card.assumptions].",
    )
    der.add_argument("card", metavar="CARD", help="the film card: a shipped name or a TOML file")
    der.add_argument(
        "--time-scale",
        required=True,
        type=float,
        metavar="F",
        help="time compression F > 0: one synapse second is 1/F film seconds (the shipped "
        "sno_synapse: F = 1/360000, a 10 us pulse is 3.6 s of gas exposure); required",
    )
    der.add_argument(
        "--out", required=True, type=Path, metavar="SYN_TOML", help="the synapse card; required"
    )
    der.add_argument("--name", default=None, help="the card's name (default: the file's stem)")
    der.add_argument("--width-s", type=float, default=1.0e-5, help="pulse width, s (default 1e-5)")
    der.add_argument(
        "--amplitude-V",
        type=float,
        default=1.0,
        help="pulse amplitude at which a pulse is exactly the film's exposure, V (default 1)",
    )
    der.add_argument(
        "--v-slope-V",
        type=float,
        default=0.25,
        help="voltage of an e-fold change of the rates, V (default 0.25)",
    )
    der.add_argument(
        "--retention-s",
        type=float,
        default=36000.0,
        help="fast-reservoir time constant while the gate floats, s (default 36000: 10 h)",
    )
    der.add_argument(
        "--g-pristine-S",
        type=float,
        default=None,
        help="the synapse's undoped conductance, S (default: the film's)",
    )
    der.add_argument("--overwrite", action="store_true", help="replace an existing SYN_TOML")
    der.set_defaults(func=cmd_derive)


def cmd_derive(args: argparse.Namespace) -> int:
    """``xbar device derive``: a synapse card from a film card."""
    from xbar.devices.cards import card_from_mapping
    from xbar.devices.derive import SynapseAssumptions, synapse_table
    from xbar.errors import ConfigError
    from xbar.tomlwrite import dumps

    film = load_card(args.card)
    refuse_input_targets(args.out.parent, {"card file": film.source}, files=(args.out.name,))
    if args.out.exists() and not args.overwrite:
        raise ConfigError(
            f"{args.out} exists (pass --overwrite to replace it)",
            source=str(args.out),
            field="--out",
        )
    table = synapse_table(
        film,
        args.time_scale,
        name=args.name or args.out.stem,
        assumptions=SynapseAssumptions(
            width_s=args.width_s,
            amplitude_V=args.amplitude_V,
            v_slope_V=args.v_slope_V,
            retention_s=args.retention_s,
            g_pristine_S=args.g_pristine_S,
        ),
    )
    header = (
        f"Synapse card derived from {film.name} by `xbar device derive --time-scale "
        f"{args.time_scale:g}`: the film's two-reservoir kinetics with every rate divided by F.\n"
        "Measured (the source card): amplitudes, targets, the rates' ratios. Assumed: see "
        "[card.assumptions]. The numbers are as good as the source card's: see its own notes."
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(dumps(table, header=header), encoding="utf-8")
    card = card_from_mapping(table, source=str(args.out))
    s = card.sno
    print(f"{card.name}: derived from {film.name}, F = {args.time_scale:g} -> {args.out}")
    for cond in ("dope", "undope", "hold"):
        c = s.conditions[cond]
        tau_f, tau_s = 1 / c.k_fast_per_s, 1 / c.k_slow_per_s
        print(f"  {cond}: tau_fast = {tau_f:.4g} s, tau_slow = {tau_s:.4g} s")
    return 0


def card_summary(card: Card) -> tuple[str, str]:
    """``(conditions, takes pulses)`` of a card as table text: ``"h2, air"``, ``"yes"``/``"no"``."""
    kernel = KERNELS[card.model]
    try:
        check_pulses(kernel, card)
        pulses = "yes"
    except CardError:
        pulses = "no"
    return ", ".join(kernel.conditions(card)), pulses


def devices_table(paths: list[Path]) -> list[str]:
    """The lines of ``xbar devices``: a header and one aligned row per card file."""
    rows = [("CARD", "MODEL", "CONDITIONS", "PULSES", "DESCRIPTION")]
    for path in paths:
        try:
            card = load_card(path)
        except CardError as exc:
            rows.append((path.stem, "?", "-", "-", f"INVALID: {exc}"))
            continue
        conds, pulses = card_summary(card)
        rows.append((card.name, card.model, conds, pulses, card.card.description))
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    return [
        "  ".join(c.ljust(w) for c, w in zip(r[:4], widths, strict=True)) + "  " + r[4]
        for r in rows
    ]


def cmd_devices(args: argparse.Namespace) -> int:
    """Print a table of the shipped cards."""
    for line in devices_table(shipped_cards()):
        print(line.rstrip())
    return 0


def nominal(card: Card) -> Card:
    """The card with every variability switched off (the nominal device)."""
    return dataclasses.replace(card, variability=Variability())


def _cells_for(card: Card, n: int | None, seed: int) -> CellArray:
    if n is None:
        return CellArray.create(nominal(card), (1,), rng=seed)
    return CellArray.create(card, (n,), rng=seed)


#: What ``xbar device simulate`` and ``xbar device pulses`` write into their folder.
DEVICE_RUN_FILES = (
    "trace.csv",
    "cycles.csv",
    "trace.png",
    "pulses.csv",
    "pulses.png",
    *RECORD_FILES,
)


def _prepare_out(out: Path, overwrite: bool, card: Card) -> None:
    """Refuse an ``out`` whose files would replace the card, or that holds an earlier run
    (unless ``overwrite`` and that run was a device run: then remove its files)."""
    refuse_input_targets(out, {"card file": card.source}, files=DEVICE_RUN_FILES)
    prepare_out(out, DEVICE_RUN_FILES, command="xbar device", overwrite=overwrite)


def _check_size(n_values: float, what: str, option: str) -> None:
    """Refuse a table of ``n_values`` float64 values (times a few working copies) that would
    not fit in memory."""
    from xbar.resources import check_fits

    check_fits(8 * 8 * n_values, f"simulating {what}", source=option)


def _write_record(out: Path, card: Card, args: argparse.Namespace, **fields) -> None:
    """The run record: ``config.toml`` is the card, ``run.json`` the command and ``fields``."""
    from xbar.schema import to_mapping

    write_record(
        out,
        to_mapping(card),
        header=f"The card {card.name} as used (from {card.source}); give this file back as "
        f"CARD to rerun: {' '.join(['xbar', 'device', args.device_command])} "
        f"{out / 'config.toml'} ...",
        argv=args.argv,
        card=card.source,
        **fields,
    )


def cmd_simulate(args: argparse.Namespace) -> int:
    """``xbar device simulate``: trace.csv, cycles.csv, trace.png and the run record."""
    from xbar.devices.plots import plot_trace
    from xbar.devices.simulate import simulate_protocol

    card = load_card(args.card)
    n_cells = args.cells or 1
    _check_size(float(n_cells) * 40, f"{n_cells} cells", "--cells")
    cells = _cells_for(card, args.cells, args.seed)
    phases = parse_protocol(args.protocol, conditions=cells.conditions)
    _check_size(
        float(n_cells) * len(phases) * (args.points + 20) * 6,
        f"{n_cells} cells x {len(phases)} phases x {args.points} points",
        "--points",
    )
    _prepare_out(args.out, args.overwrite, card)
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    trace, cycles = simulate_protocol(cells, phases, points_per_phase=args.points)
    if args.cells is None:  # one nominal cell: no cell column (dropped in place, not copied)
        del trace["cell"]
        del cycles["cell"]
    write_csv(trace, args.out / "trace.csv")
    write_csv(cycles, args.out / "cycles.csv")
    stimulus = card.sno.stimulus if card.model == "sno" else None
    plot_trace(
        trace,
        phases,
        stimulus,
        args.out / "trace.png",
        title=f"{card.name}: "
        + (args.protocol if len(args.protocol) <= 80 else args.protocol[:77] + "..."),
    )
    _write_record(
        args.out,
        card,
        args,
        protocol=args.protocol,
        cells=args.cells,
        seed=args.seed,
        points=args.points,
    )
    print(
        f"{card.name}: {len(phases)} phases, {sum(p.duration_s for p in phases):g} s, "
        f"{n_cells} cell(s) in {time.perf_counter() - t0:.2f} s -> {args.out}"
    )
    if len(cycles):
        first = cycles[cycles.get("cell", 0) == 0] if "cell" in cycles else cycles
        deltas = np.round(first["delta"].to_numpy(), 4)
        shown = " ".join(map(str, deltas[:20])) + (
            f" ... ({len(deltas)} phases, all in cycles.csv)" if len(deltas) > 20 else ""
        )
        print(f"response per {stimulus} phase: {shown}")
    return 0


def cmd_pulses(args: argparse.Namespace) -> int:
    """``xbar device pulses``: pulses.csv, pulses.png and the run record."""
    from xbar.devices.plots import plot_pulses
    from xbar.devices.simulate import pulse_train

    card = load_card(args.card)
    n_cells = args.cells or 1
    _check_size(
        float(n_cells) * (args.potentiate + args.depress + 1) * 6,
        f"{n_cells} cells x {args.potentiate + args.depress} pulses",
        "--potentiate",
    )
    cells = _cells_for(card, args.cells, args.seed)
    cells.require_pulses()
    _prepare_out(args.out, args.overwrite, card)
    args.out.mkdir(parents=True, exist_ok=True)
    start = args.start
    if start == "auto":
        g, (_, g_hi) = cells.conductance(), cells.window_S
        start = "mid" if np.all(g >= np.asarray(g_hi) * (1 - 1e-9)) else "initial"
    table = pulse_train(cells, args.potentiate, args.depress, interval_s=args.interval, start=start)
    plot_pulses(table, args.out / "pulses.png", title=card.name)
    if args.cells is None:
        table = table.drop(columns="cell")
    write_csv(table, args.out / "pulses.csv")
    _write_record(
        args.out,
        card,
        args,
        potentiate=args.potentiate,
        depress=args.depress,
        cells=args.cells,
        seed=args.seed,
        interval_s=args.interval,
        start=start,
    )
    g = table["conductance_S"].to_numpy()
    where = "from mid-window" if start == "mid" else "from the initial state"
    print(
        f"{card.name}: {args.potentiate} + {args.depress} pulses {where}"
        + (f", {args.interval:g} s apart" if args.interval else "")
        + f", conductance {g.min():.4g} .. {g.max():.4g} S -> {args.out}"
    )
    return 0


def cmd_fit(args: argparse.Namespace) -> int:
    """``xbar device fit``: a fitted card and its per-phase table (per cell with a cell column)."""
    import sys

    from xbar.devices.fit import (
        cell_table,
        fit_relaxation,
        fit_relaxation_cells,
        has_cell_column,
        header_columns,
        write_fit,
    )
    from xbar.errors import ConfigError

    per_cell = has_cell_column(args.data)
    stem = args.out.stem
    outs = [args.out.with_name(stem + ".fit.csv"), args.out.with_name(stem + ".cells.csv")]
    outs += [args.out, args.out.with_suffix(".png")]
    for out in outs:
        for inp in (args.data, Path(args.template) if args.template else None):
            if inp is not None and Path(inp).exists() and out.resolve() == Path(inp).resolve():
                raise ConfigError(
                    f"--out would overwrite the input {inp}", source=str(args.out), field="--out"
                )
    template = load_card(args.template)
    if {"pulse", "polarity"} <= header_columns(args.data):
        return _fit_pulse_data(args, template)
    if not per_cell:
        result = fit_relaxation(
            args.data, template=template, name=stem, progress=sys.stderr.isatty()
        )
        card_path, fit_csv = write_fit(result, args.out, data_name=args.data.name)
        print(
            f"fitted {len(result.phases)} phases, RMS response residual "
            f"{result.rms_residual:.3g} -> {card_path}, {fit_csv}"
        )
        _print_fit(result)
        return 0
    results = fit_relaxation_cells(
        args.data, template=template, name=stem, progress=sys.stderr.isatty()
    )
    for cell, result in results.items():
        card_path, _ = write_fit(
            result,
            args.out.with_name(f"{stem}.cell{cell}.toml"),
            data_name=f"{args.data.name} (cell {cell})",
        )
        print(
            f"cell {cell}: fitted {len(result.phases)} phases, RMS response residual "
            f"{result.rms_residual:.3g} -> {card_path}"
        )
        _print_fit(result)
    summary = args.out.with_name(stem + ".cells.csv")
    cell_table(results).to_csv(summary, index=False, float_format="%.10g")
    print(f"{len(results)} cells fitted one by one; fitted values per cell -> {summary}")
    return 0


def _fit_pulse_data(args: argparse.Namespace, template) -> int:
    """``xbar device fit`` of pulse-response data: the fitted card, per-cell table, figure."""
    from xbar.devices.fit import read_table
    from xbar.devices.pulsefit import fit_pulses, write_pulse_fit

    frame = read_table(args.data)
    result = fit_pulses(frame, template, source=str(args.data))
    card, cells, png = write_pulse_fit(result, template, frame, args.out, data_name=args.data.name)
    n = len(result.cells)
    print(f"{n} cell{'s' if n != 1 else ''} fitted to the {template.model} pulse law -> {card}")
    for path, value in result.nominal.items():
        sigma = result.spread.get(path)
        print(
            f"  {path} = {value:.4g}" + (f", spread sigma {sigma:.3g}" if sigma is not None else "")
        )
    if result.cycle_noise == result.cycle_noise:
        print(f"  cycle noise (step residuals) {result.cycle_noise:.3g}")
    print(f"  per cell -> {cells}; data and fit -> {png}")
    return 0


def _print_fit(result) -> None:
    for cond, c in result.card.sno.conditions.items():
        print(f"  {cond}: k_fast = {c.k_fast_per_s:.4g} /s, k_slow = {c.k_slow_per_s:.4g} /s")
    for key, err in result.poorly_determined.items():
        print(
            f"  note: {key} is poorly determined by these data (relative standard error "
            f"{100 * err:.3g}%); longer phases of that condition would pin it down"
        )

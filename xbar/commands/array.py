"""``xbar array solve``, ``xbar array irdrop`` and ``xbar netlist``.

Each reads an array config (see :mod:`xbar.array.config`).  ``--out DIR`` also
gets the run record (:mod:`xbar.records`): ``config.toml``, the resolved array
config (absolute paths, the seed), which the same command takes back, and
``run.json`` (version, command line, hash, seed and the command's options), so a
result can be reproduced from its folder.  A folder holding an earlier array run's
results is refused unless ``--overwrite`` (which removes exactly those files), one
holding another command's run always, and so is an ``--out`` whose files would replace
the config or one of its data files.  Exit status: 0 on
success, 2 for a bad config (one line on stderr), 1 when a solve fails
(ngspice missing or failing, Newton not converging).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from xbar.commands.argtypes import ACTION_METAVAR, add_out, add_overwrite
from xbar.commands.netnetwork import add_selectors, cmd_network_netlist, register_compare
from xbar.commands.netsize import NETLIST_MAX_MB, check_netlist_size
from xbar.errors import ConfigError
from xbar.records import RECORD_FILES, prepare_out, refuse_input_targets


def register(subparsers) -> None:
    """Add the ``array`` group and the ``netlist`` command."""
    arr = subparsers.add_parser("array", help="crossbar array reads: nodal, ngspice or ideal")
    sub = arr.add_subparsers(dest="array_command", metavar=ACTION_METAVAR)

    solve = sub.add_parser(
        "solve",
        help="solve every read of a config; write DIR/currents.csv",
        description="Solve every read of the array CONFIG; write DIR/currents.csv "
        "(read,col,current_A) and the run record DIR/config.toml + DIR/run.json.",
    )
    solve.add_argument("config", type=Path, metavar="CONFIG", help="array config (TOML)")
    solve.add_argument(
        "--backend",
        choices=("nodal", "ngspice", "ideal"),
        default="nodal",
        metavar="BACKEND",
        help="'nodal' (the wire network solved here), 'ngspice' (the same "
        "netlist in ngspice) or 'ideal' (no wires: I = V G)",
    )
    add_out(solve)
    add_overwrite(solve, "array run")
    solve.set_defaults(func=cmd_solve)

    ir = sub.add_parser(
        "irdrop",
        help="IR-drop map (V_in - V_cell per cell) and per-column error against the ideal read",
        description="Solve read K of the array CONFIG and map the IR drop of every cell, "
        "V_in - V_cell (the word line's input voltage minus the voltage the cell sees): "
        "DIR/ir_drop.csv (row,col,v_in_V,v_cell_V,drop_V) and DIR/ir_drop.png; the column "
        "currents against the ideal read (no wires): DIR/irdrop.csv and DIR/column_error.png; "
        "and the run record DIR/config.toml + DIR/run.json.",
    )
    ir.add_argument("config", type=Path, metavar="CONFIG", help="array config (TOML)")
    add_out(ir)
    ir.add_argument(
        "--read",
        type=int,
        default=0,
        metavar="K",
        help="the read (row of the voltages file, from 0) to analyse",
    )
    add_overwrite(ir, "array run")
    ir.set_defaults(func=cmd_irdrop)

    arr.set_defaults(func=lambda args: (arr.print_help(), 2)[1])

    net = subparsers.add_parser(
        "netlist",
        help="write the SPICE netlist of one read of an array config, or of a device run's "
        "array with its saved pulses",
        description="Write the netlist of one read of an array CONFIG; or, with --schedule, "
        "the transient netlist of a device run's crossbar (CONFIG is the run's config.toml): "
        "the conductances as replayed up to --from, and the pulses of --cells between --from "
        "and --to as PWL word-line sources (netlist time 0 is --from); or, with --network, "
        "the whole learnt network presented one test image (`xbar netlist compare CONFIG "
        "--network ... --raw NET.raw` then compares ngspice's spikes with xbar's).",
    )
    net.add_argument(
        "config", type=Path, metavar="CONFIG", help="array config, or a device run's config.toml"
    )
    net.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="FILE",
        help="netlist file to write (e.g. read.cir); required",
    )
    net.add_argument(
        "--read",
        type=int,
        default=0,
        metavar="K",
        help="the read (row of the voltages file, from 0) to export",
    )
    net.add_argument(
        "--schedule",
        type=Path,
        metavar="PULSES",
        help="a device run's pulses.parquet: write a transient netlist (default: none, a DC read)",
    )
    net.add_argument(
        "--cells",
        metavar="CELLS",
        help="with --schedule: the cells whose "
        "pulses drive the netlist, R:C,... (row:column of the physical array); "
        "required with --schedule",
    )
    net.add_argument(
        "--from",
        dest="t_from",
        type=float,
        default=0.0,
        metavar="T0",
        help="with --schedule: window start, s of network time (default 0)",
    )
    net.add_argument(
        "--to",
        dest="t_to",
        type=float,
        metavar="T1",
        help="with --schedule: window end, s (default: the last pulse + 1 ms)",
    )
    net.add_argument(
        "--tile",
        type=int,
        metavar="K",
        help="the tile to write, numbered row by row from 0: of an array config's [array] "
        "tile_rows/tile_cols, or with --schedule of a tiled device run (required when "
        "there are several tiles); with --network, the one tile written at circuit level, "
        "every other tile as its exact transfer matrix (default: every tile at circuit level)",
    )
    net.add_argument(
        "--rule",
        metavar="RULE",
        help="with --schedule: the run's rule (default: the first in the schedule); with "
        "--network: the run's rule (default: its first)",
    )
    net.add_argument(
        "--seed",
        type=int,
        metavar="SEED",
        help="with --schedule: the run's seed (default: the first in the schedule); with "
        "--network: the run's seed (default: its first)",
    )
    net.add_argument(
        "--max-mb",
        type=float,
        default=NETLIST_MAX_MB,
        metavar="MB",
        help=f"refuse a netlist estimated above this size, MB (default {NETLIST_MAX_MB:g})",
    )
    add_selectors(
        net,
        network_help="write the transient netlist of a device run's learnt network (CONFIG "
        "is the run's config.toml) presented test --image K: every array with its "
        "conductances after --task, the image's input spikes as PWL word-line pulses, "
        "sense amplifiers and the LIF neurons; compare ngspice's run of it with "
        "`xbar netlist compare` (default: off)",
    )
    net.set_defaults(func=cmd_netlist)
    register_compare(subparsers)


#: What ``xbar array solve`` and ``xbar array irdrop`` leave in their folder; the last two
#: are the names older versions gave the record and the IR-drop map.
ARRAY_RUN_FILES = (
    "currents.csv",
    "irdrop.csv",
    "ir_drop.csv",
    "ir_drop.png",
    "column_error.png",
    *RECORD_FILES,
    "config.resolved.toml",
    "cell_voltage.png",
)


def config_inputs(cfg) -> dict[str, Path]:
    """The input files of an array config by what they are: the config and the data files
    (``cells.conductance_file``, ``read.voltages_file``) or the card file it names."""
    inputs = {"array config": Path(cfg.path)}
    for tab in ("cells", "read"):
        for key, value in cfg.resolved.get(tab, {}).items():
            if key.endswith("_file") or (key == "card" and Path(value).is_absolute()):
                inputs[f"{tab}.{key}"] = Path(value)
    return inputs


def _prepare_out(cfg, args: argparse.Namespace) -> None:
    """Before anything is written: refuse an ``--out`` whose files would replace an input,
    or that holds an earlier run (unless ``--overwrite`` and it was an array run: then
    remove exactly its files)."""
    refuse_input_targets(args.out, config_inputs(cfg), files=ARRAY_RUN_FILES)
    prepare_out(args.out, ARRAY_RUN_FILES, command="xbar array", overwrite=args.overwrite)


def _load(args):
    from xbar.array.config import load_array_config

    cfg = load_array_config(args.config)
    for note in cfg.notes:
        print(f"xbar: warning: {note}", file=sys.stderr)
    return cfg


def _check_read(cfg, k: int) -> None:
    from xbar.errors import ConfigError

    n = cfg.v_V.shape[0]
    if not 0 <= k < n:
        raise ConfigError(
            f"--read {k} is out of range: the voltages file has {n} read(s) (0..{n - 1})",
            source=str(cfg.path),
            field="read.voltages_file",
        )


def _write_record(cfg, args: argparse.Namespace, **fields) -> None:
    """The run record of an array command: ``config.toml`` is the resolved config."""
    from xbar.records import write_record

    write_record(
        args.out,
        cfg.resolved,
        header=f"resolved array config written by xbar from {cfg.path.resolve()}; give it "
        f"back as CONFIG to rerun: xbar array {args.array_command} "
        f"{args.out / 'config.toml'} ...",
        argv=args.argv,
        config_file=str(cfg.path.resolve()),
        seed=cfg.seed,
        **fields,
    )


def _warm_up() -> None:
    """Load the compiled solver kernels (numba cache) so the printed time is the solve's."""
    from xbar.array import CrossbarParams, CrossbarSolver

    CrossbarSolver(CrossbarParams(2, 2, "1R", 1.0, 1.0, 1.0, 1.0), np.full((2, 2), 1e-5)).read(
        np.ones(2)
    )


def _note_fallback(solver) -> None:
    if solver.fallback is not None:
        print(f"xbar: warning: {solver.fallback}", file=sys.stderr)


def _fail(msg: str) -> int:
    print(f"xbar: error: {msg}", file=sys.stderr)
    return 1


def cmd_solve(args: argparse.Namespace) -> int:
    """``xbar array solve CONFIG --backend nodal|ngspice|ideal --out DIR``."""
    from xbar.array import SolverError
    from xbar.array.nodal import ideal_element_read

    cfg = _load(args)
    _prepare_out(cfg, args)
    if args.backend == "nodal":
        _warm_up()
    t0 = time.perf_counter()
    try:
        if args.backend == "ideal":
            currents = ideal_element_read(cfg.params, cfg.g_S, cfg.v_V, cfg.iv)
        else:
            from xbar.array.tiledread import tiled_read_notes

            solve = None
            if args.backend == "ngspice":
                from xbar.spice import solve_ngspice

                def solve(p, g, v):
                    return solve_ngspice(p, g, v, iv=cfg.iv).currents_A

            currents, notes = tiled_read_notes(cfg, cfg.v_V, solve=solve)
            for note in notes:
                print(f"xbar: warning: {note}", file=sys.stderr)
    except SolverError as exc:
        return _fail(str(exc))
    elapsed = time.perf_counter() - t0
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    n, c = currents.shape
    rows = np.repeat(np.arange(n), c)
    cols = np.tile(np.arange(c), n)
    with open(out / "currents.csv", "w", encoding="utf-8", newline="\n") as fh:
        fh.write("read,col,current_A\n")
        for r, j, i in zip(rows, cols, currents.ravel(), strict=True):
            fh.write(f"{r},{j},{float(i)!r}\n")
    _write_record(cfg, args, backend=args.backend, solve_s=elapsed)
    print(
        f"solved {n} read(s) of a {cfg.params.rows}x{cfg.params.cols} {cfg.params.topology} array "
        f"with the {args.backend} backend in {elapsed:.6f} s; wrote {out / 'currents.csv'}"
    )
    return 0


def cmd_irdrop(args: argparse.Namespace) -> int:
    """``xbar array irdrop CONFIG --out DIR [--read K]``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from xbar.array import CrossbarSolver, SolverError
    from xbar.array.irdrop import ir_drop_V, relative_error
    from xbar.array.nodal import ideal_element_read

    cfg = _load(args)
    _check_read(cfg, args.read)
    _prepare_out(cfg, args)
    k = args.read
    v_k = cfg.v_V[k : k + 1]
    actual = np.zeros((1, cfg.params.cols))
    cell_v = np.zeros((1, *cfg.params.shape))
    try:
        for t in range(cfg.n_tiles):  # each tile its own array; a column sums its tiles
            rows, cols = cfg.tile_block(t)
            solver = CrossbarSolver(cfg.tile_params(t), cfg.g_S[rows, cols], iv=cfg.iv)
            res = solver.solve(v_k[:, rows])  # read K only
            _note_fallback(solver)
            actual[:, cols] += res.currents_A
            cell_v[:, rows, cols] = res.cell_v_V
    except SolverError as exc:
        return _fail(str(exc))
    ideal = ideal_element_read(cfg.params, cfg.g_S, v_k, cfg.iv)
    rel = relative_error(actual, ideal)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "irdrop.csv", "w", encoding="utf-8", newline="\n") as fh:
        fh.write("col,ideal_A,actual_A,rel_error\n")
        for j in range(cfg.params.cols):
            fh.write(f"{j},{float(ideal[0, j])!r},{float(actual[0, j])!r},{float(rel[0, j])!r}\n")

    v_in, v_cell, drop = ir_drop_V(v_k[0], cell_v[0])
    rows_i, cols_j = np.indices(drop.shape)
    with open(out / "ir_drop.csv", "w", encoding="utf-8", newline="\n") as fh:
        fh.write("row,col,v_in_V,v_cell_V,drop_V\n")
        for i, j, a, b, d in zip(
            rows_i.ravel(), cols_j.ravel(), v_in.ravel(), v_cell.ravel(), drop.ravel(), strict=True
        ):
            fh.write(f"{i},{j},{float(a)!r},{float(b)!r},{float(d)!r}\n")

    fig, ax = plt.subplots(figsize=(6, 5))
    im = ax.imshow(1e3 * drop, aspect="auto", cmap="magma", interpolation="nearest")
    ax.set(
        xlabel="column (bit line)",
        ylabel="row (word line)",
        title=f"IR drop V_in - V_cell, read {k}",
    )
    fig.colorbar(im, ax=ax, label="drop, mV")
    fig.tight_layout()
    fig.savefig(out / "ir_drop.png", dpi=100)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3))
    shown = np.where(np.isfinite(rel[0]), rel[0], np.nan)
    ax.bar(np.arange(cfg.params.cols), 100 * shown, color="tab:red")
    ax.set(
        xlabel="column (bit line)",
        ylabel="error, %",
        title=f"column current error vs ideal read, read {k}",
    )
    fig.tight_layout()
    fig.savefig(out / "column_error.png", dpi=100)
    plt.close(fig)
    _write_record(cfg, args, read=k)
    worst = float(np.nanmax(np.abs(rel[0][np.isfinite(rel[0])]), initial=0.0))
    print(
        f"read {k}: largest IR drop {1e3 * float(np.max(np.abs(drop), initial=0.0)):.4g} mV, "
        f"worst column error {100 * worst:.3f} % against the ideal read; wrote "
        f"{out / 'ir_drop.csv'}, ir_drop.png, irdrop.csv, column_error.png"
    )
    return 0


def cmd_netlist(args: argparse.Namespace) -> int:
    """``xbar netlist CONFIG --out FILE.cir [--read K]`` (or ``--schedule ...``)."""
    from xbar.spice import crossbar_netlist

    if args.network:
        if args.schedule is not None:
            raise ConfigError("give --network or --schedule, not both", field="--network")
        return cmd_network_netlist(args)
    for name in ("task", "image", "arrays"):
        if getattr(args, name) is not None:
            raise ConfigError("is only for a --network netlist (give --network)", field=f"--{name}")
    if args.schedule is not None:
        return _schedule_netlist(args)
    cfg = _load(args)
    _check_read(cfg, args.read)
    if args.tile is None and cfg.n_tiles > 1:
        raise ConfigError(
            f"the array is split over {cfg.n_tiles} tiles: give --tile K (0 .. {cfg.n_tiles - 1})",
            source=str(args.config),
            field="--tile",
        )
    tile = 0 if args.tile is None else args.tile
    rows, cols = cfg.tile_block(tile)
    check_netlist_size(rows.stop - rows.start, cols.stop - cols.start, 0.0, args.max_mb)
    if any(args.out.resolve() == p.resolve() for p in config_inputs(cfg).values()):
        raise ConfigError(
            "--out would overwrite an input (the config or one of its data files)",
            source=str(args.out),
            field="--out",
        )
    text = crossbar_netlist(
        cfg.tile_params(tile), cfg.g_S[rows, cols], cfg.v_V[args.read, rows], iv=cfg.iv
    ).render()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
    where = (
        f"; tile {tile}: rows {rows.start}..{rows.stop - 1}, columns {cols.start}..{cols.stop - 1}"
        if cfg.n_tiles > 1
        else ""
    )
    print(f"wrote {args.out} (read {args.read}{where}; column j current is i(vsense_<j>))")
    return 0


def _schedule_netlist(args: argparse.Namespace) -> int:
    """``xbar netlist DIR/config.toml --schedule DIR/pulses.parquet --cells R:C,... ...``."""
    import pandas as pd

    from xbar.data import load_dataset
    from xbar.errors import ConfigError, DataError
    from xbar.experiments.config import load_config
    from xbar.experiments.sequential import device_store
    from xbar.synapses.records import RECORD, check_schedule
    from xbar.synapses.schedule import parse_cells, schedule_netlist

    cfg = load_config(args.config)
    if cfg.synapses is None:
        raise ConfigError(
            "has no [synapses] table: --schedule needs a device run's config",
            source=str(args.config),
            field="synapses",
        )
    t0 = float(args.t_from)
    if not (math.isfinite(t0) and t0 >= 0.0):
        raise ConfigError(f"--from ({t0!r}) must be a finite time >= 0 s")
    if args.t_to is not None and not (math.isfinite(args.t_to) and args.t_to > t0):
        raise ConfigError(f"--to ({args.t_to!r}) must be a finite time later than --from ({t0!r})")
    if args.out.resolve() in (args.config.resolve(), args.schedule.resolve()):
        raise ConfigError("--out would overwrite an input", source=str(args.out), field="--out")
    if not args.schedule.is_file():
        raise DataError(f"schedule not found: {args.schedule}", source=str(args.schedule))
    try:
        table = pd.read_parquet(args.schedule)
    except Exception as exc:  # pyarrow raises its own types for a damaged file
        raise DataError(f"cannot be read as Parquet: {exc}", source=str(args.schedule)) from None
    missing = [c for c in ("rule", "seed", *RECORD.names) if c not in table.columns]
    if missing:
        raise DataError(
            f"is not a pulse schedule (missing columns {missing})", source=str(args.schedule)
        )
    if not len(table):
        raise DataError("holds no pulses", source=str(args.schedule))
    rule = args.rule or str(table["rule"].iloc[0])
    seed = int(table["seed"].iloc[0]) if args.seed is None else args.seed
    mine = table[(table["rule"] == rule) & (table["seed"] == seed)]
    if not len(mine) and (table["rule"] == rule).any():
        raise DataError(
            f"holds no pulses of seed {seed} (rule {rule!r} has seeds "
            f"{sorted(set(table.loc[table['rule'] == rule, 'seed']))})",
            source=str(args.schedule),
            field="--seed",
        )
    if not len(mine):
        raise DataError(
            f"holds no pulses of rule {rule!r} seed {seed} (it has rules "
            f"{sorted(set(table['rule']))}, seeds {sorted(set(table['seed']))})",
            source=str(args.schedule),
            field="--rule",
        )
    if rule not in cfg.rule_params:
        raise ConfigError(f"has no rule {rule!r}", source=str(args.config), field="--rule")
    check_schedule(mine, source=str(args.schedule), amplitude_max_V=cfg.synapses.amplitude_V)
    data = load_dataset(cfg.data)
    store = device_store(cfg, rule, seed, n_inputs=data.n_pixels, mean_fill=data.mean_fill)
    store.check_records(mine, source=str(args.schedule))  # every cell inside the run's tiles
    last = float((mine["time_s"] + 2 * mine["count"] * mine["width_s"]).max())
    if args.t_to is None and not t0 < last:
        raise DataError(
            f"--from {t0!r} is after the last pulse of rule {rule!r} seed {seed} "
            f"(which ends at {last!r} s)",
            source=str(args.schedule),
            field="--from",
        )
    t1 = float(args.t_to) if args.t_to is not None else last + 1e-3
    grid = store.tiles
    if args.tile is None and grid.n_tiles > 1:
        raise ConfigError(
            f"the run's weights are split over {grid.n_tiles} tiles: give --tile K "
            f"(0 .. {grid.n_tiles - 1})",
            source=str(args.config),
            field="--tile",
        )
    tile = grid.check_tile(0 if args.tile is None else args.tile, field="--tile")
    cells = parse_cells(args.cells or "", *grid.shape_of(tile))
    in_tile = mine["tile"] == tile if "tile" in mine.columns else True
    pairs = pd.MultiIndex.from_arrays([mine["row"], mine["col"]]).isin(cells)
    window = (mine["time_s"] >= t0) & (mine["time_s"] <= t1)
    edges = float(mine.loc[in_tile & pairs & window, "count"].sum())  # the PWL points' pulses
    check_netlist_size(*grid.shape_of(tile), 60.0 * edges, args.max_mb)
    net, wf = schedule_netlist(
        store,
        cfg.synapses,
        mine,
        cells,
        t0,
        t1,
        title=f"xbar {rule} seed {seed}: pulses of {len(cells)} cell(s) from t = {t0!r} s",
        schedule_name=args.schedule.name,
        tile=tile,
    )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(net.render())
    n_edges = sum(len(v) for v in wf.edges_s.values())
    print(
        f"wrote {args.out}: {len(cells)} cell(s), {n_edges} pulse(s) on {len(wf.pwl)} word "
        f"line(s) in {wf.duration_s:g} s; run it with: ngspice -b -r out.raw {args.out}"
    )
    return 0

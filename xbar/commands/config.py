"""``xbar config reference|check``: the generated configuration reference, and checking a file."""

from __future__ import annotations

import argparse
from pathlib import Path

from xbar.commands.argtypes import ACTION_METAVAR

#: The kinds of file ``xbar config check`` recognises, by the table that marks each.
KINDS = ("experiment", "array", "sweep", "card", "device")

#: The table that marks each kind (an experiment config is the rest).
MARKS = {"sweep": "sweep", "array": "array", "card": "card", "device": "device"}

_EXPERIMENT_TABLES = ("experiment", "data", "network", "tasks", "output", "run", "synapses")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``config reference`` and ``config check`` to the ``xbar`` parser."""
    cfg = subparsers.add_parser("config", help="the configuration reference; check a file")
    sub = cfg.add_subparsers(dest="config_command", metavar=ACTION_METAVAR)
    cfg.set_defaults(func=lambda args: (cfg.print_help(), 2)[1])
    ref = sub.add_parser(
        "reference",
        help="print every config key with its type, default, unit and range",
        description="Write the configuration reference (Markdown) generated from the records "
        "that validate every file: experiment configs, array configs, sweep files and device "
        "cards.",
    )
    ref.add_argument(
        "--out",
        type=Path,
        metavar="FILE",
        default=None,
        help="write it to FILE (default: print it)",
    )
    ref.set_defaults(func=cmd_reference)
    chk = sub.add_parser(
        "check",
        help="validate a config file without running it",
        description="Validate FILE as the kind its tables say (an experiment config, an "
        "array config with [array], a sweep with [sweep], a device card with [card], a "
        "sweep's device job with [device]) and print a one-line summary; exit 2 naming the "
        "first problem.",
    )
    chk.add_argument("file", type=Path, metavar="FILE", help="the TOML file to check")
    chk.set_defaults(func=cmd_check)


def cmd_reference(args: argparse.Namespace) -> int:
    """Handler of ``xbar config reference``."""
    from xbar.configref import config_reference

    text = config_reference()
    if args.out is None:
        print(text, end="")
    else:
        args.out.write_text(text, encoding="utf-8")
        print(f"wrote {args.out}")
    return 0


def file_kind(doc: dict) -> str:
    """Which kind of file a parsed TOML document is (one of :data:`KINDS`): the kind whose
    marking table it has; else the kind whose marking table one of its tables misspells (so
    that the error lists that kind's tables); else an experiment config."""
    import difflib

    for kind, table in MARKS.items():
        if table in doc:
            return kind
    for key in doc:
        if key in _EXPERIMENT_TABLES:
            continue
        close = difflib.get_close_matches(str(key), list(MARKS.values()), n=1, cutoff=0.75)
        if close:
            return next(k for k, t in MARKS.items() if t == close[0])
    return "experiment"


def cmd_check(args: argparse.Namespace) -> int:
    """Handler of ``xbar config check``."""
    from xbar.tomlread import read_toml

    path: Path = args.file
    kind = file_kind(read_toml(path))
    if kind == "device":
        from xbar.sweeps.jobs import device_job_from_dict

        job = device_job_from_dict(read_toml(path), source=str(path), base_dir=path.parent)
        what = f"{job['cells']} {job['card'].name} cells through {len(job['phases'])} phase(s)"
    elif kind == "sweep":
        from xbar.sweeps.spec import load_sweep

        sw = load_sweep(path)
        what = f"{len(sw.points)} {sw.kind} points over {', '.join(sw.axes)}"
    elif kind == "array":
        from xbar.array.config import load_array_config

        ac = load_array_config(path)
        what = (
            f"{ac.params.rows} x {ac.params.cols} {ac.params.topology} array, "
            f"{ac.v_V.shape[0]} read(s)"
        )
    elif kind == "card":
        from xbar.devices.cards import load_card

        card = load_card(path)
        what = f"{card.model} card {card.name!r}"
    else:
        from xbar.experiments.config import load_config

        cfg = load_config(path)
        synapses = "ideal synapses" if cfg.synapses is None else f"{cfg.synapses.card} synapses"
        what = (
            f"rules {', '.join(cfg.rules)} x {len(cfg.seeds)} seed(s), "
            f"{len(cfg.tasks)} task(s), data {cfg.data}, {synapses}"
        )
    print(f"ok: {path} is a valid {kind} file: {what}")
    return 0

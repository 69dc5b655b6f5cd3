"""The ``xbar`` command: one entry point, argparse subcommands.

Each group of subcommands lives in a module of :mod:`xbar.commands` that
exposes ``register(subparsers)``; a subcommand's handler takes the parsed
arguments and returns the exit status.  Any :class:`xbar.errors.InputError`
(a bad card, config, protocol or data file) becomes one line on stderr and
exit status 2, and so does a file-system error (an unwritable ``--out``);
``--debug`` shows the traceback instead.  Handlers find the argument list
they were called with in ``args.argv`` (for the run records they write).  A command that
writes an output folder runs holding that folder's lock
(:mod:`xbar.commands.folderlock`): a second writer is refused; an ``--overwrite`` it does is
undone if it fails (:mod:`xbar.setaside`).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from xbar import __version__
from xbar.commands.argtypes import HelpParser
from xbar.errors import InputError

#: Modules of :mod:`xbar.commands` whose ``register`` adds subcommands, in help order.
COMMAND_MODULES: tuple[str, ...] = (
    "xbar.commands.device",
    "xbar.commands.array",
    "xbar.commands.run",
    "xbar.commands.sweep",
    "xbar.commands.data",
    "xbar.commands.config",
)


def build_parser() -> argparse.ArgumentParser:
    """Build the argument parser with every subcommand registered.

    Every subcommand's parser is a :class:`xbar.commands.argtypes.HelpParser`, so its
    help states each option's default.
    """
    parser = HelpParser(
        prog="xbar",
        description="Spiking neural networks on memristive crossbars, at device level. "
        "Run `xbar COMMAND -h` for a command's options; each option's help states its default.",
    )
    parser.add_argument(
        "--version",
        action="version",
        version=f"xbar {__version__}",
        help="print the xbar version and exit",
    )
    parser.add_argument(
        "--debug",
        action="store_true",
        help="show full tracebacks and numpy/matplotlib warnings instead of one-line errors "
        "(default: off)",
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=HelpParser)
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(subparsers)
    return parser


#: Commands of two words that argparse holds as one (``xbar netlist compare``: ``netlist``
#: itself takes a positional CONFIG, so it cannot also have subcommands).
TWO_WORD_COMMANDS = {("netlist", "compare"): "netlist-compare"}


def two_word_commands(argv: list[str]) -> list[str]:
    """``argv`` with a two-word command (after any leading options) as its one-word name."""
    k = 0
    while k < len(argv) and argv[k].startswith("-"):
        k += 1
    name = TWO_WORD_COMMANDS.get(tuple(argv[k : k + 2]))
    return argv if name is None else [*argv[:k], name, *argv[k + 2 :]]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``xbar`` command line and return its exit status.

    Parameters
    ----------
    argv
        Arguments without the program name; ``None`` reads ``sys.argv[1:]``.
    """
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(two_word_commands(argv))
    args.argv = argv
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    import warnings

    try:
        with warnings.catch_warnings():
            if not args.debug:  # numpy/matplotlib warnings are not the user's to read
                warnings.simplefilter("ignore")
            if getattr(args, "writes_folder", False) and getattr(args, "out", None) is not None:
                from xbar.commands.folderlock import folder_lock
                from xbar.records import command_line
                from xbar.setaside import overwrite_guard

                with folder_lock(args.out, command_line(argv)), overwrite_guard():
                    return int(args.func(args) or 0)
            return int(args.func(args) or 0)
    except InputError as exc:
        if args.debug:
            raise
        print(f"xbar: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an unwritable --out, a folder given as a file, a full disk ...
        if args.debug:
            raise
        where = f": {exc.filename}" if exc.filename else ""
        print(f"xbar: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("xbar: interrupted; results written so far are kept", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

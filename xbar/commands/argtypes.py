"""Argument types and the help style shared by the subcommands.

Argparse turns the types' errors into exit status 2.  :class:`HelpParser` is the
parser class of every ``xbar`` subcommand: its help states each option's default
(:class:`DefaultsFormatter`).  Placeholders are upper-case words (``CONFIG``,
``DIR``, ``CARD``, ``N``); subcommand groups are shown as ``ACTION``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path

#: The placeholder of a subcommand group (``xbar device ACTION``).
ACTION_METAVAR = "ACTION"


class DefaultsFormatter(argparse.HelpFormatter):
    """Help that ends each option's text with ``(default: VALUE)``.

    The default is stated unless the text already speaks of it, the option is a
    flag (``store_true``) or the default is ``None`` (then the text says what
    leaving the option out means).
    """

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or default is None
            or default is argparse.SUPPRESS
            or isinstance(default, bool)
            or not (action.option_strings or action.nargs in ("?", "*"))
        ):
            return text
        return f"{text} (default: %(default)s)"


class HelpParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose help states the defaults."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", DefaultsFormatter)
        super().__init__(*args, **kwargs)


def int_at_least(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer >= ``minimum`` (and <= ``maximum``), with a message
    naming the rule."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be <= {maximum}, got {value}")
        return value

    parse.__name__ = f"int>={minimum}" if maximum is None else f"int in [{minimum}, {maximum}]"
    return parse


def positive_seconds(text: str) -> float:
    """An argparse type: a finite duration > 0, in seconds (``0.002``) or with a unit
    (``2ms``, ``1.5s``, ``10min``, ``1h``)."""
    from xbar.errors import InputError
    from xbar.units import parse_duration_s

    try:
        value = float(text)
    except ValueError:
        try:
            value = parse_duration_s(text.strip())
        except InputError:
            raise argparse.ArgumentTypeError(
                f"must be a duration in seconds (e.g. 0.002) or with a unit ms, s, min, h "
                f"(e.g. 2ms), got {text!r}"
            ) from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a finite duration > 0 s, got {text!r}")
    return value


positive_seconds.__name__ = "duration>0"

#: A count that may be zero (pulses, seeds).
non_negative_int = int_at_least(0)
#: A count of at least one (cells, samples).
positive_int = int_at_least(1)


def add_out(parser: argparse.ArgumentParser, *, what: str = "output folder (created)") -> None:
    """The required ``--out DIR`` of a command that writes a folder (which it then writes
    holding the folder's lock, :mod:`xbar.commands.folderlock`)."""
    from xbar.commands.folderlock import writes_folder

    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help=f"{what}; required")
    writes_folder(parser)


def add_overwrite(parser: argparse.ArgumentParser, what: str, *, resume: bool = False) -> None:
    """``--overwrite``: replace an earlier ``what``'s results in the output folder (with
    ``resume``, the command also has ``--resume``, the other way past a used folder)."""
    refused = "without --resume or --overwrite" if resume else "default:"
    parser.add_argument(
        "--overwrite",
        action="store_true",
        help=f"replace an earlier {what}'s results in DIR ({refused} refuse a folder holding one)",
    )


def add_seed(parser: argparse.ArgumentParser, what: str) -> None:
    """``--seed SEED`` (default 0) of the random draws ``what``."""
    parser.add_argument(
        "--seed", type=non_negative_int, default=0, metavar="SEED", help=f"random seed of {what}"
    )

"""Every option of the ``xbar`` command says what it is and its default; one placeholder style."""

from __future__ import annotations

import argparse
import re

import pytest

from xbar.cli import build_parser
from xbar.commands.argtypes import ACTION_METAVAR, DefaultsFormatter

PLACEHOLDER = re.compile(r"^[A-Z][A-Z0-9_]*$")


def _parsers(parser: argparse.ArgumentParser, prog: str = "xbar"):
    yield prog, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, f"{prog} {name}")


def _walked():
    return list(_parsers(build_parser()))


def _options(parser):
    return [
        a
        for a in parser._actions
        if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction))
    ]


@pytest.mark.parametrize("prog,parser", _walked(), ids=lambda x: x if isinstance(x, str) else "")
def test_every_option_says_what_it_is_and_its_default(prog, parser):
    fmt = DefaultsFormatter(prog)
    for action in _options(parser):
        name = "/".join(action.option_strings) or action.dest
        text = fmt._expand_help(action) if action.help else ""
        assert text.strip(), f"{prog} {name} has no help"
        takes_value = action.nargs != 0
        if (
            action.option_strings
            and takes_value
            and not isinstance(action, argparse._VersionAction)
        ):
            assert "default" in text or "required" in text, (
                f"{prog} {name}: the help states no default: {text!r}"
            )


@pytest.mark.parametrize("prog,parser", _walked(), ids=lambda x: x if isinstance(x, str) else "")
def test_placeholders_are_upper_case_words(prog, parser):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            assert action.metavar == ("COMMAND" if prog == "xbar" else ACTION_METAVAR), prog
            continue
        if action.nargs == 0 or isinstance(action, argparse._HelpAction):
            continue
        shown = action.metavar or (action.dest.upper() if action.option_strings else action.dest)
        assert PLACEHOLDER.match(shown), f"{prog} {action.dest}: placeholder {shown!r}"


def test_help_states_a_value_default_once():
    """The formatter appends the default where the text does not give one, and only there."""
    parser = build_parser()
    sub = {p: s for p, s in _parsers(parser)}
    text = sub["xbar device simulate"].format_help()
    assert "(default: 60)" in " ".join(text.split())
    flat = " ".join(sub["xbar device pulses"].format_help().split())
    assert "--seed SEED random seed of the sampled cells and the cycle noise (default: 0)" in flat
    assert "default: auto (default" not in flat


def test_top_level_help_lists_the_commands_and_debug(capsys):
    with pytest.raises(SystemExit):
        build_parser().parse_args(["-h"])
    out = " ".join(capsys.readouterr().out.split())
    assert "--debug" in out and "COMMAND" in out and "devices" in out

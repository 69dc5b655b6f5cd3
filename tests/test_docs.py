"""The documentation runs: every code block of README.md, docs/*.md and CHANGELOG.md is checked.

* ``python`` blocks are executed, each file's blocks in order in one namespace,
  in a temporary folder holding copies of ``examples/``, ``device_models/`` and
  ``circuits/`` (so the paths the docs use resolve and nothing is written into
  the checkout).
* ``toml`` blocks are parsed; a block that is a whole config of a known kind
  (experiment config, ``[synapses]`` table, array config, device card, sweep
  file) is validated by that kind's loader.  A block marked
  ``<!-- fragment -->`` is only parsed.  The data files an array config names
  are written in the temporary folder with the shapes the config gives.
* ``bash``/``sh``/``console`` blocks: every ``xbar`` command is parsed by the
  real parser (:func:`xbar.cli.build_parser`) and the files it names as inputs
  must exist in the repository (placeholders such as ``DIR`` or ``CARD`` and
  the output folders of earlier commands of the block aside).  Commands that
  take seconds are also run, in a temporary folder: ``xbar devices``,
  ``xbar --help``, ``xbar device simulate|pulses`` (at most 100 cells),
  ``xbar array solve|irdrop`` and ``xbar netlist`` without ``--schedule``.
  The long ones (``xbar run``, ``xbar sweep``, ``xbar data fetch``, ``xbar
  device fit``, ``xbar netlist --schedule|--network``, ``xbar netlist compare``) are
  parsed only.  A ``console``
  block's shown ``xbar: error:`` lines must be what the command prints, with
  exit status 2.  ``python SCRIPT`` commands must name a script of the
  repository and options that script defines; ``pip install`` extras must be
  defined in ``pyproject.toml``.
* ``text`` blocks (outputs, diagrams) are not run; a block without a language
  name is refused, so none escapes these checks.

The pages also speak of the project only (no issues, sessions or tickets; no
``DESIGN.md`` the repository does not have), and their relative links resolve.
"""

from __future__ import annotations

import os
import re
import shutil
import tomllib
from pathlib import Path

import numpy as np
import pytest
from docs_blocks import (
    Block,
    Command,
    inline_commands,
    is_placeholder_path,
    read_blocks,
    shell_commands,
    usage_to_argv,
)

os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
DOC_FILES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), REPO / "CHANGELOG.md"]
BLOCKS = [b for f in DOC_FILES for b in read_blocks(f, REPO)]
LANGS = ("python", "toml", "bash", "sh", "console", "text")
SHELL_LANGS = ("bash", "sh", "console")
#: Folders a doc's paths refer to, copied into each temporary working folder.
COPIED = ("examples", "device_models", "circuits")


def _blocks(*langs: str) -> list:
    return [pytest.param(b, id=b.where) for b in BLOCKS if b.lang in langs]


def _workspace(folder: Path) -> Path:
    """``folder`` with copies of the repository folders the docs' paths name."""
    for name in COPIED:
        shutil.copytree(
            REPO / name, folder / name, ignore=shutil.ignore_patterns("__pycache__", "results")
        )
    return folder


def test_the_pages_have_code_blocks():
    assert {b.path for b in BLOCKS} >= {"README.md", "docs/arrays.md", "docs/sweeps.md"}


@pytest.mark.parametrize("block", [pytest.param(b, id=b.where) for b in BLOCKS])
def test_every_block_names_a_known_language(block: Block):
    assert block.lang in LANGS, (
        f"{block.where}: code block language {block.lang!r}; use one of {', '.join(LANGS)} "
        "(text for outputs and diagrams)"
    )


# -- python ------------------------------------------------------------------------------------

_PY_STATE: dict[str, dict] = {}


def _exec(block: Block, state: dict) -> None:
    # Pad with newlines so that a traceback's line number is the line in the Markdown file.
    code = compile("\n" * block.line + block.text, str(REPO / block.path), "exec")
    try:
        exec(code, state["ns"])
    except BaseException:
        state["failed"] = block.where
        raise
    finally:
        state["ran"].add(block.line)


@pytest.mark.parametrize("block", _blocks("python"))
def test_python_block_runs(block: Block, tmp_path_factory, monkeypatch):
    state = _PY_STATE.get(block.path)
    if state is None:
        ws = _workspace(tmp_path_factory.mktemp("doc_python"))
        state = _PY_STATE[block.path] = {
            "ns": {"__name__": "__doc__"},
            "ws": ws,
            "ran": set(),
            "failed": None,
        }
    monkeypatch.chdir(state["ws"])
    for earlier in BLOCKS:
        if earlier.path != block.path or earlier.lang != "python" or earlier.line >= block.line:
            continue
        if earlier.line not in state["ran"]:
            _exec(earlier, state)
        if state["failed"]:
            pytest.fail(f"{block.where}: an earlier block of the page failed ({state['failed']})")
    if block.line not in state["ran"]:
        _exec(block, state)


# -- toml --------------------------------------------------------------------------------------


def _write_data(folder: Path, name: str, shape: tuple[int, int], low: float, high: float) -> None:
    path = folder / name
    if path.exists():
        return
    values = np.random.default_rng(0).uniform(low, high, shape)
    if path.suffix == ".npy":
        np.save(path, values)
    else:
        np.savetxt(path, values, delimiter=",")


def _validate_array_config(doc: dict, ws: Path, text: str) -> None:
    from xbar.array.config import load_array_config

    rows, cols = doc["array"]["rows"], doc["array"]["cols"]
    if "conductance_file" in doc.get("cells", {}):
        _write_data(ws, doc["cells"]["conductance_file"], (rows, cols), 1e-6, 1e-4)
    if "voltages_file" in doc.get("read", {}):
        _write_data(ws, doc["read"]["voltages_file"], (1, rows), 0.0, 0.2)
    path = ws / "array.toml"
    path.write_text(text, encoding="utf-8")
    cfg = load_array_config(path)
    assert (cfg.params.rows, cfg.params.cols) == (rows, cols)


def _toml_kind(doc: dict) -> str:
    if "sweep" in doc:
        return "sweep"
    if "card" in doc:
        return "card"
    if "array" in doc:
        return "array"
    if "tasks" in doc or "experiment" in doc:
        return "experiment"
    if set(doc) == {"synapses"}:
        return "synapses"
    return "unknown"


@pytest.mark.parametrize("block", _blocks("toml"))
def test_toml_block_is_a_valid_config(block: Block, tmp_path):
    try:
        doc = tomllib.loads(block.text)
    except tomllib.TOMLDecodeError as exc:
        pytest.fail(f"{block.where}: not valid TOML: {exc}")
    if block.fragment:
        return
    ws = _workspace(tmp_path)
    kind = _toml_kind(doc)
    source = f"{block.where}.toml"
    if kind == "sweep":
        from xbar.sweeps.spec import load_sweep

        path = ws / "examples" / "doc_sweep.toml"  # a sweep's base is relative to the file
        path.write_text(block.text, encoding="utf-8")
        assert load_sweep(path).points
    elif kind == "card":
        from xbar.devices.cards import card_from_mapping

        card_from_mapping(doc, source=source)
    elif kind == "array":
        _validate_array_config(doc, ws, block.text)
    elif kind == "experiment":
        from xbar.experiments.config import config_from_dict

        config_from_dict(doc, source=source, base_dir=ws / "examples")
    elif kind == "synapses":
        from xbar.synapses.config import synapse_config

        synapse_config(doc["synapses"], source=source, base_dir=ws / "examples")
    else:
        pytest.fail(
            f"{block.where}: TOML of no known kind (tables {sorted(doc)}); mark a "
            f"part of a larger file with <!-- fragment --> on the line before it"
        )


def test_toml_kinds_are_told_apart():
    assert _toml_kind({"sweep": {}, "axes": {}}) == "sweep"
    assert _toml_kind({"card": {}, "sno": {}}) == "card"
    assert _toml_kind({"array": {}, "cells": {}}) == "array"
    assert _toml_kind({"experiment": {}, "tasks": []}) == "experiment"
    assert _toml_kind({"synapses": {}}) == "synapses"
    assert _toml_kind({"network": {}}) == "unknown"


# -- shell -------------------------------------------------------------------------------------


def _parse_xbar(argv: list[str], where: str, capsys):
    """The parsed namespace, or None for ``--help``/``--version`` (argparse exits 0)."""
    from xbar.cli import build_parser, two_word_commands

    try:
        return build_parser().parse_args(two_word_commands(argv[1:]))
    except SystemExit as exc:
        err = capsys.readouterr().err.strip().splitlines()
        if exc.code == 0:
            return None
        pytest.fail(
            f"{where}: `{' '.join(argv)}` is refused by xbar's parser: {err[-1] if err else exc}"
        )


def _inputs(ns) -> list[tuple[str, str]]:
    """``(kind, value)`` of the files a parsed command reads: kind ``file`` or ``card``."""
    c = ns.command
    if c == "run":
        return [("file", str(ns.config))]
    if c == "sweep":
        return [] if ns.target == "plot" else [("file", ns.target)]
    if c == "array" and getattr(ns, "config", None) is not None:
        return [("file", str(ns.config))]
    if c == "netlist":
        return [("file", str(ns.config))] + ([("file", str(ns.schedule))] if ns.schedule else [])
    if c == "netlist-compare":
        return [("file", str(ns.config)), ("file", str(ns.raw))]
    if c == "device" and ns.device_command in ("simulate", "pulses"):
        return [("card", ns.card)]
    if c == "device" and ns.device_command == "fit":
        return [("file", str(ns.data)), ("card", ns.template)]
    return []


def _quick(ns) -> bool:
    """Whether a parsed command finishes in seconds (then the test runs it)."""
    if ns.command in ("devices", "array"):
        return True
    if ns.command == "device":
        return ns.device_command in ("simulate", "pulses") and (ns.cells or 1) <= 100
    if ns.command == "netlist":
        return ns.schedule is None and not ns.network
    return False


def _check_inputs(ns, where: str, outputs: list[Path]) -> None:
    from xbar.devices.cards import resolve_card_path
    from xbar.errors import InputError

    for kind, value in _inputs(ns):
        if is_placeholder_path(value):
            continue
        if any(Path(value) == o or o in Path(value).parents for o in outputs):
            continue  # written by an earlier command of the block
        if kind == "card":
            try:
                resolve_card_path(value)
            except InputError as exc:
                pytest.fail(f"{where}: {exc}")
        else:
            assert (REPO / value).is_file(), f"{where}: names {value}, not in the repository"


def _check_xbar(cmd: Command, where: str, outputs: list[Path], capsys) -> None:
    from xbar.cli import main

    argv = usage_to_argv(cmd.argv) if cmd.usage else list(cmd.argv)
    capsys.readouterr()
    ns = _parse_xbar(argv, where, capsys)
    if ns is None:
        return
    _check_inputs(ns, where, outputs)
    errors = [s for s in cmd.shown if s.startswith("xbar: error:")]
    if not cmd.usage and _quick(ns):
        capsys.readouterr()
        rc = main(argv[1:])
        captured = capsys.readouterr()
        if errors:
            assert rc == 2, f"{where}: `{' '.join(argv)}` exited {rc}; the page shows an error"
            assert captured.err.strip().splitlines() == errors, (
                f"{where}: the page shows {errors}, the command prints {captured.err!r}"
            )
        else:
            assert rc == 0, f"{where}: `{' '.join(argv)}` exited {rc}: {captured.err.strip()}"
    if getattr(ns, "out", None) is not None:
        outputs.append(Path(ns.out))


def _check_python(cmd: Command, where: str) -> None:
    if cmd.argv[1:2] == ("-m",):
        return
    script = REPO / cmd.argv[1]
    assert script.is_file(), f"{where}: no script {cmd.argv[1]} in the repository"
    source = script.read_text(encoding="utf-8")
    for word in cmd.argv[2:]:
        if word.startswith("--"):
            option = word.split("=")[0]
            assert f'"{option}"' in source, f"{where}: {cmd.argv[1]} has no option {option}"


def _check_pip(cmd: Command, where: str) -> None:
    extras = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"][
        "optional-dependencies"
    ]
    for word in cmd.argv[2:]:
        m = re.fullmatch(r"(?:\.|xbar)\[([\w,-]+)\]", word)
        for extra in m[1].split(",") if m else []:
            assert extra in extras, f"{where}: pyproject.toml defines no extra {extra!r}"


#: Programs a shell block may name that the test does not check further.
OTHER_PROGRAMS = ("dask", "ngspice")


def _check_shell_block(block: Block, capsys) -> None:
    commands = shell_commands(block)
    assert commands, f"{block.where}: a shell block without a command (use text for output)"
    outputs: list[Path] = []
    for cmd in commands:
        where = f"{block.path}:{cmd.line}"
        prog = cmd.argv[0]
        if prog == "xbar":
            _check_xbar(cmd, where, outputs, capsys)
        elif prog == "python":
            _check_python(cmd, where)
        elif prog == "pip":
            _check_pip(cmd, where)
        else:
            assert prog in OTHER_PROGRAMS, (
                f"{where}: `{prog}` is none of xbar, python, pip, {', '.join(OTHER_PROGRAMS)}"
            )


@pytest.mark.parametrize("block", _blocks(*SHELL_LANGS))
def test_shell_block_commands_parse_and_the_quick_ones_run(
    block: Block, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(_workspace(tmp_path))
    _check_shell_block(block, capsys)


INLINE = [c for f in DOC_FILES for c in inline_commands(f, REPO)]


def _page_outputs(path: str) -> list[Path]:
    """The ``--out`` of every xbar command of a page, in its blocks and its prose."""
    commands = [
        c for b in BLOCKS if b.path == path and b.lang in SHELL_LANGS for c in shell_commands(b)
    ] + [c for p, c in INLINE if p == path]
    return [
        Path(c.argv[k + 1])
        for c in commands
        if c.argv[0] == "xbar"
        for k, w in enumerate(c.argv[:-1])
        if w == "--out"
    ]


@pytest.mark.parametrize("path, cmd", [pytest.param(p, c, id=f"{p}:{c.line}") for p, c in INLINE])
def test_inline_command_lines_parse(path: str, cmd: Command, capsys):
    """Command lines in the prose (inline code) are parsed and their inputs exist (or are written
    by a command the page shows); none is run."""
    where = f"{path}:{cmd.line}"
    if cmd.argv[0] == "python":
        _check_python(cmd, where)
        return
    ns = _parse_xbar(usage_to_argv(cmd.argv) if cmd.usage else list(cmd.argv), where, capsys)
    if ns is not None:
        _check_inputs(ns, where, _page_outputs(path))


def _block(lang: str, text: str) -> Block:
    return Block("doc.md", 1, lang, text, False)


@pytest.mark.parametrize(
    "lang, text",
    [
        ("bash", "xbar array solve examples/arrays/small_1r.toml --backend spice --out o\n"),
        ("bash", "xbar run examples/no_such_config.toml --out o\n"),
        ("bash", "xbar device simulate no_such_card --protocol h2:1h --out o\n"),
        ("bash", "xbar device simulate sno_gas --protocol 'h2:1h,argon:1h' --out o\n"),
        (
            "console",
            "$ xbar device simulate sno_gas --protocol 'h2:1h,argon:1h' --out o\n"
            "xbar: error: --protocol: some other message\n",
        ),
        ("bash", "python benchmarks/nodal_vs_ngspice.py --no-such-option\n"),
        ("bash", "python benchmarks/no_such_script.py\n"),
        ("bash", 'pip install ".[no_such_extra]"\n'),
        ("bash", "rm -rf results\n"),
    ],
)
def test_a_stale_shell_block_fails(lang, text, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(_workspace(tmp_path))
    with pytest.raises((AssertionError, pytest.fail.Exception)):
        _check_shell_block(_block(lang, text), capsys)


def test_usage_lines_and_outputs_of_earlier_commands_pass(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(_workspace(tmp_path))
    _check_shell_block(
        _block(
            "bash",
            (
                "xbar device simulate CARD --protocol SPEC --out DIR [--cells N] [--seed S]\n"
                "xbar array solve CONFIG --backend nodal|ngspice|ideal --out DIR\n"
                "xbar run CONFIG --out DIR [--data digits|mnist:DIR] [--resume | --overwrite]\n"
                "xbar array solve examples/arrays/small_1r.toml --out res/a  # runs\n"
                "xbar netlist res/a/config.toml --out res/a.cir\n"
            ),
        ),
        capsys,
    )
    assert (tmp_path / "res" / "a" / "currents.csv").is_file()
    assert (tmp_path / "res" / "a.cir").is_file()


# -- the pages speak of the project -----------------------------------------------------------

_URL = re.compile(r"https?://\S+")
_WORDS = re.compile(r"\b(?:issues?|sessions?|tickets?|planning|work periods?)\b", re.IGNORECASE)
_DESIGN = re.compile(r"(?<![\w/.-])DESIGN\.md")


def _off_project(text: str) -> list[str]:
    hits = []
    for n, line in enumerate(text.splitlines(), 1):
        line = _URL.sub("", line)
        hits += [f"{n}: {m[0]!r}" for m in (*_WORDS.finditer(line), *_DESIGN.finditer(line))]
    return hits


@pytest.mark.parametrize(
    "path", [pytest.param(p, id=p.relative_to(REPO).as_posix()) for p in DOC_FILES]
)
def test_pages_speak_of_the_project_only(path: Path):
    hits = _off_project(path.read_text(encoding="utf-8"))
    assert not hits, f"{path.relative_to(REPO)}: {hits}"


def test_off_project_words_are_found_outside_urls_only():
    assert _off_project("see the next issue\nas DESIGN.md says\nan earlier Session")
    assert _off_project("an earlier work period") == ["1: 'work period'"]
    assert not _off_project("https://github.com/o/r/issues/3 and docs/design.md, design.md")
    assert not _off_project("tissue, issuer, reissued")


_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    return {
        _slug(line.lstrip("#"))
        for line in path.read_text(encoding="utf-8").splitlines()
        if line.startswith("#")
    }


@pytest.mark.parametrize(
    "path", [pytest.param(p, id=p.relative_to(REPO).as_posix()) for p in DOC_FILES]
)
def test_relative_links_resolve(path: Path):
    bad = []
    for target in _LINK.findall(path.read_text(encoding="utf-8")):
        if re.match(r"[a-z]+:", target):
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        if not dest.exists():
            bad.append(f"{target} (no such file)")
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            bad.append(f"{target} (no such heading)")
    assert not bad, f"{path.relative_to(REPO)}: {bad}"


def test_slug_is_githubs():
    assert (
        _slug(" Retention: what the network keeps, again")
        == "retention-what-the-network-keeps-again"
    )


def test_blocks_are_read_with_their_indentation_fragments_and_outputs(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "text\n\n<!-- fragment -->\n```toml\n[a]\n```\n\n- item\n\n  ```console\n"
        "  $ xbar devices\n  CARD  MODEL\n  ```\n",
        encoding="utf-8",
    )
    first, second = read_blocks(page, tmp_path)
    assert (first.lang, first.line, first.fragment, first.text) == ("toml", 4, True, "[a]\n")
    assert (second.lang, second.line, second.fragment) == ("console", 10, False)
    (cmd,) = shell_commands(second)
    assert (cmd.argv, cmd.line, cmd.shown) == (("xbar", "devices"), 11, ("CARD  MODEL",))
    assert usage_to_argv(("xbar", "run", "C", "--seed", "S", "[--resume", "|", "--overwrite]")) == [
        "xbar",
        "run",
        "C",
        "--seed",
        "1",
        "--resume",
    ]

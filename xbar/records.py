"""The run record every command leaves in its output folder.

Every folder a command writes results into holds the same two files:

``config.toml``
    The resolved input (an experiment config, an array config, or a device card),
    defaults and absolute paths filled in, so that it can be given back to the
    command that wrote it.
``run.json``
    How the results were made: ``xbar_version``, ``command`` (the command line;
    ``null`` when xbar was called from Python),
    ``config_hash`` (SHA-256 of the resolved config, 16 hex digits), ``config``
    (the same tables as ``config.toml``) and any fields the command adds (seeds,
    data sizes, ...).

:func:`write_record` writes both; :func:`read_record` reads ``run.json`` back.
Before a command writes anything, :func:`refuse_input_targets` refuses an output folder
where one of its files would replace one of the command's inputs, and
:func:`prepare_out` refuses a folder holding an earlier run's results unless told to
replace them (and never replaces another command's).
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from xbar.errors import ConfigError

#: The files of a run record.
RECORD_FILES: tuple[str, str] = ("config.toml", "run.json")


def config_hash(doc: Mapping[str, Any]) -> str:
    """SHA-256 (first 16 hex digits) of ``doc`` written as sorted JSON."""
    text = json.dumps(doc, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def command_line(argv: Sequence[str] | None = None) -> str | None:
    """The command line as a shell would take it: ``xbar`` and ``argv``.

    Without ``argv``, this process's arguments when it is the ``xbar`` command, and
    ``None`` when xbar was called from Python (a script, a sweep worker, a test).
    """
    if argv is None:
        if Path(sys.argv[0]).name != "xbar":
            return None
        argv = sys.argv[1:]
    return shlex.join(["xbar", *argv])


def write_record(
    out: str | Path,
    config: Mapping[str, Any],
    *,
    header: str,
    argv: Sequence[str] | None = None,
    hash_of: Mapping[str, Any] | None = None,
    **fields: Any,
) -> None:
    """Write ``OUT/config.toml`` and ``OUT/run.json``.

    Parameters
    ----------
    out
        The output folder (must exist).
    config
        The resolved config as TOML-ready tables.
    header
        Comment line(s) at the top of ``config.toml`` (e.g. how to rerun it).
    argv
        The command's arguments after ``xbar`` (default: this process's).
    hash_of
        What ``config_hash`` is computed from (default: ``config``); a command whose
        config holds informational entries passes the comparable part.
    **fields
        More entries for ``run.json`` (JSON-serialisable; others are written with ``str``).
    """
    from xbar import __version__
    from xbar.tomlwrite import dumps

    out = Path(out)
    doc = dict(config)
    (out / "config.toml").write_text(dumps(doc, header=header), encoding="utf-8")
    info = {
        "xbar_version": __version__,
        "command": command_line(argv),
        "config_hash": config_hash(doc if hash_of is None else hash_of),
        "config": doc,
        **fields,
    }
    (out / "run.json").write_text(json.dumps(info, indent=1, default=str), encoding="utf-8")


def read_record(out: str | Path) -> dict[str, Any] | None:
    """``OUT/run.json`` as a dict, or ``None`` when it is missing or unreadable."""
    path = Path(out) / "run.json"
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return info if isinstance(info, dict) else None


def _same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same resolved path (symlinks followed), or,
    when both exist, the same inode (a hard link)."""
    if a.resolve() == b.resolve():
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist (yet)
        return False


def refuse_input_targets(
    out: str | Path,
    inputs: Mapping[str, str | Path | None],
    *,
    files: Iterable[str] = RECORD_FILES,
) -> None:
    """Refuse an output folder where writing one of ``files`` would replace an input.

    Called before anything is written, so that ``xbar ... config.toml --out .`` cannot
    replace the user's ``config.toml`` by the run record.

    Parameters
    ----------
    out
        The output folder (need not exist).
    inputs
        The command's input files by what they are (``{"sweep file": path, ...}``);
        ``None`` entries (an absent optional input) are skipped.
    files
        The names the command writes (or removes) in ``out``; default the run record,
        ``config.toml`` and ``run.json``.

    Raises
    ------
    ConfigError
        Naming the file in ``out`` and the input it is (paths resolved, symlinks and hard
        links followed).
    """
    out = Path(out)
    for name in files:
        target = out / name
        for what, path in inputs.items():
            if path is not None and _same_file(target, Path(path)):
                raise ConfigError(
                    f"would overwrite an input: {target} is the {what} "
                    f"({Path(path).resolve()}); use another --out",
                    field="--out",
                )


def written_by_other(out: str | Path, command: str) -> str | None:
    """The command line of the run recorded in ``out`` when another command than ``command``
    (e.g. ``"xbar run"``) wrote it; ``None`` when ours, unrecorded, or written from Python
    (``command`` null)."""
    record = read_record(out)
    wrote = record.get("command") if record is not None else None
    if not isinstance(wrote, str):
        return None
    bare = _without_global_options(wrote)
    return None if bare == command or bare.startswith(command + " ") else wrote


def _without_global_options(command: str) -> str:
    """``xbar --debug device pulses ...`` -> ``xbar device pulses ...``: the options given
    before the subcommand (which are not part of what the command is)."""
    try:
        words = shlex.split(command)
    except ValueError:
        return command
    if not words or words[0] != "xbar":
        return command
    rest = words[1:]
    while rest and rest[0].startswith("-"):
        rest = rest[1:]
    return shlex.join(["xbar", *rest])


def prepare_out(out: str | Path, files: Iterable[str], *, command: str, overwrite: bool) -> None:
    """Refuse a folder holding an earlier run's results unless ``overwrite``; then remove them.

    Parameters
    ----------
    out
        The output folder (need not exist).
    files
        The names a run of ``command`` leaves in ``out`` (its results and the run record).
    command
        The command group writing, e.g. ``"xbar device"``: a folder whose ``run.json``
        was written by another command (its ``command`` does not start with this) is
        refused even with ``overwrite``, since its other results would stay beside ours.
    overwrite
        Remove the earlier run's ``files`` (exactly those) instead of refusing
        (:func:`xbar.setaside.remove_earlier`: set aside until the command succeeds).

    Raises
    ------
    ConfigError
        The folder holds one of ``files`` and ``overwrite`` is false, or its run record
        names another command (or does not say which wrote it).
    """
    out = Path(out)
    earlier = [n for n in files if (out / n).exists()]
    if not earlier:
        return
    record = read_record(out)
    if record is None and (out / "config.toml").exists() and "config.toml" in earlier:
        # no run.json: this config.toml is not a record of ours (a user's own config, say)
        raise ConfigError(
            "holds a config.toml that no run record (run.json) accounts for; use another --out",
            source=str(out),
        )
    if record is not None and not isinstance(record.get("command"), str):
        raise ConfigError(
            "holds a run record that does not say which command wrote it; use another --out",
            source=str(out),
        )
    other = written_by_other(out, command)
    if other is not None:
        raise ConfigError(
            f"holds the results of another command (`{other}`); use another --out",
            source=str(out),
        )
    if not overwrite:
        raise ConfigError(
            f"holds an earlier run's results ({', '.join(earlier[:3])}); use "
            "another --out or --overwrite to replace them",
            source=str(out),
        )
    from xbar.setaside import remove_earlier

    remove_earlier(out, earlier, files)

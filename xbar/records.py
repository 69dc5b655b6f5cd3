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
"""

from __future__ import annotations

import hashlib
import json
import shlex
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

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

"""One writer per output folder: a command holds a lock on its ``--out`` folder while it runs.

Two commands writing one folder at once -- two ``xbar run … --overwrite``, a run and a sweep --
would interleave their rows. A command that writes a folder (:func:`writes_folder` marks its
parser) takes an operating-system lock (``flock``) on ``DIR/.xbar.lock`` before it reads or
writes anything there, and writes into that file who holds it (command, process id, host,
start time). A second command is refused at once with the holder named. The operating system
drops a lock with the process that held it, so a lock file left by a killed process is no
lock: the next command takes it (and says whose it was). The file is removed when the lock is
released (while still held, so that a command waiting on the removed file takes the lock of
the new one instead), and so is a folder the lock created if nothing else was written there.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import socket
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from xbar.errors import ConfigError

#: The lock file, inside the folder; it holds the holder's record (JSON).
LOCK_NAME = ".xbar.lock"


def writes_folder(parser: argparse.ArgumentParser) -> None:
    """Mark ``parser``'s command as one that writes the folder ``--out``: the command line
    runs it holding :func:`folder_lock` on that folder."""
    parser.set_defaults(writes_folder=True)


def _holder(path: Path) -> dict:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _try_lock(path: Path) -> int | None:
    """An open descriptor of ``path`` holding its exclusive lock, or ``None`` if another
    process holds it."""
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        try:  # the file locked must still be the one at path (a holder removes it on release)
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)


def _describe(holder: dict) -> str:
    if not holder:
        return "another process (it has not said which)"
    since = holder.get("started")
    when = f", since {since}" if since else ""
    command, pid, host = (holder.get(k, "?") for k in ("command", "pid", "host"))
    return f"`{command}` (pid {pid} on {host}{when})"


def _alive(pid: object) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def folder_lock(folder: Path, command: str) -> Iterator[None]:
    """Hold the lock of output folder ``folder`` (created if missing) for ``command``.

    Parameters
    ----------
    folder
        The folder the command writes.
    command
        The command line, for the holder record (what a refused command names).

    Raises
    ------
    ConfigError
        Another process holds the folder's lock (named, with its pid, host and start time).
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ConfigError("is not a folder; give --out a folder", source=str(folder), field="--out")
    created = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK_NAME
    fd = _try_lock(path)
    if fd is None:
        raise ConfigError(
            f"is being written by {_describe(_holder(path))}; wait for it to finish or use "
            "another --out",
            source=str(folder),
            field="--out",
        )
    try:
        earlier = _holder(path)  # a record left by a killed process
        if (
            earlier
            and earlier.get("host") == socket.gethostname()
            and not _alive(earlier.get("pid"))
        ):
            print(
                f"xbar: {folder}: the lock of {_describe(earlier)} was left by a process that "
                "no longer runs; taken over",
                file=sys.stderr,
            )
        record = {
            "command": command,
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": time.strftime("%Y-%m-%d %H:%M:%S"),
        }
        os.ftruncate(fd, 0)
        os.pwrite(fd, (json.dumps(record) + "\n").encode(), 0)
        yield
    finally:
        try:
            path.unlink()
        except OSError:
            pass
        os.close(fd)  # releases the lock
        if created:
            try:
                folder.rmdir()  # only if the command wrote nothing there
            except OSError:
                pass

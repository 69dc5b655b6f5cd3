"""``--overwrite`` without losing the earlier results to a run that fails.

A command told to replace an earlier run's results in its folder calls :func:`remove_earlier`
for them.  Inside :func:`overwrite_guard` (the command line runs every folder-writing command
in one) they are not deleted but moved into ``DIR/.xbar-earlier/``: when the command ends
normally they are deleted; when it fails (any exception but an interrupt) the files it wrote
under the same names are removed and the earlier ones put back, so that the folder holds the
earlier run, whole, as before the command.  An interrupted command keeps what it computed
(a resume continues it) and leaves the earlier results in ``DIR/.xbar-earlier/``, and says
so.  Outside a guard (xbar called from Python) :func:`remove_earlier` deletes, as asked.
"""

from __future__ import annotations

import fnmatch
import shutil
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

#: The folder, inside the output folder, holding the results an overwrite replaces.
ASIDE_NAME = ".xbar-earlier"


@dataclass
class _Aside:
    folder: Path
    patterns: tuple[str, ...]
    moved: list[str] = field(default_factory=list)

    @property
    def where(self) -> Path:
        return self.folder / ASIDE_NAME


_GUARD: list[_Aside] | None = None


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


def remove_earlier(folder: str | Path, names: Iterable[str], patterns: Iterable[str]) -> None:
    """Replace an earlier run: its files and folders ``names`` (inside ``folder``) are deleted,
    or inside :func:`overwrite_guard` moved aside until the command ends.

    Parameters
    ----------
    folder
        The output folder.
    names
        The earlier results to replace (names inside ``folder``; missing ones are skipped).
    patterns
        Glob patterns of every name the command writes in ``folder`` (what a failed command's
        own files are recognised by when the earlier ones are put back).
    """
    folder = Path(folder)
    names = [n for n in dict.fromkeys(names) if (folder / n).exists() or (folder / n).is_symlink()]
    if _GUARD is None:
        for n in names:
            _remove(folder / n)
        return
    aside = next((a for a in _GUARD if a.folder == folder), None)
    if aside is None:
        aside = _Aside(folder, tuple(patterns))
        _remove(aside.where)  # results an earlier interrupted overwrite left aside
        aside.where.mkdir()
        _GUARD.append(aside)
    else:
        aside.patterns = tuple(dict.fromkeys((*aside.patterns, *patterns)))
    for n in names:
        (folder / n).rename(aside.where / n)
        aside.moved.append(n)


def _put_back(aside: _Aside) -> None:
    for p in list(aside.folder.iterdir()):
        if p.name != ASIDE_NAME and any(fnmatch.fnmatch(p.name, pat) for pat in aside.patterns):
            _remove(p)  # the failed command's own output
    for n in aside.moved:
        (aside.where / n).rename(aside.folder / n)
    aside.where.rmdir()


@contextmanager
def overwrite_guard() -> Iterator[None]:
    """Run a command so that an ``--overwrite`` it does is undone if it fails (module notes)."""
    global _GUARD
    outer = _GUARD
    _GUARD = []
    try:
        yield
    except KeyboardInterrupt:
        for a in _GUARD:
            print(
                f"xbar: the results --overwrite replaced are kept in {a.where}",
                file=sys.stderr,
            )
        raise
    except BaseException:
        for a in _GUARD:
            _put_back(a)
        raise
    else:
        for a in _GUARD:
            shutil.rmtree(a.where, ignore_errors=True)
    finally:
        _GUARD = outer

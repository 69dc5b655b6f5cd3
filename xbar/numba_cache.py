"""Keeping numba's on-disk cache of xbar's kernels consistent with their sources.

numba decides whether a cached kernel is current from its *own* source file
only.  A kernel that calls a compiled function of another module, or reads
another module's constants (the rules' ``RC_*`` places, the synapse layout's
``SI_*``), has that code and those values built in: after an edit of the other
module it would load the old build without a word.  :func:`clear_stale` closes
that gap for the package: it keeps a digest of every source file that uses
numba, and when any of them changed since the digest was written it removes
the package's cached kernels (``*.nbi``, ``*.nbc``), so that each is compiled
again from the current sources.  An installed package never changes, so the
check costs one digest of its kernel sources per process.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: The digest file, in the package's ``__pycache__``.
STAMP_NAME = "numba_sources.sha256"


def kernel_sources(package: Path) -> list[Path]:
    """The package's source files that use numba, sorted."""
    out = []
    for path in sorted(package.rglob("*.py")):
        try:
            if b"numba" in path.read_bytes():
                out.append(path)
        except OSError:
            continue
    return out


def sources_digest(package: Path, sources: list[Path]) -> str:
    """SHA-256 of the sources' paths (relative to ``package``) and contents."""
    h = hashlib.sha256()
    for path in sources:
        h.update(str(path.relative_to(package)).encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def cache_dirs(sources: list[Path]) -> list[Path]:
    """Where numba keeps the sources' cached kernels: ``__pycache__`` beside each source,
    and its mirror under ``NUMBA_CACHE_DIR`` when that is set."""
    dirs = {src.parent / "__pycache__" for src in sources}
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        for src in sources:
            parent = src.parent.resolve()
            dirs.add(Path(root) / parent.relative_to(parent.anchor))
    return sorted(dirs)


def clear_stale(package: Path | None = None) -> int:
    """Remove the package's cached kernels if any kernel source changed since last time.

    Parameters
    ----------
    package
        The package folder (default: xbar's).

    Returns
    -------
    int
        The number of cache files removed (0 when the cache was current, or could not
        be checked: a read-only install, a missing ``__pycache__``).
    """
    package = Path(__file__).resolve().parent if package is None else Path(package)
    stamp = package / "__pycache__" / STAMP_NAME
    try:
        sources = kernel_sources(package)
        digest = sources_digest(package, sources)
        if stamp.is_file() and stamp.read_text(encoding="ascii").strip() == digest:
            return 0
        removed = 0
        stems = {src.stem for src in sources}
        for folder in cache_dirs(sources):
            if not folder.is_dir():
                continue
            for f in folder.iterdir():
                if f.suffix in (".nbi", ".nbc") and f.name.split(".", 1)[0] in stems:
                    f.unlink(missing_ok=True)
                    removed += 1
        stamp.parent.mkdir(exist_ok=True)
        tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(digest + "\n", encoding="ascii")
        tmp.replace(stamp)
        return removed
    except OSError:
        return 0

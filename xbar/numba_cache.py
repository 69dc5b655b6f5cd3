"""Keeping numba's on-disk cache of xbar's kernels consistent with their sources.

numba decides whether a cached kernel is current from its *own* source file
only.  A kernel that calls a compiled function of another module (a rule's hook,
a store's entry point chosen by a generic function, a device's physics), or reads
another module's constants, has that code and those values built in: after an edit
of the other module it would load the old build without a word.  :func:`clear_stale` closes
that gap for the package: it keeps a digest of every source file of the
package (a kernel may read any module's constants, not only those that
mention numba), and when any of them changed since the digest was written it
removes the package's cached kernels (``*.nbi``, ``*.nbc``) from where numba
keeps them (``__pycache__`` beside each source, or numba's own layout under
``NUMBA_CACHE_DIR``; one digest per cache location), so that each is compiled
again from the current sources.  An installed package never changes, so the
check costs one digest of its sources per process (a few ms).

A process that imported the old sources and compiles a kernel after the
check (a long run during an edit) can still save a build of the old code; the
next edit clears it again.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: The digest file, in the package's ``__pycache__``.
STAMP_NAME = "numba_sources.sha256"


#: The parts of the package above the network (``tests/test_layers.py`` ranks them): they
#: compile nothing, and no compiled code can reach them, for a part imports only parts
#: below it -- so an edit of them leaves every kernel current.
ABOVE_KERNELS = ("cli.py", "commands", "configref.py", "sweeps", "experiments")


def kernel_sources(package: Path) -> list[Path]:
    """The source files a kernel can depend on, sorted: every module of the package (a
    kernel may read any module's constants) except those of :data:`ABOVE_KERNELS`."""
    return sorted(
        p
        for p in package.rglob("*.py")
        if "__pycache__" not in p.parts and p.relative_to(package).parts[0] not in ABOVE_KERNELS
    )


def sources_digest(package: Path, sources: list[Path]) -> str:
    """SHA-256 of the sources' paths (relative to ``package``) and contents."""
    h = hashlib.sha256()
    for path in sources:
        h.update(str(path.relative_to(package)).encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _user_cache_subpath(src: Path) -> str:
    """numba's folder name for ``src``'s kernels under ``NUMBA_CACHE_DIR``:
    ``<parent>_<sha1 of the parent's absolute path>``."""
    try:
        from numba.core.caching import _CacheLocator

        return _CacheLocator.get_suitable_cache_subpath(str(src))
    except (ImportError, AttributeError):  # the same rule, should numba move it
        parent = os.path.dirname(os.path.abspath(src))
        return "_".join([os.path.split(parent)[-1], hashlib.sha1(parent.encode()).hexdigest()])


def cache_dirs(sources: list[Path]) -> list[Path]:
    """Where numba keeps the sources' cached kernels: under ``NUMBA_CACHE_DIR`` when that is
    set (numba's own layout), else ``__pycache__`` beside each source."""
    root = os.environ.get("NUMBA_CACHE_DIR")
    if root:
        return sorted({Path(root) / _user_cache_subpath(src) for src in sources})
    return sorted({src.parent / "__pycache__" for src in sources})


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
    root = os.environ.get("NUMBA_CACHE_DIR", "")
    # one digest per cache location: a run with NUMBA_CACHE_DIR set must not trust a digest
    # written for the in-tree caches, or the other way round
    tag = hashlib.sha1(root.encode()).hexdigest()[:12] if root else ""
    stamp = package / "__pycache__" / (f"{tag}.{STAMP_NAME}" if tag else STAMP_NAME)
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

"""Where the shipped data folders (``device_models/``, ``circuits/``) are, and how much memory
a command may plan to use.

In a wheel they are copied inside the package (``xbar/device_models``); in an
editable checkout they sit at the repository root beside ``xbar/``.  Both are
found by :func:`data_dir`.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """Return the folder of shipped data called ``name``.

    Parameters
    ----------
    name
        ``"device_models"`` or ``"circuits"``.

    Raises
    ------
    FileNotFoundError
        If neither the installed nor the checkout location holds it.
    """
    for candidate in (_PACKAGE_DIR / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"xbar's {name}/ folder was not found next to the package ({_PACKAGE_DIR}); reinstall xbar"
    )


def device_models_dir() -> Path:
    """The folder holding the shipped device model cards."""
    return data_dir("device_models")


def circuits_dir() -> Path:
    """The folder holding the shipped SPICE libraries."""
    return data_dir("circuits")


def memory_limit_bytes() -> int:
    """Half this machine's physical memory: the most one command plans to use before it
    refuses a size (8 GiB where the memory cannot be read)."""
    import os

    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") // 2)
    except (ValueError, OSError, AttributeError):
        return 8 * 2**30


def check_fits(
    need_bytes: float, what: str, *, source: str | None = None, field: str | None = None
) -> None:
    """Refuse work that would need more than :func:`memory_limit_bytes`: a
    :class:`~xbar.errors.ConfigError` "``what`` needs about X GiB; the limit is Y GiB"."""
    from xbar.errors import ConfigError

    limit = memory_limit_bytes()
    if need_bytes > limit:
        raise ConfigError(
            f"{what} needs about {need_bytes / 2**30:.3g} GiB; the limit is "
            f"{limit / 2**30:.3g} GiB (half this machine's memory)",
            source=source,
            field=field,
        )

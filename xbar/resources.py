"""Where the shipped data folders (``device_models/``, ``circuits/``) are.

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

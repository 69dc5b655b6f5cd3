"""Errors raised for bad user input (cards, configs, protocols, data files).

Every error a user can cause by a typo derives from :class:`InputError`, a
``ValueError`` subclass that carries *where* the problem is (a file and a field
path) and *what* rule was broken.  The command line prints it as one line and
exits with status 2; library users can catch ``ValueError`` as usual.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any


class InputError(ValueError):
    """A user-supplied input is invalid.

    Parameters
    ----------
    message
        What is wrong and, where useful, the allowed range.
    source
        The file (or other origin, such as ``"--protocol"``) the input came from.
    field
        Dotted path of the offending field inside ``source``, if any.
    value
        The offending value, if any.
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | Path | None = None,
        field: str | None = None,
        value: Any = None,
    ) -> None:
        self.message = message
        self.source = None if source is None else str(source)
        self.field = field
        self.value = value
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = ""
        if self.source and self.field:
            where = f"{_short(self.source)}: {self.field} "
        elif self.source:
            where = f"{_short(self.source)}: "
        elif self.field:
            where = f"{self.field} "
        text = f"{where}{self.message}"
        # numbers as a user wrote them, not NumPy's reprs (np.float64(0.5) -> 0.5)
        text = _NUMPY_REPR.sub(r"\1", text)
        # one line, whatever a value echoed into the message held
        return text.replace("\r", "\\r").replace("\n", "\\n")


_NUMPY_REPR = re.compile(r"np\.(?:float|int|uint|complex)\d*\(([^()]*)\)")


def _short(source: str) -> str:
    return Path(source).name if ("/" in source or "\\" in source) else source


class CardError(InputError):
    """A device model card is invalid (unknown, missing, mistyped or out-of-range field)."""


class ConfigError(InputError):
    """An experiment or array configuration file is invalid."""


class DataError(InputError):
    """A data file (measurements, images, conductances) cannot be used."""


class ProtocolError(InputError):
    """A condition protocol string (``--protocol``) is malformed."""

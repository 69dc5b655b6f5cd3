"""Reading a TOML file a user gave: one place for every way the file itself can be wrong."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from xbar.errors import ConfigError, InputError


def read_toml(path: str | Path, *, error: type[InputError] = ConfigError) -> dict[str, Any]:
    """Parse ``path`` as UTF-8 TOML.

    Raises
    ------
    InputError
        (of type ``error``) for a missing or unreadable file, a file that is not UTF-8 text
        (saying which encoding it looks like), or invalid TOML (its first line and position).
    """
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise error("file not found", source=source) from None
    except OSError as exc:
        raise error(f"cannot be read: {exc.strerror or exc}", source=source) from None
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise error("is UTF-16 text; save it as UTF-8", source=source)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); "
            "save it as UTF-8",
            source=source,
        ) from None
    try:
        return tomllib.loads(text.removeprefix("\ufeff"))
    except tomllib.TOMLDecodeError as exc:
        first = (str(exc).splitlines() or ["?"])[0]
        raise error(f"is not valid TOML: {first}", source=source) from None
    except RecursionError:
        raise error("is not valid TOML: nested too deeply", source=source) from None

"""Reading a TOML file a user gave: one place for every way the file itself can be wrong."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from xbar.errors import ConfigError, InputError

#: The largest TOML file read, bytes (a config is a few kB).
MAX_TOML_BYTES = 16 << 20


def read_toml(path: str | Path, *, error: type[InputError] = ConfigError) -> dict[str, Any]:
    """Parse ``path`` as UTF-8 TOML.

    Raises
    ------
    InputError
        (of type ``error``) for a missing or unreadable file, one that is not a regular file or
        is larger than :data:`MAX_TOML_BYTES`, a file that is not UTF-8 text
        (saying which encoding it looks like), or invalid TOML (its first line and position).
    """
    path = Path(path)
    source = str(path)
    try:
        if path.exists() and not path.is_file():
            raise error("is not a regular file", source=source)
        size = path.stat().st_size
        if size > MAX_TOML_BYTES:
            raise error(
                f"is {size} bytes, above the {MAX_TOML_BYTES} a config file may have",
                source=source,
            )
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

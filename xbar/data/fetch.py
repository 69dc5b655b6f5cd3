"""Download of the MNIST IDX files with a SHA-256 check.

The files are fetched from :data:`MNIST_BASE_URL` (or any ``http://``,
``https://`` or ``file://`` base URL given), written beside each other in a
folder under their usual names, and each one's SHA-256 is compared with
:data:`MNIST_SHA256` before it is kept.
"""

from __future__ import annotations

import hashlib
import os
import urllib.error
import urllib.request
from pathlib import Path

from xbar.errors import DataError

#: A public mirror of the original MNIST files (gzip IDX).
MNIST_BASE_URL = "https://ossci-datasets.s3.amazonaws.com/mnist/"

#: SHA-256 of the four original MNIST files as distributed by the mirror.
MNIST_SHA256: dict[str, str] = {
    "train-images-idx3-ubyte.gz": "440fcabf73cc546fa21475e81ea370265605f56be210a4024d2ca8f203523609",  # noqa: E501
    "train-labels-idx1-ubyte.gz": "3552534a0a558bbed6aed32b30c495cca23d567ec52cac8be1a0730e8010255c",  # noqa: E501
    "t10k-images-idx3-ubyte.gz": "8d422c7b0a1c1c79245a5bcf07fe86e33eeafee792b84584aec276f5a2dbc4e6",
    "t10k-labels-idx1-ubyte.gz": "f7ae60f92e00ec6debd23a6088c31dbd2371eca3ffa0defaefb259924204aec6",
}


def sha256_file(path: str | Path) -> str:
    """Return the hex SHA-256 of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def fetch_files(
    dest: str | Path,
    checksums: dict[str, str],
    *,
    base_url: str = MNIST_BASE_URL,
    timeout_s: float = 60.0,
    force: bool = False,
) -> list[Path]:
    """Download each file of ``checksums`` from ``base_url`` into ``dest``.

    Parameters
    ----------
    dest
        Destination folder (created if missing).
    checksums
        File name -> expected hex SHA-256.
    base_url
        URL of the folder holding the files (``http(s)://`` or ``file://``).
    timeout_s
        Network timeout per file.
    force
        Download even when a file with the right checksum is already there.

    Returns
    -------
    list of pathlib.Path
        The files, in the order of ``checksums``.

    Raises
    ------
    DataError
        If a download fails or a checksum does not match (the bad file is
        removed; nothing half-written is left under the final name).
    """
    if not base_url.endswith("/"):
        base_url += "/"
    if not base_url.startswith(("http://", "https://", "file://")):
        raise DataError(
            "base URL must start with http://, https:// or file://",
            field="base_url",
            value=base_url,
        )
    import urllib.parse

    try:
        parsed = urllib.parse.urlsplit(base_url)
        if parsed.scheme != "file" and not parsed.hostname:
            raise ValueError("no host name")
        parsed.port  # noqa: B018 - raises ValueError for a malformed port
    except ValueError as exc:
        raise DataError(
            f"base URL is malformed ({exc})", field="base_url", value=base_url
        ) from None
    dest = Path(dest)
    created = not dest.exists()
    dest.mkdir(parents=True, exist_ok=True)
    try:
        return _fetch_into(dest, checksums, base_url, force=force, timeout_s=timeout_s)
    except BaseException:
        if created and dest.is_dir() and not any(dest.iterdir()):
            dest.rmdir()  # a failed fetch leaves no empty folder
        raise


def _fetch_into(
    dest: Path, checksums: dict[str, str], base_url: str, *, force: bool, timeout_s: float
) -> list[Path]:
    paths = []
    for name, expected in checksums.items():
        target = dest / name
        paths.append(target)
        if target.is_file() and not force and sha256_file(target) == expected:
            continue
        part = target.with_name(target.name + ".part")
        url = base_url + name
        try:
            with urllib.request.urlopen(url, timeout=timeout_s) as resp, open(part, "wb") as out:
                for block in iter(lambda: resp.read(1 << 20), b""):
                    out.write(block)
        except (urllib.error.URLError, OSError, ValueError) as exc:
            part.unlink(missing_ok=True)
            raise DataError(f"download of {url} failed: {exc}", source=url) from None
        except BaseException:  # an interrupt: no half-written file is left
            part.unlink(missing_ok=True)
            raise
        got = sha256_file(part)
        if got != expected:
            part.unlink(missing_ok=True)
            raise DataError(
                f"SHA-256 mismatch for {name}: expected {expected}, got {got}", source=url
            )
        os.replace(part, target)
    return paths


def fetch_mnist(dest: str | Path, *, base_url: str = MNIST_BASE_URL, **kwargs) -> list[Path]:
    """Download the four MNIST files into ``dest`` and check their SHA-256.

    See :func:`fetch_files` for the keyword arguments.
    """
    return fetch_files(dest, MNIST_SHA256, base_url=base_url, **kwargs)

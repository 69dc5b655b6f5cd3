"""Reader for the IDX format of MNIST (plain or gzip-compressed).

An IDX file starts with a 4-byte magic number ``0x00 0x00 TYPE NDIM``, then
``NDIM`` big-endian uint32 sizes, then the data in C order.
"""

from __future__ import annotations

import gzip
import math
import zlib
from pathlib import Path

import numpy as np

from xbar.errors import DataError

#: IDX type codes and the big-endian numpy dtypes they denote.
IDX_DTYPES: dict[int, str] = {
    0x08: "u1",
    0x09: "i1",
    0x0B: ">i2",
    0x0C: ">i4",
    0x0D: ">f4",
    0x0E: ">f8",
}


#: The largest IDX file read (after decompression), bytes: MNIST's largest is 47 MB.
MAX_IDX_BYTES = 1 << 30


def _open_bytes(path: Path) -> bytes:
    if not path.is_file():
        raise DataError("is not a regular file", source=path)
    if path.stat().st_size > MAX_IDX_BYTES:
        raise DataError(
            f"is {path.stat().st_size} bytes, above the {MAX_IDX_BYTES} an IDX file may have",
            source=path,
        )
    with open(path, "rb") as fh:
        head = fh.read(2)
    try:
        if head == b"\x1f\x8b":
            with gzip.open(path, "rb") as fh:
                data = fh.read(MAX_IDX_BYTES + 1)
            if len(data) > MAX_IDX_BYTES:
                raise DataError(
                    f"decompresses to more than the {MAX_IDX_BYTES} bytes an IDX file may have",
                    source=path,
                )
            return data
        return path.read_bytes()
    except (OSError, EOFError, zlib.error) as exc:
        what = "is a damaged gzip file" if head == b"\x1f\x8b" else "cannot be read"
        raise DataError(f"{what} ({exc})", source=path) from None


def read_idx(path: str | Path) -> np.ndarray:
    """Read an IDX file, gzip-compressed or not (detected from its content).

    Parameters
    ----------
    path
        The file, e.g. ``t10k-images-idx3-ubyte.gz``.

    Returns
    -------
    numpy.ndarray
        The array with the file's shape, in native byte order (uint8 for MNIST).

    Raises
    ------
    DataError
        If the file is missing, has a bad magic number, or its size does not
        match its header.
    """
    path = Path(path)
    if not path.is_file():
        raise DataError("IDX file not found", source=path)
    raw = _open_bytes(path)
    if len(raw) < 4 or raw[0] != 0 or raw[1] != 0:
        raise DataError("not an IDX file (bad magic number)", source=path)
    type_code, ndim = raw[2], raw[3]
    if type_code not in IDX_DTYPES:
        raise DataError(f"unknown IDX type code 0x{type_code:02x}", source=path, value=type_code)
    header_len = 4 + 4 * ndim
    if len(raw) < header_len:
        raise DataError("IDX header is truncated", source=path)
    shape = tuple(int(s) for s in np.frombuffer(raw, dtype=">u4", count=ndim, offset=4))
    dtype = np.dtype(IDX_DTYPES[type_code])
    expected = math.prod(shape) * dtype.itemsize  # Python ints: no overflow
    if len(raw) - header_len != expected:
        raise DataError(
            f"IDX data size {len(raw) - header_len} bytes does not match header shape {shape} "
            f"({expected} bytes)",
            source=path,
        )
    data = np.frombuffer(raw, dtype=dtype, offset=header_len).reshape(shape)
    return data.astype(dtype.newbyteorder("="), copy=True)


def write_idx(path: str | Path, array: np.ndarray, *, compress: bool = False) -> None:
    """Write ``array`` (uint8) as an IDX file, gzip-compressed if ``compress``.

    Used by the tests and by anyone preparing their own IDX data.
    """
    array = np.ascontiguousarray(array, dtype=np.uint8)
    header = bytes([0, 0, 0x08, array.ndim]) + np.asarray(array.shape, dtype=">u4").tobytes()
    payload = header + array.tobytes()
    if compress:
        payload = gzip.compress(payload, mtime=0)
    Path(path).write_bytes(payload)

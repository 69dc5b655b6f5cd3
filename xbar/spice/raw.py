"""Reader of SPICE raw files (binary or ASCII) as written by ``ngspice -b -r FILE``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from xbar.errors import DataError


@dataclass(frozen=True)
class RawPlot:
    """One plot of a raw file.

    Attributes
    ----------
    title, plotname
        Header fields.
    names
        Vector names, lower case as ngspice writes them (``v(wl_0_0)``, ``i(vsense_0)``).
    data
        ``(points, variables)`` values at full double precision.
    """

    title: str
    plotname: str
    names: tuple[str, ...]
    data: np.ndarray

    def vector(self, name: str) -> np.ndarray:
        """The values of one vector, ``(points,)``; ``KeyError`` names close matches."""
        key = name.lower()
        try:
            k = self.names.index(key)
        except ValueError:
            raise KeyError(f"no vector {name!r} in raw plot {self.plotname!r}") from None
        return self.data[:, k]

    def as_dict(self) -> dict[str, np.ndarray]:
        """Every vector by name."""
        return {n: self.data[:, k] for k, n in enumerate(self.names)}


def read_raw(path: str | Path) -> list[RawPlot]:
    """Read every plot of a raw file.

    Parameters
    ----------
    path
        An ngspice raw file (binary or ASCII).

    Returns
    -------
    list of RawPlot
        Its plots, in order.

    Raises
    ------
    DataError
        When the file is not a real-valued SPICE raw file.
    """
    path = Path(path)
    blob = path.read_bytes()
    plots: list[RawPlot] = []
    pos = 0
    while pos < len(blob):
        header: dict[str, str] = {}
        names: list[str] = []
        while True:
            end = blob.index(b"\n", pos)
            line = blob[pos:end].decode("latin-1")
            pos = end + 1
            if line.startswith("Variables:"):
                nvar = int(header["no. variables"])
                for _ in range(nvar):
                    end = blob.index(b"\n", pos)
                    fields = blob[pos:end].decode("latin-1").split()
                    pos = end + 1
                    names.append(fields[1].lower())
                continue
            if line.startswith("Binary:") or line.startswith("Values:"):
                kind = line.split(":")[0]
                break
            if ":" in line:
                k, v = line.split(":", 1)
                header[k.strip().lower()] = v.strip()
        if "complex" in header.get("flags", "").lower():
            raise DataError("complex raw files are not supported", source=str(path))
        npts = int(header["no. points"])
        nvar = len(names)
        if kind == "Binary":
            nbytes = 8 * npts * nvar
            data = np.frombuffer(blob, dtype="<f8", count=npts * nvar, offset=pos).reshape(
                npts, nvar
            )
            pos += nbytes
        else:
            values: list[float] = []
            while len(values) < npts * nvar:
                end = blob.find(b"\n", pos)
                end = len(blob) if end < 0 else end
                toks = blob[pos:end].decode("latin-1").split()
                pos = end + 1
                if not toks:
                    continue
                values.append(float(toks[-1]))
            data = np.array(values).reshape(npts, nvar)
        plots.append(
            RawPlot(header.get("title", ""), header.get("plotname", ""), tuple(names), data.copy())
        )
        while pos < len(blob) and blob[pos : pos + 1] in (b"\n", b"\r"):
            pos += 1
    if not plots:
        raise DataError("no plot found in raw file", source=str(path))
    return plots

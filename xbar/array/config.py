"""Array configuration files (TOML) for the ``xbar array`` and ``xbar netlist`` commands.

.. code-block:: toml

    [array]
    rows = 64               # word lines (inputs)
    cols = 64               # bit lines (outputs)
    tile_rows = 0           # rows per physical array (0: one array); tile_cols likewise
    topology = "1R"         # "1R" or "1T1R"
    r_wire_row = 2.5        # ohm per segment along a word line
    r_wire_col = 2.5        # ohm per segment along a bit line
    r_driver = 1.0          # ohm at each word line's driven end
    r_sense = 1.0           # ohm from each bit line's end to virtual ground
    r_access_on = 1000.0    # ohm, 1T1R only
    [cells]
    conductance_file = "g.npy"    # rows×cols siemens (.npy or .csv); or instead:
    # card = "rram"; state = "random"; seed = 1
    [read]
    voltages_file = "v.csv"       # reads×rows volts (.npy or .csv)

With ``tile_rows`` or ``tile_cols`` the ``rows x cols`` cells are split over a grid of physical
arrays (tiles, numbered row by row from 0; the last of a row or column of the grid may be
smaller), each with its own wires, drivers and sense amplifiers: column ``j``'s output is the
sum of the sense currents of the tiles that hold it, as a tiled chip sums partial outputs
digitally.  ``xbar netlist CONFIG --tile K`` writes one tile.

Relative paths resolve against the config file's folder.  Every problem is a
:class:`~xbar.errors.ConfigError` naming the file and the field.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from xbar import schema
from xbar.array.iv import OhmicIV, SinhIV, iv_from_card
from xbar.array.params import RESISTANCE_KEYS, CrossbarParams, WireTable
from xbar.errors import ConfigError, InputError
from xbar.schema import param


@dataclass(frozen=True, kw_only=True)
class ArrayTable(WireTable):
    """The array: its topology and parasitic resistances (the keys an experiment's [synapses]
    table shares, WireTable), and its size."""

    rows: int = param(doc="Word lines (inputs).", lo=1)
    cols: int = param(doc="Bit lines (outputs).", lo=1)
    tile_rows: int = param(
        0,
        "Rows per physical array: the cells are split over a grid of arrays, each with its "
        "own wires, drivers and sense amplifiers, and a column's output is the sum of its "
        "tiles' sense currents (0, or at least rows: one array).",
        lo=0,
    )
    tile_cols: int = param(
        0, "Columns per physical array (0, or at least cols: one array across).", lo=0
    )

    def check(self) -> list[tuple[str, str]]:
        """The wires' ranges, and a tile of at least two rows."""
        if self.tile_rows == 1:
            return [("tile_rows", "a tile needs at least 2 rows (got 1; 0: one array)")]
        return super().check()


@dataclass(frozen=True)
class CellsTable:
    """The cells' conductances: from a file, or drawn from a device card."""

    conductance_file: str | None = param(
        None,
        "rows x cols conductances in S (.npy or .csv), relative to the config "
        "file's folder; or instead give card.",
    )
    card: str | None = param(
        None, "Device card name (see xbar devices) or path (relative to the config file's folder)."
    )
    state: str = param(
        "random",
        'With card: "random" (uniform in the card\'s window, snapped to its '
        'levels) or "initial" (each cell\'s initial state).',
        choices=("random", "initial"),
    )
    seed: int = param(
        0, "With card: seed of the device-to-device spread and the random state.", lo=0
    )

    def check(self) -> list[tuple[str, str]]:
        """Exactly one of conductance_file and card."""
        if self.conductance_file is not None and self.card is not None:
            return [("card", "give either conductance_file or card, not both")]
        if self.conductance_file is None and self.card is None:
            return [("conductance_file", "is required (or card, with state and seed)")]
        return []


@dataclass(frozen=True)
class ReadTable:
    """The word-line voltages of the reads."""

    voltages_file: str | None = param(
        None,
        "reads x rows word-line voltages in V (.npy or .csv), relative to the "
        "config file's folder; or instead give voltage_V.",
    )
    voltage_V: float | None = param(
        None, "One read with every word line at this voltage.", unit="V"
    )

    def check(self) -> list[tuple[str, str]]:
        """Exactly one of voltages_file and voltage_V."""
        if self.voltages_file is not None and self.voltage_V is not None:
            return [("voltage_V", "give either voltages_file or voltage_V, not both")]
        if self.voltages_file is None and self.voltage_V is None:
            return [("voltages_file", "is required (or voltage_V)")]
        return []


@dataclass(frozen=True)
class ArrayFile:
    """An array config file: ``[array]``, ``[cells]`` and ``[read]``."""

    array: ArrayTable = param(doc="The array.")
    cells: CellsTable = param(doc="The cells.")
    read: ReadTable = param(doc="The reads.")


@dataclass(frozen=True)
class ArrayConfig:
    """A loaded, validated array configuration.

    Attributes
    ----------
    path
        The config file.
    params
        The array.
    g_S
        ``(rows, cols)`` cell conductances, S.
    v_V
        ``(reads, rows)`` read voltages, V.
    iv
        The cells' read law (from the card; ohmic for a conductance file).
    seed
        The seed of a random state, or None.
    resolved
        The configuration with every path made absolute (written beside results).
    notes
        Warnings about the config that do not stop it (e.g. a field the topology ignores),
        one line each; the commands print them on stderr.
    """

    path: Path
    params: CrossbarParams
    g_S: np.ndarray
    v_V: np.ndarray
    iv: OhmicIV | SinhIV = field(default_factory=OhmicIV)
    seed: int | None = None
    resolved: dict[str, Any] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    tile_rows: int = 0
    tile_cols: int = 0

    @property
    def tile_shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of a full tile (the whole array when untiled)."""
        r, c = self.params.shape
        return _span(self.tile_rows, r), _span(self.tile_cols, c)

    @property
    def n_tiles(self) -> int:
        """Tiles in all (1: one array)."""
        (r, c), (tr, tc) = self.params.shape, self.tile_shape
        return -(-r // tr) * -(-c // tc)

    def tile_block(self, tile: int) -> tuple[slice, slice]:
        """The rows and columns of the whole array that tile ``tile`` holds (tiles numbered
        row by row from 0); :class:`~xbar.errors.ConfigError` naming ``--tile`` for one
        that does not exist."""
        (r, c), (tr, tc) = self.params.shape, self.tile_shape
        n_ct = -(-c // tc)
        if not 0 <= tile < self.n_tiles:
            raise ConfigError(
                f"--tile {tile} does not exist: this array has {self.n_tiles} tile(s), "
                f"0 .. {self.n_tiles - 1}",
                source=str(self.path),
                field="--tile",
                value=tile,
            )
        rt, ct = divmod(tile, n_ct)
        return slice(rt * tr, min(r, (rt + 1) * tr)), slice(ct * tc, min(c, (ct + 1) * tc))

    def tile_params(self, tile: int) -> CrossbarParams:
        """The :class:`CrossbarParams` of tile ``tile``: its size, the array's wires."""
        rows, cols = self.tile_block(tile)
        return replace(self.params, rows=rows.stop - rows.start, cols=cols.stop - cols.start)


def _span(size: int, total: int) -> int:
    """A tile size as used: 0, or one at least ``total``, is ``total``."""
    return total if size <= 0 or size >= total else int(size)


def load_matrix(path: Path, *, source: str, field: str) -> np.ndarray:
    """Load a 2-D float array from ``.npy`` or ``.csv``; missing or unreadable files are refused."""
    if not path.is_file():
        raise ConfigError(f"file not found: {path}", source=source, field=field, value=str(path))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # e.g. loadtxt's "input contained no data"
            if path.suffix.lower() == ".npy":
                raw = np.load(path, allow_pickle=False)
                if not isinstance(raw, np.ndarray):
                    raise ConfigError(
                        f"must hold one array, not an archive ({path.name})",
                        source=source,
                        field=field,
                    )
                if raw.dtype.kind not in "biuf":
                    raise ConfigError(
                        f"must hold real numbers (got dtype {raw.dtype} in {path.name})",
                        source=source,
                        field=field,
                    )
                arr = np.asarray(raw, dtype=float)
            elif path.suffix.lower() == ".csv":
                arr = np.loadtxt(path, delimiter=",", ndmin=2, dtype=float)
            else:
                raise ConfigError(
                    f"must be a .npy or .csv file (got {path.name})", source=source, field=field
                )
    except InputError:
        raise
    except (OSError, ValueError, TypeError) as exc:
        raise ConfigError(f"cannot read {path.name}: {exc}", source=source, field=field) from None
    if arr.size == 0:
        raise ConfigError(
            f"holds no numbers (got shape {arr.shape} in {path.name})", source=source, field=field
        )
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2:
        raise ConfigError(
            f"must hold a 2-D array (got shape {arr.shape})", source=source, field=field
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise ConfigError(
            f"holds a value that is not finite ({arr[i, j]} at row {i}, column {j}) in {path.name}",
            source=source,
            field=field,
        )
    return arr


def load_array_config(path: str | Path) -> ArrayConfig:
    """Read and validate an array config.

    Parameters
    ----------
    path
        The TOML file.

    Returns
    -------
    ArrayConfig

    Raises
    ------
    ConfigError
        For a missing or malformed file, an unknown key (with a close-match hint),
        a wrong type, a negative or non-finite resistance, a missing data file or
        a data file of the wrong shape.
    """
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ConfigError(f"config file not found: {path}", source=source)
    from xbar.tomlread import read_toml

    return array_config_from_dict(read_toml(path), path=path)


def array_config_from_dict(data: dict[str, Any], *, path: Path) -> ArrayConfig:
    """Validate a parsed array config (as :func:`load_array_config`); data files are found
    relative to ``path``'s folder and errors name ``path``."""
    path = Path(path)
    source = str(path)
    doc = schema.build(ArrayFile, data, source=source, error=ConfigError, what="table")
    folder = path.resolve().parent
    arr = doc.array
    topology = arr.topology
    res = {key: getattr(arr, key) for key in RESISTANCE_KEYS}
    from xbar.resources import check_fits

    check_fits(
        30 * 8 * arr.rows * arr.cols,  # ~30 float64 arrays of the cells
        f"rows x cols = {arr.rows} x {arr.cols}",
        source=source,
        field="array.rows",
    )
    params = arr.crossbar(arr.rows, arr.cols)
    resolved: dict[str, Any] = {
        "array": {"rows": params.rows, "cols": params.cols, "topology": topology, **res}
    }
    tiling = {"tile_rows": arr.tile_rows, "tile_cols": arr.tile_cols}
    if arr.tile_rows or arr.tile_cols:
        resolved["array"].update(tiling)
    notes: list[str] = []
    if topology == "1R" and res["r_access_on"] != 0:
        notes.append(
            f"{path.name}: array.r_access_on = {res['r_access_on']!r} is ignored: "
            "topology '1R' has no access transistors"
        )

    cells = doc.cells
    iv: OhmicIV | SinhIV = OhmicIV()
    seed = None
    if cells.conductance_file is not None:
        gpath = (folder / cells.conductance_file).resolve()
        g = load_matrix(gpath, source=source, field="cells.conductance_file")
        if g.shape != params.shape:
            raise ConfigError(
                f"must be rows x cols = {params.rows} x {params.cols} "
                f"(got {g.shape[0]} x {g.shape[1]} "
                f"in {gpath.name})",
                source=source,
                field="cells.conductance_file",
            )
        if (g < 0).any():
            i, j = np.argwhere(g < 0)[0]
            raise ConfigError(
                f"conductances must be >= 0 S (got {g[i, j]} at row {i}, column {j})",
                source=source,
                field="cells.conductance_file",
            )
        resolved["cells"] = {"conductance_file": str(gpath)}
    else:
        g, iv, seed, card_ref = _cells_from_card(cells, params, folder, source)
        resolved["cells"] = {"card": card_ref, "state": cells.state, "seed": seed}

    read = doc.read
    if read.voltage_V is not None:
        v0 = read.voltage_V
        resolved["read"] = {"voltage_V": v0}
        return ArrayConfig(
            path=path,
            params=params,
            g_S=g,
            v_V=np.full((1, params.rows), v0),
            iv=iv,
            seed=seed,
            resolved=resolved,
            notes=tuple(notes),
            **tiling,
        )
    vpath = (folder / read.voltages_file).resolve()
    v = load_matrix(vpath, source=source, field="read.voltages_file")
    if v.shape[1] != params.rows and v.shape[0] == params.rows and v.shape[1] == 1:
        v = v.T  # a single read written as a column
    if v.shape[1] != params.rows:
        raise ConfigError(
            f"must be reads x rows with rows = {params.rows} (got {v.shape[0]} x {v.shape[1]} in "
            f"{vpath.name})",
            source=source,
            field="read.voltages_file",
        )
    resolved["read"] = {"voltages_file": str(vpath)}
    return ArrayConfig(
        path=path,
        params=params,
        g_S=g,
        v_V=v,
        iv=iv,
        seed=seed,
        resolved=resolved,
        notes=tuple(notes),
        **tiling,
    )


def _cells_from_card(cells: CellsTable, params: CrossbarParams, folder: Path, source: str):
    ref, state, seed = cells.card, cells.state, cells.seed
    candidate = folder / ref
    is_path = "/" in ref or ref.endswith(".toml")
    card_ref = str(candidate.resolve()) if is_path else ref
    from xbar.devices import CellArray, load_card  # the device layer, below this one
    from xbar.devices.variability import quantize

    if is_path and not candidate.is_file():
        raise ConfigError(
            f"card file not found: {candidate.resolve()}",
            source=source,
            field="cells.card",
            value=ref,
        )
    try:
        card = load_card(card_ref)
    except InputError as exc:
        if exc.source == card_ref and exc.field is None:  # the name itself is unknown
            raise ConfigError(exc.message, source=source, field="cells.card", value=ref) from None
        raise
    # two independent streams: device-to-device spread, and the random state
    spread_ss, state_ss = np.random.SeedSequence(seed).spawn(2)
    cells_arr = CellArray.create(card, shape=params.shape, rng=np.random.default_rng(spread_ss))
    if state == "initial":
        g = np.asarray(cells_arr.conductance(), dtype=float)
    else:
        lo, hi = float(cells_arr.g_min_S), float(cells_arr.g_max_S)
        g = np.random.default_rng(state_ss).uniform(lo, hi, params.shape)
        g = quantize(g, lo, hi, int(cells_arr.levels or 0))
    return g, iv_from_card(card), seed, card_ref

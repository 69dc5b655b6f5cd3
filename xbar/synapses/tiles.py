"""Tiles: the grid of physical crossbars a weight matrix is split over.

A weight matrix ``(rows, n_out)`` maps onto a grid of ``n_row_tiles x n_col_tiles`` arrays
(``[synapses] tile_rows``, ``tile_cols``; 0, or a size at least the matrix's, is one array
that way).  Tile ``k = rt * n_col_tiles + ct`` holds the weights of rows
``rt * tile_rows ...`` and weight columns ``ct * tile_cols ...`` (the last tile of a row or
column of the grid may be smaller), and its own physical columns: its weight columns, then
their ``G-`` columns (differential mapping) or its own reference column (reference mapping).
Each tile has its wires, driver and sense resistances and its read; a neuron's input is the
digital sum of its tiles' column outputs.

The store keeps every cell in one global layout (:mod:`xbar.synapses.layout`): physical
columns ``0 .. n_out-1`` are the weights, then the ``G-`` columns ``n_out + j`` or the
reference columns ``n_out + ct``.  :class:`TileGrid` converts between that layout and a
tile's own ``(row, col)``, as the pulse records (``tile``, ``row``, ``col``) and the netlist of
one tile see them.  With one tile both are the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _span(size: int, total: int) -> int:
    """A tile size as used: 0, or one at least ``total``, is ``total``."""
    return total if size <= 0 or size >= total else int(size)


@dataclass(frozen=True)
class TileGrid:
    """The tiles of a ``rows x n_out`` weight matrix (see the module notes).

    Attributes
    ----------
    rows, n_out
        The weight matrix's inputs and weight columns.
    differential
        The mapping: ``G+/G-`` column pairs, else one reference column per tile.
    tile_rows, tile_cols
        Rows and weight columns per tile, as used (at most ``rows``, ``n_out``).
    """

    rows: int
    n_out: int
    differential: bool
    tile_rows: int
    tile_cols: int

    @classmethod
    def create(
        cls, rows: int, n_out: int, *, differential: bool, tile_rows: int = 0, tile_cols: int = 0
    ) -> TileGrid:
        """The grid of ``tile_rows x tile_cols`` tiles (0: one tile that way)."""
        return cls(rows, n_out, bool(differential), _span(tile_rows, rows), _span(tile_cols, n_out))

    @classmethod
    def of_synapses(cls, config, rows: int, n_out: int) -> TileGrid:
        """The grid a ``[synapses]`` config (``mapping``, ``tile_rows``, ``tile_cols``) gives a
        ``(rows, n_out)`` weight matrix."""
        return cls.create(
            rows,
            n_out,
            differential=config.mapping == "differential",
            tile_rows=config.tile_rows,
            tile_cols=config.tile_cols,
        )

    @property
    def n_row_tiles(self) -> int:
        """Tiles down the inputs."""
        return -(-self.rows // self.tile_rows)

    @property
    def n_col_tiles(self) -> int:
        """Tiles across the weight columns."""
        return -(-self.n_out // self.tile_cols)

    @property
    def n_tiles(self) -> int:
        """Tiles in all."""
        return self.n_row_tiles * self.n_col_tiles

    @property
    def n_cols(self) -> int:
        """Physical columns of the global layout (weights, then ``G-`` or reference)."""
        return 2 * self.n_out if self.differential else self.n_out + self.n_col_tiles

    def rows_of(self, tile: int) -> slice:
        """The global rows of ``tile``."""
        rt = tile // self.n_col_tiles
        return slice(rt * self.tile_rows, min(self.rows, (rt + 1) * self.tile_rows))

    def weight_cols_of(self, tile: int) -> np.ndarray:
        """The weight columns of ``tile`` (global indices)."""
        ct = tile % self.n_col_tiles
        return np.arange(ct * self.tile_cols, min(self.n_out, (ct + 1) * self.tile_cols))

    def cols_of(self, tile: int) -> np.ndarray:
        """The physical columns of ``tile`` in the tile's own order (global indices): its
        weight columns, then their ``G-`` columns or its reference column."""
        j = self.weight_cols_of(tile)
        other = j + self.n_out if self.differential else [self.n_out + tile % self.n_col_tiles]
        return np.concatenate([j, np.asarray(other, dtype=np.int64)])

    def shape_of(self, tile: int) -> tuple[int, int]:
        """``(rows, physical columns)`` of ``tile``."""
        r = self.rows_of(tile)
        return r.stop - r.start, self.cols_of(tile).size

    def check_tile(self, tile: int, *, field: str = "tile") -> int:
        """``tile`` as an int, or :class:`~xbar.errors.InputError` naming ``field``."""
        from xbar.errors import InputError

        if not (0 <= int(tile) < self.n_tiles):
            raise InputError(
                f"tile {tile} does not exist: this array has {self.n_tiles} tile(s), "
                f"0 .. {self.n_tiles - 1}",
                field=field,
                value=tile,
            )
        return int(tile)

    def to_local(self, row: np.ndarray, col: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(tile, row, col)`` within the tile of global cells ``(row, col)`` (a ``row`` of
        -1, a whole column, stays -1 and is placed in the column's first row tile)."""
        row = np.asarray(row, dtype=np.int64)
        col = np.asarray(col, dtype=np.int64)
        n, tc = self.n_out, self.tile_cols
        rt = np.where(row >= 0, row // self.tile_rows, 0)
        weight = col < n
        if self.differential:
            j = np.where(weight, col, col - n)
            ct = j // tc
            width = np.minimum(n, (ct + 1) * tc) - ct * tc
            local = np.where(weight, j - ct * tc, width + j - ct * tc)
        else:
            ct = np.where(weight, col // tc, col - n)
            width = np.minimum(n, (ct + 1) * tc) - ct * tc
            local = np.where(weight, col - ct * tc, width)
        lrow = np.where(row >= 0, row - rt * self.tile_rows, -1)
        return rt * self.n_col_tiles + ct, lrow, local

    def to_global(
        self, tile: np.ndarray, row: np.ndarray, col: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The global ``(row, col)`` of cells ``(row, col)`` of ``tile`` (inverse of
        :meth:`to_local`)."""
        tile = np.asarray(tile, dtype=np.int64)
        row = np.asarray(row, dtype=np.int64)
        col = np.asarray(col, dtype=np.int64)
        rt, ct = np.divmod(tile, self.n_col_tiles)
        n, tc = self.n_out, self.tile_cols
        width = np.minimum(n, (ct + 1) * tc) - ct * tc
        weight = col < width
        if self.differential:
            gcol = np.where(weight, ct * tc + col, n + ct * tc + col - width)
        else:
            gcol = np.where(weight, ct * tc + col, n + ct)
        grow = np.where(row >= 0, rt * self.tile_rows + row, -1)
        return grow, gcol

    def local_in_range(self, tile: np.ndarray, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """Whether each ``(tile, row, col)`` names a cell of an existing tile (a ``row`` of
        -1 is a whole column)."""
        tile = np.asarray(tile, dtype=np.int64)
        ok = (tile >= 0) & (tile < self.n_tiles)
        t = np.where(ok, tile, 0)
        rt, ct = np.divmod(t, self.n_col_tiles)
        height = np.minimum(self.rows, (rt + 1) * self.tile_rows) - rt * self.tile_rows
        width = np.minimum(self.n_out, (ct + 1) * self.tile_cols) - ct * self.tile_cols
        phys = 2 * width if self.differential else width + 1
        row = np.asarray(row)
        col = np.asarray(col)
        return ok & (row >= -1) & (row < height) & (col >= 0) & (col < phys)

"""Grid geometry: where a grid lies in the world, and world <-> cell in one place.

Grids are laid out like images (and like the authors' ``.npy`` coarse maps): ``grid[row, col]``,
row 0 at the top (north, the largest y), column 0 at the west (the smallest x). A grid's origin is
the world (x, y) of the outer corner of its top-left cell.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import TypeVar

import numpy as np

_G = TypeVar("_G", bound="GridSpec")


@dataclass(frozen=True)
class GridSpec:
    """Placement of a 2-D grid in the world frame.

    Attributes:
        origin_x: world x of the grid's west edge [m].
        origin_y: world y of the grid's north edge [m].
        cell_size: side of one square cell [m] (for coarse maps: the MPP).
        rows: number of rows (north to south).
        cols: number of columns (west to east).
    """

    origin_x: float
    origin_y: float
    cell_size: float
    rows: int
    cols: int

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """World bounds (x_min, x_max, y_min, y_max) [m]."""
        return (
            self.origin_x,
            self.origin_x + self.cols * self.cell_size,
            self.origin_y - self.rows * self.cell_size,
            self.origin_y,
        )

    def world_to_grid(self, x, y):
        """Grid coordinates (row, col) of world point(s) (x, y), in cells: cell (r, c) spans
        [r, r + 1) x [c, c + 1)."""
        with np.errstate(over="ignore", invalid="ignore"):  # a point at 1e308 is at inf
            row = (self.origin_y - np.asarray(y, dtype=np.float64)) / self.cell_size
            col = (np.asarray(x, dtype=np.float64) - self.origin_x) / self.cell_size
        return row, col

    def world_to_cell(self, x, y):
        """Cell (row, col) holding world point(s) (x, y); may lie outside the grid (a point
        too far for 64-bit cells, or not finite, at a cell far outside it)."""
        row, col = self.world_to_grid(x, y)
        return _cells(row), _cells(col)

    def moved(self: _G, dx: float, dy: float) -> _G:
        """The same grid moved by (dx, dy) [m] in the world."""
        return replace(self, origin_x=self.origin_x + dx, origin_y=self.origin_y + dy)

    def cell_to_world(self, row, col):
        """World (x, y) of the centre(s) of cell(s) (row, col)."""
        x = self.origin_x + (np.asarray(col, dtype=np.float64) + 0.5) * self.cell_size
        y = self.origin_y - (np.asarray(row, dtype=np.float64) + 0.5) * self.cell_size
        return x, y

    def value_at(self, grid: np.ndarray, x, y, outside):
        """The value of ``grid`` (laid out by this spec) in the cell(s) holding world point(s)
        (x, y); ``outside`` off the grid."""
        row, col = self.world_to_cell(x, y)
        inside = self.contains(row, col)
        out = np.full(np.shape(row), outside, dtype=grid.dtype)
        out[inside] = grid[row[inside], col[inside]]
        return out

    def contains(self, row, col):
        """Whether cell(s) (row, col) lie inside the grid."""
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.rows) & (col >= 0) & (col < self.cols)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> GridSpec:
        return cls(
            origin_x=float(data["origin_x"]),
            origin_y=float(data["origin_y"]),
            cell_size=float(data["cell_size"]),
            rows=int(data["rows"]),
            cols=int(data["cols"]),
        )

    @classmethod
    def covering(
        cls,
        x_min: float,
        x_max: float,
        y_min: float,
        y_max: float,
        cell_size: float,
        border: int = 0,
    ) -> GridSpec:
        """The grid of ``cell_size`` whose interior starts at the north-west corner (x_min, y_max)
        and covers the bounds, with ``border`` extra cells on every side."""
        cols = int(np.ceil((x_max - x_min) / cell_size - 1e-9)) + 2 * border
        rows = int(np.ceil((y_max - y_min) / cell_size - 1e-9)) + 2 * border
        return cls(
            origin_x=round(float(x_min - border * cell_size), 6),
            origin_y=round(float(y_max + border * cell_size), 6),
            cell_size=float(cell_size),
            rows=max(rows, 1),
            cols=max(cols, 1),
        )


@dataclass(frozen=True)
class WarpedGridSpec(GridSpec):
    """A grid laid over the world through a monotone piecewise-linear warp along each axis, as
    a hand-drawn map lies over the house it shows (each stretch drawn at its own scale).

    ``x_knots`` pairs world x [m] (increasing) with column coordinates (increasing; column c
    spans [c, c + 1)); ``y_knots`` pairs world y [m] (increasing) with row coordinates
    (decreasing: row 0 is north). Past the end knots the end stretches go on. ``origin_x``,
    ``origin_y`` and ``cell_size`` give the grid's north-west corner and its mean cell size, for
    what needs one scale (a figure's extent).
    """

    x_knots: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())
    y_knots: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())

    def world_to_grid(self, x, y):
        col = _interp(np.asarray(x, dtype=np.float64), *self.x_knots)
        row = _interp(np.asarray(y, dtype=np.float64), *self.y_knots)
        return row, col

    def moved(self, dx: float, dy: float) -> WarpedGridSpec:
        x_world, x_cells = self.x_knots
        y_world, y_cells = self.y_knots
        return replace(
            super().moved(dx, dy),
            x_knots=(tuple(v + dx for v in x_world), x_cells),
            y_knots=(tuple(v + dy for v in y_world), y_cells),
        )

    def cell_to_world(self, row, col):
        x = _interp(np.asarray(col, dtype=np.float64) + 0.5, self.x_knots[1], self.x_knots[0])
        rows, ys = np.asarray(self.y_knots[1])[::-1], np.asarray(self.y_knots[0])[::-1]
        y = _interp(np.asarray(row, dtype=np.float64) + 0.5, rows, ys)
        return x, y


def _interp(x: np.ndarray, xp, fp) -> np.ndarray:
    """Piecewise-linear through the knots (``xp`` increasing), the end stretches extended."""
    xp, fp = np.asarray(xp, dtype=np.float64), np.asarray(fp, dtype=np.float64)
    out = np.interp(x, xp, fp)
    low, high = x < xp[0], x > xp[-1]
    out = np.where(low, fp[0] + (x - xp[0]) * (fp[1] - fp[0]) / (xp[1] - xp[0]), out)
    return np.where(high, fp[-1] + (x - xp[-1]) * (fp[-1] - fp[-2]) / (xp[-1] - xp[-2]), out)


_FAR = 2.0**62  # [cells]: outside every grid, and within int64


def _cells(coordinate) -> np.ndarray:
    """The whole cells of grid coordinates, those beyond int64's range or not finite at
    -``_FAR`` (a plain cast would wrap them, with NumPy's warning)."""
    floor = np.floor(coordinate)
    far = ~(np.abs(floor) < _FAR)  # NaN too
    return np.where(far, -_FAR, floor).astype(np.int64)

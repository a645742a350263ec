"""Coarse-grid maps (paper IV-A): the metric map downsampled into cells of MPP metres, either at
one sample point per cell, as Habitat's ``get_topdown_view`` makes them for the authors, or by
the occupied fraction of each cell's area (see :class:`cmn_taichi.config.CoarseMapConfig`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

from cmn_taichi.config import CoarseMapConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec

if TYPE_CHECKING:
    from cmn_taichi.maps.deskew import FrameTurn

MIN_CELLS_ACROSS = 3
"""The fewest cells a coarse map may have across navigable space, along each axis (inside its
border): a coarser map is a few cells larger than the house, less than the 3 x 3 crop that
Task CG observes around the robot."""


@dataclass
class OccupancyMap:
    """A binary occupancy grid and where it lies: ``grid[row, col]`` is 1 = occupied, 0 = free.
    A map turned so that its walls run along its axes (:mod:`cmn_taichi.maps.deskew`, or a ROS
    map with a yaw) carries the ``turn`` from its frame to the one it was read in."""

    grid: np.ndarray  # (rows, cols) uint8
    spec: GridSpec
    turn: FrameTurn | None = None

    @property
    def free_fraction(self) -> float:
        return float(np.mean(self.grid == 0))


def occupied_fraction(fine: np.ndarray, fine_spec: GridSpec, coarse_spec: GridSpec) -> np.ndarray:
    """Exact area-weighted share of every coarse cell covered by occupied fine cells.

    The grids may have any cell sizes and offsets (their axes are parallel); area outside the
    fine grid counts as occupied. The overlap of two axis-aligned squares factorises into a row
    overlap times a column overlap, so the whole map is ``R @ fine @ C.T``.
    """
    rows = _overlap_lengths(
        -coarse_spec.origin_y,
        coarse_spec.cell_size,
        coarse_spec.rows,
        -fine_spec.origin_y,
        fine_spec.cell_size,
        fine_spec.rows,
    )
    cols = _overlap_lengths(
        coarse_spec.origin_x,
        coarse_spec.cell_size,
        coarse_spec.cols,
        fine_spec.origin_x,
        fine_spec.cell_size,
        fine_spec.cols,
    )
    free_area = rows @ (1.0 - fine.astype(np.float64)) @ cols.T
    return 1.0 - free_area / coarse_spec.cell_size**2


def _overlap_lengths(
    start_a: float, size_a: float, n_a: int, start_b: float, size_b: float, n_b: int
):
    """(n_a, n_b) lengths of overlap between 1-D cells ``[start + i size, start + (i+1) size]``."""
    a0 = start_a + size_a * np.arange(n_a)[:, None]
    b0 = start_b + size_b * np.arange(n_b)[None, :]
    return np.clip(np.minimum(a0 + size_a, b0 + size_b) - np.maximum(a0, b0), 0.0, None)


def coarse_grid_map(
    metric: OccupancyMap,
    meters_per_cell: float,
    bounds: tuple[float, float, float, float],
    config: CoarseMapConfig = CoarseMapConfig(),
) -> OccupancyMap:
    """The coarse-grid map of ``metric`` at ``meters_per_cell`` (the paper's MPP).

    Args:
        metric: the fine metric occupancy map.
        meters_per_cell: coarse cell side [m].
        bounds: world (x_min, x_max, y_min, y_max) of navigable space [m], which the map covers;
            a ``config.border_cells`` wide occupied border surrounds it.

    Raises:
        CmnError: the cells are not finite and positive, are finer than the metric map's, are so
            coarse that fewer than :data:`MIN_CELLS_ACROSS` of them span navigable space along
            an axis, or leave no cell free.
    """
    if not (np.isfinite(meters_per_cell) and meters_per_cell > 0):
        raise CmnError(f"meters per cell must be a positive number, got {meters_per_cell}")
    if meters_per_cell < metric.spec.cell_size - 1e-9:
        raise CmnError(
            f"a coarse map of {meters_per_cell:g} m cells would be finer than its metric map "
            f"({metric.spec.cell_size:g} m cells)"
        )
    if config.method == "point":
        spec = point_sampled_spec(bounds, meters_per_cell, config)
        grid = _sampled_occupancy(metric, spec)
    else:
        spec = GridSpec.covering(*bounds, cell_size=meters_per_cell, border=config.border_cells)
        fraction = occupied_fraction(metric.grid, metric.spec, spec)
        grid = (fraction > config.occupancy_threshold).astype(np.uint8)
    b = config.border_cells
    if b > 0:
        grid[:b, :] = grid[-b:, :] = grid[:, :b] = grid[:, -b:] = 1
    width, depth = bounds[1] - bounds[0], bounds[3] - bounds[2]
    rows, cols = spec.rows - 2 * b, spec.cols - 2 * b
    if min(rows, cols) < MIN_CELLS_ACROSS:
        n = MIN_CELLS_ACROSS
        raise CmnError(
            f"the coarse map at {meters_per_cell:g} m per cell has {rows} x {cols} cells"
            f"{' and no free cell' if grid.all() else ''} over navigable space of {width:.2f} x "
            f"{depth:.2f} m; a coarse map needs at least {n} x {n} across it (an MPP of "
            f"{min(width, depth) / n:.2f} or less)"
        )
    if grid.all():
        raise CmnError(
            f"the coarse map at {meters_per_cell:g} m per cell has no free cell (navigable space "
            f"is {width:.2f} x {depth:.2f} m)"
        )
    return OccupancyMap(grid, spec)


def point_sampled_spec(
    bounds: tuple[float, float, float, float], meters_per_cell: float, config: CoarseMapConfig
) -> GridSpec:
    """The grid whose cell centres are the sample points: ``meters_per_cell`` apart from the
    anchor (the first cell's centre) to the south-east corner of ``bounds``, which every cell
    together covers (Habitat stops one sample short where the bounds end within a cell of it).

    Raises:
        CmnError: the anchor lies inside the bounds by more than half a cell.
    """
    x_min, x_max, y_min, y_max = bounds
    ax, ay = config.anchor if config.anchor is not None else (x_min, y_max)
    half = meters_per_cell / 2
    if ax > x_min + half + 1e-9 or ay < y_max - half - 1e-9:
        raise CmnError(
            f"the anchor ({ax:g}, {ay:g}) must lie north-west of navigable space, whose "
            f"north-west corner is ({x_min:g}, {y_max:g})"
        )
    cols = int(np.ceil((x_max - ax) / meters_per_cell + 0.5 - 1e-9))
    rows = int(np.ceil((ay - y_min) / meters_per_cell + 0.5 - 1e-9))
    return sample_grid_spec((ax, ay), meters_per_cell, rows, cols, config.border_cells)


def sample_grid_spec(
    anchor: tuple[float, float], meters_per_cell: float, rows: int, cols: int, border: int
) -> GridSpec:
    """The grid of ``rows`` x ``cols`` sample points ``meters_per_cell`` apart, each a cell's
    centre, the first at ``anchor`` (the north-west one), inside ``border`` cells on every
    side."""
    ax, ay = anchor
    return GridSpec(
        origin_x=float(ax - (border + 0.5) * meters_per_cell),
        origin_y=float(ay + (border + 0.5) * meters_per_cell),
        cell_size=float(meters_per_cell),
        rows=rows + 2 * border,
        cols=cols + 2 * border,
    )


def _sampled_occupancy(metric: OccupancyMap, spec: GridSpec) -> np.ndarray:
    """1 where the metric map is occupied (or absent) at the centre of a cell of ``spec``.

    A centre on the edge between fine cells reads the one to its south-east: sample points
    anchored at the navigable bounds fall on fine-cell corners, and a nudge of a millionth of a
    cell keeps floating-point rounding from choosing among them.
    """
    rows, cols = np.indices(spec.shape)
    x, y = spec.cell_to_world(rows, cols)
    fine = metric.spec
    row = np.floor((fine.origin_y - y) / fine.cell_size + 1e-6).astype(np.int64)
    col = np.floor((x - fine.origin_x) / fine.cell_size + 1e-6).astype(np.int64)
    inside = fine.contains(row, col)
    occupied = np.ones(spec.shape, np.uint8)
    occupied[inside] = metric.grid[row[inside], col[inside]]
    return occupied


def robot_cells(spec: GridSpec, xy: np.ndarray, offset: str = "sample") -> np.ndarray:
    """(N, 2) cells (row, col) of (N, 2) world points on a point-sampled map, kept on the grid:
    the cell holding each point, whose sample point (its centre) is the nearest ("sample"); or
    the authors' code's ``floor((x - min) / MPP) + 2`` with the border, the cell whose centre is
    up to a cell south-east of the point ("authors")."""
    row, col = spec.world_to_grid(xy[:, 0], xy[:, 1])
    shift = 0.5 if offset == "authors" else 0.0
    rows = np.clip(np.floor(row + shift).astype(np.int64), 0, spec.rows - 1)
    cols = np.clip(np.floor(col + shift).astype(np.int64), 0, spec.cols - 1)
    return np.column_stack([rows, cols])


class NearestFreeCell:
    """The free cell of a coarse map nearest to a world point's cell (:func:`robot_cells`: that
    one where it is free), as the authors place the robot and the goal on the map."""

    def __init__(self, coarse_map: OccupancyMap, offset: str = "sample"):
        self.spec, self.offset = coarse_map.spec, offset
        self._index = ndimage.distance_transform_edt(
            coarse_map.grid != 0, return_distances=False, return_indices=True
        )

    def __call__(self, xy: np.ndarray) -> np.ndarray:
        """(N, 2) cells (row, col) of the (N, 2) world points ``xy`` [m]."""
        return self.of_cells(robot_cells(self.spec, np.asarray(xy), self.offset))

    def of_cells(self, cells: np.ndarray) -> np.ndarray:
        """(N, 2) the free cells nearest to (N, 2) cells of the map."""
        rows, cols = cells[:, 0], cells[:, 1]
        return np.column_stack([self._index[0][rows, cols], self._index[1][rows, cols]])

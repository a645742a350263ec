"""Coarse maps rescaled to the true size of the house with the privileged MPP (the RMN baseline,
paper V-C): square cells of one forward step, resized bilinearly as the authors did (the
``rmn`` baseline) or each taking the coarse cell under its centre (``rmn-matched``)."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap

RMN_OCCUPIED_AT = 0.8  # the authors' threshold on the bilinearly resized map


def topdown_shape(bounds: tuple[float, float, float, float], cell_size: float) -> tuple[int, int]:
    """(rows, cols) of Habitat's top-down map of ``bounds`` (x_min, x_max, y_min, y_max) at
    ``cell_size``: each extent over the cell size, truncated, as ``get_topdown_view`` sizes it."""
    x_min, x_max, y_min, y_max = bounds
    return max(1, int((y_max - y_min) / cell_size + 1e-9)), max(
        1, int((x_max - x_min) / cell_size + 1e-9)
    )


def rescale_bilinear(
    coarse_map: OccupancyMap,
    cell_size: float,
    shape: tuple[int, int] | None = None,
    occupied_at: float = RMN_OCCUPIED_AT,
) -> OccupancyMap:
    """The authors' RMN map: the coarse map's interior (the map as Habitat made it) resized
    bilinearly to ``shape`` as scikit-image's ``resize`` does, occupied where the value is at
    least ``occupied_at``, inside a one-cell occupied border, its cells taken as ``cell_size``
    metres from the interior's north-west corner, as the authors index them.

    ``shape`` is that of the house's top-down map at ``cell_size`` (the privileged MPP,
    :func:`topdown_shape` of the navigable bounds); by default the interior's own extent over
    ``cell_size``. Where it is not the interior's shape times MPP / ``cell_size`` exactly, the
    content is stretched by up to a cell over the map, as in the authors' maps; where it is (an
    exact 2 x at MPP 0.3), each output centre lies a quarter cell from a wall cell's centre and a
    one-cell wall resizes to 0.75 and is lost.
    """
    spec = coarse_map.spec
    interior = coarse_map.grid[1:-1, 1:-1].astype(np.float64)
    rows_in, cols_in = interior.shape
    if shape is None:  # the interior's own extent
        shape = topdown_shape(
            (0.0, cols_in * spec.cell_size, 0.0, rows_in * spec.cell_size), cell_size
        )
    rows, cols = shape
    # scikit-image maps output centre j to input coordinate (j + 0.5) * in / out - 0.5 and
    # reflects past the edges (its mode "reflect", SciPy's "mirror")
    r = (np.arange(rows) + 0.5) * rows_in / rows - 0.5
    c = (np.arange(cols) + 0.5) * cols_in / cols - 0.5
    values = ndimage.map_coordinates(
        interior, np.meshgrid(r, c, indexing="ij"), order=1, mode="mirror"
    )
    grid = np.pad((values >= occupied_at - 1e-9).astype(np.uint8), 1, constant_values=1)
    origin_x, origin_y = spec.origin_x + spec.cell_size, spec.origin_y - spec.cell_size
    bordered = GridSpec(origin_x - cell_size, origin_y + cell_size, cell_size, rows + 2, cols + 2)
    return OccupancyMap(grid, bordered)


def rescale_nearest(coarse_map: OccupancyMap, cell_size: float) -> OccupancyMap:
    """The whole coarse map (border included) at cells of ``cell_size`` metres, each taking the
    value of the coarse cell holding its centre (``rmn-matched``)."""
    fine, rows, cols = _fine_grid(coarse_map.spec, cell_size)
    index = np.clip(np.floor(rows + 0.5).astype(np.int64), 0, coarse_map.spec.rows - 1)
    jndex = np.clip(np.floor(cols + 0.5).astype(np.int64), 0, coarse_map.spec.cols - 1)
    return OccupancyMap(coarse_map.grid[index, jndex], fine)


def _fine_grid(spec: GridSpec, cell_size: float) -> tuple[GridSpec, np.ndarray, np.ndarray]:
    """Cells of ``cell_size`` from ``spec``'s origin over its extent, and the coordinates of
    their centres in ``spec``'s cells (cell (i, j) of ``spec`` centred at (i, j))."""
    rows = max(1, int(np.ceil(spec.rows * spec.cell_size / cell_size - 1e-9)))
    cols = max(1, int(np.ceil(spec.cols * spec.cell_size / cell_size - 1e-9)))
    fine = GridSpec(spec.origin_x, spec.origin_y, cell_size, rows, cols)
    r, c = np.indices(fine.shape)
    x, y = fine.cell_to_world(r, c)
    return (
        fine,
        (spec.origin_y - y) / spec.cell_size - 0.5,
        (x - spec.origin_x) / spec.cell_size - 0.5,
    )

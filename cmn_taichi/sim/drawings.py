"""Task HD's worlds: a house handed a hand-drawn map (kept beside its coarse maps), laid over the
house (a :class:`~cmn_taichi.grid.WarpedGridSpec`) for what the evaluator must know and the
robot does not: where the goal is on the drawing, and how to draw the episode on it.

A generated house's drawing is synthesised (:func:`cmn_taichi.maps.sketch.hand_drawn_map`) and
placed by the warp it was drawn with; a user's drawing of a house is placed by stretching the
drawing's free space over the house's navigable bounds, one scale per axis.
"""

from __future__ import annotations

import numpy as np

from cmn_taichi.config import HD_MPP
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec, WarpedGridSpec
from cmn_taichi.maps.coarse import OccupancyMap


def drawing_cells(width: float, depth: float) -> int:
    """The cells on a drawing's long side that make its cells HD_MPP on average, for a house
    ``width`` by ``depth`` metres."""
    return max(1, int(round(max(width, depth) / HD_MPP)))


def use_sketch(world, seed: int, style: str = "thin"):
    """``world`` (a generated house or office) handed its hand-drawn map
    (:meth:`World.use_drawing`), drawn in ``style`` (one of
    :data:`cmn_taichi.maps.sketch_styles.STYLES`) from ``seed``, photographed and imported at
    cells of about HD_MPP; the world."""
    from cmn_taichi.maps.sketch import hand_drawn_map
    from cmn_taichi.maps.sketch_styles import named_style
    from cmn_taichi.scene.houses import generate_named

    info = generate_named(world.name).info
    x_min, y_min, x_max, y_max = info["bounds"]
    cells = drawing_cells(x_max - x_min, y_max - y_min)
    drawn = hand_drawn_map(info, seed, cells, named_style(style))
    world.use_drawing(drawn.occupancy)
    return world


def use_drawing(world, grid: np.ndarray) -> OccupancyMap:
    """Hand ``world``'s robot a user's imported drawing (1 = occupied), its free space stretched
    over the house's navigable bounds, one scale per axis (north up); the drawing as placed."""
    free_rows, free_cols = np.nonzero(np.asarray(grid) == 0)
    if free_rows.size == 0:
        raise CmnError("the drawing has no free space to navigate")
    x_min, x_max, y_min, y_max = world.space.navigable_bounds()
    top, bottom = int(free_rows.min()), int(free_rows.max()) + 1
    west, east = int(free_cols.min()), int(free_cols.max()) + 1
    rows, cols = grid.shape
    x_scale, y_scale = (x_max - x_min) / (east - west), (y_max - y_min) / (bottom - top)
    spec = WarpedGridSpec(
        x_min - west * x_scale,
        y_max + top * y_scale,
        float(np.sqrt(x_scale * y_scale)),
        rows,
        cols,
        x_knots=((float(x_min), float(x_max)), (float(west), float(east))),
        y_knots=((float(y_min), float(y_max)), (float(bottom), float(top))),
    )
    placed = OccupancyMap(np.asarray(grid, dtype=np.uint8), spec)
    world.use_drawing(world.map_in_file_frame(placed))
    return world.drawing


def use_photo(world, path, cells: int | None = None) -> tuple[dict, list[str]]:
    """Hand ``world``'s robot the drawing in the photo or scan ``path``, imported (as ``maps
    import`` does) at ``cells`` on its long side (None: cells of about HD_MPP over the house),
    or the grid a ``maps import`` wrote (a .npy, read as it is: after the user's corrections,
    say), and placed by :func:`use_drawing`; the marks the import found (cells by name) and
    its warnings (none for a grid).

    Raises:
        CmnError: the image or grid cannot be read, the image holds no drawing, or a grid is
            given cells.
    """
    from pathlib import Path

    from cmn_taichi.maps.hand_drawn import import_drawing, read_image

    if Path(path).suffix.lower() == ".npy":
        from cmn_taichi.maps.io import load_map

        if cells is not None:
            raise CmnError("--cells sizes a photo's import; a grid keeps its own cells")
        use_drawing(world, load_map(path, meters_per_cell=1.0).grid)  # stretched over the house
        return {}, []
    photo = read_image(path)
    x_min, x_max, y_min, y_max = world.space.navigable_bounds()
    imported = import_drawing(photo, cells or drawing_cells(x_max - x_min, y_max - y_min))
    use_drawing(world, imported.grid)
    return imported.marks, imported.warnings


def resized_for_rmn(world, drawing: OccupancyMap) -> OccupancyMap:
    """The drawing as the authors' RMN is handed it before it resizes it to the house's
    top-down map over the navigable bounds: placed on those bounds and framed by the one-cell
    border a coarse map has."""
    x_min, _, _, y_max = world.space.navigable_bounds()
    rows, cols = drawing.grid.shape
    cell = drawing.spec.cell_size
    spec = GridSpec(x_min - cell, y_max + cell, cell, rows + 2, cols + 2)
    return OccupancyMap(np.pad(drawing.grid, 1, constant_values=1), spec)

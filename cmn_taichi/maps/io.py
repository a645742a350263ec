"""Reading and writing occupancy maps as .npy (1 = occupied, the authors' convention) and .png
(black = occupied, white = free), with a JSON sidecar that records where the grid lies, and in
the ROS ``map_server`` format (.yaml and .pgm, :mod:`cmn_taichi.maps.ros`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from cmn_taichi import files
from cmn_taichi.config import MAX_GRID_CELLS, MIN_CELL_SIZE
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap

if TYPE_CHECKING:
    from cmn_taichi.maps.deskew import FrameTurn

MAP_SUFFIXES = (".npy", ".png", ".yaml")
WRITTEN_SUFFIXES = (".npy", ".png", ".json", ".yaml", ".pgm")


def map_paths(stem: Path) -> list[Path]:
    """The files :func:`save_map` writes for the map ``stem`` (which may hold dots:
    ``coarse_0.3``)."""
    stem = Path(stem)
    return [stem.parent / f"{stem.name}{suffix}" for suffix in WRITTEN_SUFFIXES]


def map_sidecar(path: Path) -> Path:
    """The JSON sidecar that records where the grid of map file ``path`` lies."""
    return Path(path).with_suffix(".json")


def save_map(occupancy: OccupancyMap, stem: Path) -> list[Path]:
    """Write ``stem.npy``, ``stem.png``, ``stem.json`` and the ROS ``stem.yaml`` with
    ``stem.pgm``; returns the paths written."""
    from cmn_taichi.files import atomic_path, dumps, write_atomically
    from cmn_taichi.maps.ros import write_ros_map

    paths = map_paths(stem)
    paths[0].parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(paths[0]) as partial:
        np.save(partial, occupancy.grid.astype(np.uint8))
    with atomic_path(paths[1]) as partial:
        image = np.where(occupancy.grid > 0, 0, 255).astype(np.uint8)
        if not cv2.imwrite(str(partial), image):
            raise OSError(f"cannot write {paths[1]}")
    placement = {"grid": occupancy.spec.to_dict()}
    if occupancy.turn is not None:  # the turn back to the frame the map was read in
        placement["turn"] = occupancy.turn.to_dict()
    write_atomically(paths[2], dumps(placement, indent=2) + "\n")
    return paths[:3] + write_ros_map(occupancy, stem)


def load_map(
    path: str | Path,
    meters_per_cell: float | None = None,
    origin: tuple[float, float] | None = None,
) -> OccupancyMap:
    """Read an occupancy map from .npy, .png or a ROS ``map_server`` .yaml, made by cmn_taichi
    or elsewhere.

    A map written by :func:`save_map` carries its placement in a JSON sidecar. A map made
    elsewhere (e.g. a float .npy of 0/1, or a scanned drawing) has none: ``meters_per_cell`` is
    then required and ``origin`` (world x, y of the top-left corner) defaults to (0, 0). A given
    ``origin`` overrides the sidecar's; a given ``meters_per_cell`` must agree with it (a map is
    never silently rescaled).

    Raises:
        CmnError: unreadable file, unknown format, missing or disagreeing cell size, a sidecar
            that does not fit its grid, an empty map or one with no free cell, cells finer than
            :data:`MIN_CELL_SIZE`, or more of them than :data:`MAX_GRID_CELLS` (or, for a .npy,
            than its file holds), refused from the file's header before it is read.
    """
    path = Path(path)
    files.check_regular_file(path, "map file")
    if meters_per_cell is not None and not (np.isfinite(meters_per_cell) and meters_per_cell > 0):
        raise CmnError(f"meters per cell must be a positive number, got {meters_per_cell}")
    if meters_per_cell is not None and meters_per_cell < MIN_CELL_SIZE:
        raise CmnError(
            f"meters per cell must be at least {MIN_CELL_SIZE:g}, got {meters_per_cell:g}"
        )
    grid, stored, turn = _read(path)
    if meters_per_cell is None and stored is None:
        raise CmnError(f"map {path} has no sidecar .json; give its meters per cell (--mpp)")
    if stored is not None:
        _check_stored(stored, grid.shape, path)
        if meters_per_cell is not None and not np.isclose(meters_per_cell, stored.cell_size):
            raise CmnError(
                f"map {path} has {stored.cell_size:g} m cells (its sidecar says), not "
                f"{meters_per_cell:g}; give --mpp {stored.cell_size:g}, or rescale the map yourself"
            )
    if meters_per_cell is not None:
        cell = meters_per_cell
    else:
        assert stored is not None  # without a sidecar, the cell size was required above
        cell = stored.cell_size
    if origin is None:
        origin = (stored.origin_x, stored.origin_y) if stored is not None else (0.0, 0.0)
    spec = GridSpec(float(origin[0]), float(origin[1]), float(cell), *grid.shape)
    return _checked(OccupancyMap(grid, spec, turn), path)


def _read(path: Path) -> tuple[np.ndarray, GridSpec | None, FrameTurn | None]:
    """The grid of a map file, where it lies and its turn, if the file (a ROS .yaml) or its
    JSON sidecar says."""
    from cmn_taichi.maps.deskew import FrameTurn

    suffix = path.suffix.lower()
    if suffix == ".yaml":
        from cmn_taichi.maps.ros import read_ros_map

        ros = read_ros_map(path)
        return ros.grid, ros.spec, ros.turn
    if suffix == ".npy":
        grid = _grid_from_npy(path)
    elif suffix == ".png":
        grid = _grid_from_image(path)
    else:
        raise CmnError(f"unsupported map format {path.suffix!r}; use .npy, .png or .yaml")
    sidecar = map_sidecar(path)
    if not sidecar.is_file():
        return grid, None, None
    try:
        placement = json.loads(sidecar.read_text())
        turn = FrameTurn.from_dict(placement["turn"]) if "turn" in placement else None
        return grid, GridSpec.from_dict(placement["grid"]), turn
    except (OSError, ValueError, KeyError, TypeError, OverflowError) as exc:  # e.g. rows: inf
        raise CmnError(f"cannot read map sidecar {sidecar}: {exc}") from None


def _check_stored(stored: GridSpec, shape: tuple[int, ...], path: Path) -> None:
    """A sidecar (or ROS yaml) must place a grid of this shape with finite cells of at least
    :data:`MIN_CELL_SIZE`."""
    values = (stored.origin_x, stored.origin_y, stored.cell_size)
    if not all(np.isfinite(v) for v in values) or stored.cell_size <= 0:
        raise CmnError(f"map {path}: its placement is not finite with positive cells: {values}")
    if stored.cell_size < MIN_CELL_SIZE:
        raise CmnError(
            f"map {path}: its cells of {stored.cell_size:g} m are finer than the "
            f"{MIN_CELL_SIZE:g} m a map's may be"
        )
    if (stored.rows, stored.cols) != tuple(shape):
        raise CmnError(
            f"map {path} is {shape[0]} x {shape[1]} cells but its sidecar says "
            f"{stored.rows} x {stored.cols}"
        )


def _checked(occupancy: OccupancyMap, path: Path) -> OccupancyMap:
    if occupancy.grid.size == 0:
        raise CmnError(f"map {path} is empty")
    if not np.any(occupancy.grid == 0):
        raise CmnError(f"map {path} has no free cell")
    return occupancy


def _grid_from_npy(path: Path) -> np.ndarray:
    _check_npy_header(path)
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:  # EOFError: an empty or cut-short file
        raise CmnError(f"cannot read map {path}: {exc}") from None
    if array.ndim != 2 or array.dtype.kind not in "buif":
        raise CmnError(f"map {path} must be a 2-D numeric array, got {array.dtype} {array.shape}")
    array = array.astype(np.float64)
    if not np.all(np.isfinite(array)) or array.min(initial=0) < 0 or array.max(initial=0) > 1:
        raise CmnError(f"map {path} must hold values in [0, 1] (1 = occupied)")
    return (array >= 0.5).astype(np.uint8)


def _check_npy_header(path: Path) -> None:
    """Refuse a .npy whose header claims a 2-D numeric array of more than
    :data:`MAX_GRID_CELLS` cells, or more bytes than the file holds, before it is allocated."""
    try:
        with path.open("rb") as file:
            version = np.lib.format.read_magic(file)
            read_header = {
                (1, 0): np.lib.format.read_array_header_1_0,
                (2, 0): np.lib.format.read_array_header_2_0,
            }.get(version)
            if read_header is None:  # 3.0 only adds field names, of which a grid has none
                raise ValueError(f".npy format version {version[0]}.{version[1]} is not a grid's")
            shape, _, dtype = read_header(file)
            data_at = file.tell()
    except (OSError, ValueError, EOFError) as exc:
        raise CmnError(f"cannot read map {path}: {exc}") from None
    if len(shape) != 2 or dtype.kind not in "buif":
        raise CmnError(f"map {path} must be a 2-D numeric array, got {dtype} {shape}")
    cells = int(shape[0]) * int(shape[1])
    if cells > MAX_GRID_CELLS:
        raise CmnError(
            f"map {path} is {shape[0]:,} x {shape[1]:,} cells, more than the "
            f"{MAX_GRID_CELLS:,} a map may hold"
        )
    held = path.stat().st_size - data_at
    if cells * dtype.itemsize > held:
        raise CmnError(
            f"map {path} claims {shape[0]:,} x {shape[1]:,} cells of {dtype} "
            f"({cells * dtype.itemsize:,} bytes) but holds {held:,} bytes: it is cut short"
        )


def _grid_from_image(path: Path) -> np.ndarray:
    open_image(path).close()  # its size, from its header
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)  # we say it in one line
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise CmnError(f"cannot read map image {path}")
    return (image < 128).astype(np.uint8)  # dark pixels are occupied, as on a drawn map


def open_image(path: Path, what: str = "map image"):
    """``path`` opened with Pillow, its header read and its pixels not yet decoded
    (:func:`cmn_taichi.files.open_image`).

    Raises:
        CmnError: not an image Pillow reads, or one of more than :data:`MAX_GRID_CELLS` pixels
            (``what`` names it).
    """
    return files.open_image(path, what, MAX_GRID_CELLS, "cells a map may hold")

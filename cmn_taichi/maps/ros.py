"""Occupancy maps in the ROS ``map_server`` format: a YAML file (``image``, ``resolution``,
``origin`` [the lower-left pixel's corner x, y and a yaw], ``negate``, ``occupied_thresh``,
``free_thresh``) beside a .pgm or .png image, row 0 at the top. The format of the metric maps
that robotics users already have, from a SLAM run or a floor plan."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap

OCCUPIED_THRESH, FREE_THRESH = 0.65, 0.196  # map_server's usual thresholds
FREE_PIXEL, OCCUPIED_PIXEL = 254, 0  # as map_saver writes them


def read_ros_map(yaml_path: str | Path) -> OccupancyMap:
    """The map of a ``map_server`` YAML file, 1 where a pixel is occupied or unknown.

    A pixel's occupancy is ``(255 - value) / 255`` (``value / 255`` with ``negate: 1``), read
    in trinary mode: occupied above ``occupied_thresh``, free below ``free_thresh``, unknown
    between, and unknown counts as occupied (the robot cannot plan through it).

    Raises:
        CmnError: a missing or unreadable file, a missing key, a rotated map.
    """
    import yaml
    from PIL import Image, UnidentifiedImageError

    yaml_path = Path(yaml_path)
    if not yaml_path.is_file():
        raise CmnError(f"map file not found: {yaml_path}")
    try:
        meta = yaml.safe_load(yaml_path.read_text())
        image_path = yaml_path.parent / str(meta["image"])
        resolution = float(meta["resolution"])
        x0, y0, yaw = (float(v) for v in meta["origin"])
        negate = bool(int(meta.get("negate", 0)))
        occupied_at = float(meta.get("occupied_thresh", OCCUPIED_THRESH))
        free_below = float(meta.get("free_thresh", FREE_THRESH))
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        first = (str(exc).strip().splitlines() or [""])[0]
        raise CmnError(f"cannot read ROS map {yaml_path}: {type(exc).__name__} {first}") from None
    if resolution <= 0 or not np.isfinite(resolution):
        raise CmnError(f"ROS map {yaml_path}: resolution must be positive, got {resolution}")
    if abs(yaw) > 1e-9:
        raise CmnError(f"ROS map {yaml_path} is rotated (yaw {yaw}); only yaw 0 is supported")
    try:
        with Image.open(image_path) as image:
            pixels = np.asarray(image.convert("L"), dtype=np.float64)
    except (OSError, UnidentifiedImageError) as exc:
        raise CmnError(f"cannot read ROS map image {image_path}: {exc}") from None
    occupancy = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    grid = (occupancy >= free_below).astype(np.uint8)  # occupied and unknown
    grid[occupancy > occupied_at] = 1
    rows, cols = grid.shape
    return OccupancyMap(grid, GridSpec(x0, y0 + rows * resolution, resolution, rows, cols))


def write_ros_map(occupancy: OccupancyMap, stem: Path) -> list[Path]:
    """Write ``stem.yaml`` and ``stem.pgm`` (occupied black, free white); returns the paths."""
    from PIL import Image

    from cmn_taichi.files import atomic_path, write_atomically

    stem = Path(stem)
    yaml_path = stem.parent / f"{stem.name}.yaml"
    image_path = stem.parent / f"{stem.name}.pgm"
    spec = occupancy.spec
    pixels = np.where(occupancy.grid > 0, OCCUPIED_PIXEL, FREE_PIXEL).astype(np.uint8)
    with atomic_path(image_path) as partial:
        Image.fromarray(pixels, mode="L").save(partial)
    lower_left_y = spec.origin_y - spec.rows * spec.cell_size
    write_atomically(
        yaml_path,
        f"image: {image_path.name}\n"
        f"resolution: {spec.cell_size!r}\n"
        f"origin: [{spec.origin_x!r}, {lower_left_y!r}, 0.0]\n"
        "negate: 0\n"
        f"occupied_thresh: {OCCUPIED_THRESH}\n"
        f"free_thresh: {FREE_THRESH}\n",
    )
    return [yaml_path, image_path]

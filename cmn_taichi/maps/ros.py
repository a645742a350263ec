"""Occupancy maps in the ROS ``map_server`` format: a YAML file (``image``, ``resolution``,
``origin`` [the lower-left pixel's corner x, y and a yaw], ``mode``, ``negate``,
``occupied_thresh``, ``free_thresh``) beside a .pgm or .png image, row 0 at the top. The format
of the metric maps that robotics users already have, from a SLAM run or a floor plan."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from cmn_taichi.config import MIN_CELL_SIZE
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.maps.io import open_image

OCCUPIED_THRESH, FREE_THRESH = 0.65, 0.196  # map_server's usual thresholds
FREE_PIXEL, OCCUPIED_PIXEL = 254, 0  # as map_saver writes them
MODES = ("trinary", "scale", "raw")  # map_server's, trinary its default


def read_ros_map(yaml_path: str | Path) -> OccupancyMap:
    """The map of a ``map_server`` YAML file, 1 where a pixel is occupied or unknown (the robot
    cannot plan through what it does not know), 0 where it is free. A map whose origin has a
    yaw lies turned about its lower-left corner: it carries that turn (``OccupancyMap.turn``),
    and its grid is placed with the corner at the origin's x, y.

    A pixel's value is the mean of its colour channels, ``255 - value`` with ``negate: 1``.
    Its free cells, by ``mode`` (as map_server's documentation defines them):

    - ``trinary``: occupancy ``p = (255 - value) / 255`` below ``free_thresh`` is free, above
      ``occupied_thresh`` occupied, and unknown between;
    - ``scale``: as trinary, but map_server keeps ``p`` between the thresholds as a percentage,
      and a pixel with any transparency is unknown; on a binary grid only what map_server
      serves as 0 is free;
    - ``raw``: the value is the occupancy itself (0 free, 100 occupied, 255 unknown, the
      thresholds unused); only 0 is free, as AMCL reads it.

    Raises:
        CmnError: a missing or unreadable file, a missing key, a value map_server would not
            take (a mode, a ``negate`` of neither 0 nor 1, thresholds out of [0, 1] or out of
            order), an origin not finite, cells finer than a millimetre or an image of more pixels
            than a map may hold (``MIN_CELL_SIZE`` and ``MAX_GRID_CELLS`` of
            :mod:`cmn_taichi.config`).
    """
    from cmn_taichi.files import check_regular_file, read_yaml

    yaml_path = Path(yaml_path)
    check_regular_file(yaml_path, "map file")
    meta = read_yaml(yaml_path, "ROS map")
    if not isinstance(meta, dict):
        raise CmnError(f"cannot read ROS map {yaml_path}: a mapping of keys was expected")
    try:
        image_path = yaml_path.parent / str(meta["image"])
        resolution = _number(meta["resolution"], "resolution")
        x0, y0, yaw = (_number(v, "origin") for v in meta["origin"])
        mode = meta.get("mode", "trinary")
        negate = meta.get("negate", 0)
        occupied_at = _number(meta.get("occupied_thresh", OCCUPIED_THRESH), "occupied_thresh")
        free_below = _number(meta.get("free_thresh", FREE_THRESH), "free_thresh")
    except (KeyError, TypeError, ValueError) as exc:
        first = (str(exc).strip().splitlines() or [""])[0]
        raise CmnError(f"cannot read ROS map {yaml_path}: {type(exc).__name__} {first}") from None
    if mode not in MODES:
        raise CmnError(f"ROS map {yaml_path}: unknown mode {mode!r}; use {', '.join(MODES)}")
    if negate not in (0, 1):  # True and False are 1 and 0
        raise CmnError(f"ROS map {yaml_path}: negate must be 0 or 1, got {negate!r}")
    _check_thresholds(yaml_path, occupied_at, free_below)
    if not (np.isfinite(resolution) and resolution > 0):
        raise CmnError(f"ROS map {yaml_path}: resolution must be positive, got {resolution}")
    if resolution < MIN_CELL_SIZE:
        raise CmnError(
            f"ROS map {yaml_path}: resolution must be at least {MIN_CELL_SIZE:g} m, got "
            f"{resolution:g}"
        )
    if not all(np.isfinite(v) for v in (x0, y0, yaw)):
        raise CmnError(f"ROS map {yaml_path}: its origin must be finite, got {meta['origin']}")
    value, transparent = _pixel_values(image_path)
    if negate:
        value = 255.0 - value
    if mode == "raw":
        free = np.floor(value) == 0  # map_server serves the value truncated to a byte
    else:
        free = (255.0 - value) / 255.0 < free_below
        if mode == "scale":
            free &= ~transparent
    grid = (~free).astype(np.uint8)
    rows, cols = grid.shape
    turn = None
    if yaw != 0:  # the grid lies turned by yaw about its lower-left corner, at (x0, y0)
        from cmn_taichi.maps.deskew import FrameTurn

        x, y = FrameTurn(math.degrees(yaw)).to_original(x0, y0)
        turn = FrameTurn(math.degrees(yaw), (x0 - x, y0 - y))
    return OccupancyMap(grid, GridSpec(x0, y0 + rows * resolution, resolution, rows, cols), turn)


def _number(value, key: str) -> float:
    """A number of the yaml, as map_server's yaml-cpp reads it: ``1e-09``, which PyYAML's
    YAML 1.1 reads as text, is the number, while ``true`` is YAML's boolean, not 1."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ValueError(f"{key} must be a number, got {value!r}")
    try:
        return float(value)
    except ValueError:
        raise ValueError(f"{key} must be a number, got {value!r}") from None


def _check_thresholds(yaml_path: Path, occupied_at: float, free_below: float) -> None:
    """``free_thresh`` below ``occupied_thresh``, both probabilities."""
    for name, value in (("occupied_thresh", occupied_at), ("free_thresh", free_below)):
        if not 0.0 <= value <= 1.0:  # NaN too
            raise CmnError(f"ROS map {yaml_path}: {name} must lie in [0, 1], got {value:g}")
    if free_below >= occupied_at:
        raise CmnError(
            f"ROS map {yaml_path}: free_thresh ({free_below:g}) must be below occupied_thresh "
            f"({occupied_at:g})"
        )


def _pixel_values(image_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The (rows, cols) mean of each pixel's colour channels, and where a pixel is transparent
    at all.

    Raises:
        CmnError: an unreadable image, or one of more pixels than a map may hold.
    """
    with open_image(image_path, "ROS map image") as image:
        width, height = image.size
        alpha = "A" in image.getbands() or "transparency" in image.info
        grey = len(image.getbands()) == 1 and image.mode != "P" and not alpha
        try:
            channels = np.asarray(image.convert("L" if grey else "RGBA" if alpha else "RGB"))
        except (OSError, ValueError) as exc:  # a file cut short is found as it is decoded
            raise CmnError(f"cannot read ROS map image {image_path}: {exc}") from None
    channels = channels.reshape(height, width, -1)
    value = (channels[..., :-1] if alpha else channels).mean(axis=2, dtype=np.float32)
    transparent = channels[..., -1] < 255 if alpha else np.zeros(value.shape, bool)
    return value, transparent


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
    x, y, yaw = spec.origin_x, spec.origin_y - spec.rows * spec.cell_size, 0.0
    if occupancy.turn is not None:  # map_server's origin: the lower-left corner's pose
        x, y = (float(v) for v in occupancy.turn.to_original(x, y))
        yaw = math.radians(occupancy.turn.angle_deg)
    write_atomically(
        yaml_path,
        f"image: {image_path.name}\n"
        f"resolution: {spec.cell_size!r}\n"
        f"origin: [{x!r}, {y!r}, {yaw!r}]\n"
        "negate: 0\n"
        f"occupied_thresh: {OCCUPIED_THRESH}\n"
        f"free_thresh: {FREE_THRESH}\n",
    )
    return [yaml_path, image_path]

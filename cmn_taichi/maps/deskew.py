"""Maps whose walls do not run along their axes, as SLAM maps are often made: the walls'
direction estimated, the map turned so that they do, and the turn kept so that poses map back.

A robot of this project has four headings along its map's axes, so on a map whose corridors run
20 degrees off them it slides along every wall. :func:`wall_direction` finds the direction of
the walls (modulo 90 degrees: a building's walls meet at right angles), and :func:`deskew` turns
the map by minus that angle. The turn is a :class:`FrameTurn` that a map carries
(``OccupancyMap.turn``): it takes a point of the turned map's frame to the frame of the map as
it was read, so that starts, goals and records stay in the user's frame. A ROS map written from
a turned map holds the turn as its origin's yaw, as ``map_server`` defines it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap

_COARSE_STEP = 0.5  # [deg] the first search over [-45, 45)
_REFINEMENTS = ((0.05, 0.5), (0.01, 0.05))  # (step, half-width) [deg] of the finer searches


@dataclass(frozen=True)
class FrameTurn:
    """A rotation by ``angle_deg`` (counter-clockwise) and a shift: a point w of a turned map's
    frame lies at ``R(angle) w + shift`` in the frame it was turned from [m]."""

    angle_deg: float
    shift: tuple[float, float] = (0.0, 0.0)

    def _rotation(self) -> np.ndarray:
        a = math.radians(self.angle_deg)
        return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])

    def to_original(self, x, y):
        """Point(s) of the turned frame in the original one."""
        r = self._rotation()
        return (
            r[0, 0] * x + r[0, 1] * y + self.shift[0],
            r[1, 0] * x + r[1, 1] * y + self.shift[1],
        )

    def from_original(self, x, y):
        """Point(s) of the original frame in the turned one."""
        r = self._rotation()
        dx, dy = x - self.shift[0], y - self.shift[1]
        return r[0, 0] * dx + r[1, 0] * dy, r[0, 1] * dx + r[1, 1] * dy

    def then(self, outer: FrameTurn) -> FrameTurn:
        """This turn followed by ``outer`` (which takes this one's original frame to its own)."""
        x, y = outer.to_original(*self.shift)
        return FrameTurn(self.angle_deg + outer.angle_deg, (float(x), float(y)))

    def to_dict(self) -> dict:
        return {"angle_deg": self.angle_deg, "shift": list(self.shift)}

    @classmethod
    def from_dict(cls, data: dict) -> FrameTurn:
        """The turn :meth:`to_dict` wrote.

        Raises:
            ValueError, KeyError, TypeError: not such a turn, or not finite.
        """
        angle = float(data["angle_deg"])
        x, y = (float(v) for v in data["shift"])
        if not all(np.isfinite(v) for v in (angle, x, y)):
            raise ValueError(f"a turn must be finite, got {data!r}")
        return cls(angle, (x, y))


def _wall_points(grid: np.ndarray) -> np.ndarray:
    """Centres (x right, y up) [cells] of the occupied cells beside a free one: the walls'
    faces."""
    occupied = grid > 0
    free = ~occupied
    beside = np.zeros_like(occupied)
    beside[1:] |= free[:-1]
    beside[:-1] |= free[1:]
    beside[:, 1:] |= free[:, :-1]
    beside[:, :-1] |= free[:, 1:]
    rows, cols = np.nonzero(occupied & beside)
    points = np.column_stack([cols + 0.5, -(rows + 0.5)]).astype(np.float64)
    return points - points.mean(axis=0) if len(points) else points


def _sharpness(points: np.ndarray, angle_deg: float) -> float:
    """How much the wall points pile up on lines along and across ``angle_deg``: the sum of
    squares of their counts per cell-wide band in both directions (a wall along the direction
    puts all its points in one band)."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    total = 0.0
    for along in (points @ (c, s), points @ (-s, c)):
        counts = np.bincount(np.floor(along - along.min()).astype(np.int64))
        total += float(np.dot(counts, counts))
    return total


def wall_direction(grid: np.ndarray) -> float:
    """The direction of the walls of an occupancy grid (1 = occupied), in degrees
    counter-clockwise from the grid's x axis, in [-45, 45): the angle at which the faces of its
    walls, projected across it and along it, fall into the fewest cell-wide bands. A search at
    0.5 degrees, refined to 0.01; 0 for a grid with no wall.

    On the generated houses' maps turned by known angles it comes within 0.4 degrees of the
    turn (tests/maps/test_deskew.py)."""
    points = _wall_points(grid)
    if len(points) < 2:
        return 0.0
    best = max(np.arange(-45.0, 45.0, _COARSE_STEP), key=lambda d: _sharpness(points, d))
    for step, half in _REFINEMENTS:
        candidates = np.arange(best - half, best + half + step / 2, step)
        best = max(candidates, key=lambda d: _sharpness(points, d))
    return float((best + 45.0) % 90.0 - 45.0)


def deskew(occupancy: OccupancyMap, angle_deg: float | None = None) -> OccupancyMap:
    """``occupancy`` turned by minus its walls' direction (or minus ``angle_deg``) about its
    centre, so that its walls run along the axes; its cells keep their size, what the turn
    brings in from beyond the map is occupied (unknown), and the result carries the turn
    (composed with any the map had) back to the map's frame."""
    angle = wall_direction(occupancy.grid) if angle_deg is None else float(angle_deg)
    spec = occupancy.spec
    s = spec.cell_size
    centre = np.array([spec.origin_x + spec.cols * s / 2, spec.origin_y - spec.rows * s / 2])
    rotation = FrameTurn(angle)._rotation()
    shift = centre - rotation @ centre  # w -> R w + shift turns the map back about its centre
    turn = FrameTurn(angle, (float(shift[0]), float(shift[1])))
    corners = np.array(
        [
            [spec.origin_x, spec.origin_y],
            [spec.origin_x + spec.cols * s, spec.origin_y],
            [spec.origin_x, spec.origin_y - spec.rows * s],
            [spec.origin_x + spec.cols * s, spec.origin_y - spec.rows * s],
        ]
    )
    turned = np.column_stack(turn.from_original(corners[:, 0], corners[:, 1]))
    x0, y1 = turned[:, 0].min(), turned[:, 1].max()
    cols = math.ceil(round((turned[:, 0].max() - x0) / s, 6))
    rows = math.ceil(round((y1 - turned[:, 1].min()) / s, 6))
    new = GridSpec(float(x0), float(y1), s, rows, cols)

    def source(col: float, row: float) -> tuple[float, float]:
        """The (col, row) of the read map under the turned map's cell (col, row)."""
        x, y = turn.to_original(x0 + (col + 0.5) * s, y1 - (row + 0.5) * s)
        return (x - spec.origin_x) / s - 0.5, (spec.origin_y - y) / s - 0.5

    origin, along_col, along_row = source(0, 0), source(1, 0), source(0, 1)
    matrix = np.array(
        [
            [along_col[0] - origin[0], along_row[0] - origin[0], origin[0]],
            [along_col[1] - origin[1], along_row[1] - origin[1], origin[1]],
        ]
    )
    grid = cv2.warpAffine(
        occupancy.grid.astype(np.uint8),
        matrix,
        (cols, rows),
        flags=cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP,
        borderMode=cv2.BORDER_CONSTANT,
        borderValue=1,
    )
    composed = turn if occupancy.turn is None else turn.then(occupancy.turn)
    return OccupancyMap((grid > 0).astype(np.uint8), new, composed)

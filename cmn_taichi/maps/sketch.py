"""Drawings of houses as a person makes them, and photos of them as a phone takes them: the
hand-drawn maps of Task HD, made where no person draws.

:func:`sketch_house` draws a generated house from its layout (the rooms, doors and furniture of
its sidecar) with the errors people make: each stretch between room walls drawn with its own
scale along each axis (tens of percent off), walls wobbly and of varying thickness, doors moved
along their wall, small furniture left out, large furniture as rough filled boxes.
:func:`sheet_image` puts the ink on paper, :func:`photograph` takes a photo of the sheet lying on
a table: perspective, paper colour, uneven light, a shadow, noise. The photo then goes through
the importer (:mod:`cmn_taichi.maps.hand_drawn`), as a user's would.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from cmn_taichi.grid import WarpedGridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.maps.hand_drawn import PHONE_FOCAL, ImportedDrawing, import_drawing


@dataclass(frozen=True)
class SketchStyle:
    """How a person's drawing departs from the house (each drawn per house from its seed).

    Attributes:
        scale_error: standard deviation of the scale of each stretch between walls, per axis
            (0.15: a room drawn 15 % too long or short is common).
        wobble: amplitude of a wall's wobble, as a fraction of the sheet's long side.
        stroke: range of the pen's stroke width, as a fraction of the sheet's long side.
        door_shift: standard deviation of a door's move along its wall [m].
        min_furniture_area: furniture of a smaller footprint [m^2] is left out.
        forget: probability that a large piece of furniture is left out anyway.
        box_jitter: standard deviation of a drawn box's corners [m].
        sheet_px: the sheet's long side [px].
    """

    scale_error: float = 0.15
    wobble: float = 0.002
    stroke: tuple[float, float] = (0.004, 0.008)
    door_shift: float = 0.15
    min_furniture_area: float = 0.6
    forget: float = 0.15
    box_jitter: float = 0.08
    sheet_px: int = 1200


NOT_DRAWN = ("rug", "wall_cabinet")  # not in the way, or above the robot


@dataclass
class HouseSketch:
    """A drawing of a house.

    Attributes:
        ink: (H, W) bool, the strokes and filled boxes.
        x_knots, y_knots: world coordinates [m] and their places on the sheet [px] (x to the
            right, y down): the drawing's piecewise-linear warp along each axis.
    """

    ink: np.ndarray
    x_knots: tuple[np.ndarray, np.ndarray]
    y_knots: tuple[np.ndarray, np.ndarray]

    def to_sheet(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """World point(s) [m] -> where they are drawn on the sheet (x, y) [px]."""
        return np.interp(x, *self.x_knots), np.interp(y, *self.y_knots)


def sketch_house(
    record: dict, rng: np.random.Generator, style: SketchStyle = SketchStyle()
) -> HouseSketch:
    """A person's drawing of the generated house whose sidecar is ``record``."""
    rooms = [np.array(room["bounds"], dtype=float) for room in record["rooms"]]
    inner = float(record["wall_thickness"]["inner"])
    x_knots = _warp([r[[0, 2]] for r in rooms], record["bounds"][0::2], rng, style, inner)
    y_knots = _warp([r[[1, 3]] for r in rooms], record["bounds"][1::2], rng, style, inner)
    extent = max(x_knots[1][-1], y_knots[1][-1])
    margin = 0.08 * style.sheet_px
    scale = (style.sheet_px - 2 * margin) / extent
    x_px = (x_knots[0], margin + x_knots[1] * scale)
    # y grows up in the world and down on the sheet
    height = int(round(y_knots[1][-1] * scale + 2 * margin))
    y_px = (y_knots[0], height - margin - y_knots[1] * scale)
    sketch = HouseSketch(np.zeros((height, style.sheet_px), bool), x_px, y_px)
    canvas = np.zeros(sketch.ink.shape, np.uint8)
    long_side = style.sheet_px
    for room in rooms:  # each room's outline, on the middle of its walls
        x0, y0, x1, y1 = room + np.array([-1, -1, 1, 1]) * inner / 2
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        for a, b in zip(corners[:-1], corners[1:], strict=True):
            width = rng.uniform(*style.stroke) * long_side
            _stroke(canvas, sketch, a, b, width, style.wobble * long_side, rng)
    for door in record["doors"]:  # a gap, moved along its wall, of about the door's width
        _cut_door(canvas, sketch, door, [rooms[i] for i in door["rooms"]], inner, rng, style)
    for piece in record["furniture"]:
        x0, y0, x1, y1 = piece["bounds"]
        if piece["kind"] in NOT_DRAWN or (x1 - x0) * (y1 - y0) < style.min_furniture_area:
            continue
        if rng.random() < style.forget:
            continue
        box = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
        box = box + rng.normal(0, style.box_jitter, box.shape)
        px = np.column_stack(sketch.to_sheet(box[:, 0], box[:, 1]))
        cv2.fillPoly(canvas, [np.round(px).astype(np.int32)], 1)
    sketch.ink[:] = canvas > 0
    return sketch


def _warp(spans, bounds, rng, style: SketchStyle, wall: float):
    """Knots of one axis' warp: the world coordinates of every room wall, and where the drawing
    puts them (each stretch between two walls scaled by its own error; 0 at the house's
    start)."""
    walls = np.unique(np.round(np.concatenate(spans), 3))
    knots = np.concatenate([[bounds[0] - wall], walls, [bounds[1] + wall]])
    knots = np.unique(knots)
    stretch = np.diff(knots) * np.clip(
        1 + rng.normal(0, style.scale_error, len(knots) - 1), 0.5, 1.6
    )
    return knots, np.concatenate([[0.0], np.cumsum(stretch)])


def _stroke(canvas, sketch: HouseSketch, a, b, width: float, wobble: float, rng) -> None:
    """A pen line from world point a to b, wobbling smoothly across its direction."""
    ax, ay = sketch.to_sheet(*a)
    bx, by = sketch.to_sheet(*b)
    length = float(np.hypot(bx - ax, by - ay))
    if length < 1:
        return
    n = max(int(length / 15), 2)
    t = np.linspace(0, 1, n + 1)
    normal = np.array([-(by - ay), bx - ax]) / length
    drift = np.convolve(rng.normal(0, wobble, n + 5), np.ones(5) / np.sqrt(5), "valid")[: n + 1]
    drift[[0, -1]] = 0  # corners meet
    xs = ax + t * (bx - ax) + drift * normal[0]
    ys = ay + t * (by - ay) + drift * normal[1]
    points = np.round(np.column_stack([xs, ys])).astype(np.int32)
    cv2.polylines(canvas, [points], False, 1, thickness=max(int(round(width)), 1))


def _cut_door(canvas, sketch: HouseSketch, door: dict, rooms, wall: float, rng, style) -> None:
    """Erase the wall across a door: a gap about the door's width, moved along its wall but
    kept within the wall the two ``rooms`` share (a person does not draw a door into another
    wall)."""
    centre = np.array(door["center"], float)
    normal = np.array(door["normal"], float)
    axis = 0 if abs(normal[1]) > 0.5 else 1  # the wall runs along x when its normal is along y
    low = max(r[axis] for r in rooms) + wall
    high = min(r[axis + 2] for r in rooms) - wall
    half = min(door["width"] * rng.uniform(0.85, 1.15) / 2, max((high - low) / 2, 0.05))
    shifted = centre[axis] + rng.normal(0, style.door_shift)
    centre[axis] = (
        np.clip(shifted, low + half, high - half) if high - low > 2 * half else centre[axis]
    )
    along = np.zeros(2)
    along[axis] = 1.0
    across = normal * (wall / 2 + 0.25)  # past the wobble and the stroke's width
    corners = np.array(
        [
            centre - along * half - across,
            centre + along * half - across,
            centre + along * half + across,
            centre - along * half + across,
        ]
    )
    px = np.column_stack(sketch.to_sheet(corners[:, 0], corners[:, 1]))
    cv2.fillPoly(canvas, [np.round(px).astype(np.int32)], 0)


def sheet_image(
    ink: np.ndarray,
    rng: np.random.Generator,
    marks: dict[str, tuple[float, float]] | None = None,
) -> np.ndarray:
    """The drawing on paper: (H, W, 3) uint8 RGB, the ink in a dark pen colour on off-white
    paper, with anti-aliased edges; ``marks`` (x, y) [px] drawn as a red (goal) or green
    (start) dot."""
    paper = np.array([rng.uniform(225, 250), rng.uniform(220, 245), rng.uniform(200, 235)])
    pen = rng.choice([[25, 25, 30], [20, 30, 90], [40, 40, 40]]).astype(float)
    soft = cv2.GaussianBlur(ink.astype(np.float32), (0, 0), 0.8)[..., None]
    sheet = paper * (1 - soft) + pen * soft
    radius = max(int(0.012 * max(ink.shape)), 4)
    colours = {"goal": (200, 30, 30), "start": (30, 150, 40)}
    for name, (x, y) in (marks or {}).items():
        cv2.circle(sheet, (int(round(x)), int(round(y))), radius, colours[name], -1, cv2.LINE_AA)
    return np.clip(sheet, 0, 255).astype(np.uint8)


def photograph(sheet: np.ndarray, rng: np.random.Generator, tilt: float = 20.0) -> np.ndarray:
    """A phone photo of ``sheet`` lying on a wooden table: a pinhole camera (a phone's main
    camera, :data:`~cmn_taichi.maps.hand_drawn.PHONE_FOCAL` photo long sides of focal length,
    square pixels, centred) looking down at it from up to ``tilt`` degrees off vertical, turned
    a little; a light falling off across the sheet, a soft shadow, sensor noise and a little
    blur. (H, W, 3) uint8 RGB."""
    h, w = sheet.shape[:2]
    out_w, out_h = int(w * 1.3), int(h * 1.3)
    focal = PHONE_FOCAL * max(out_w, out_h)
    pitch, yaw = np.radians(rng.uniform(-tilt, tilt, 2))
    roll = np.radians(rng.uniform(-8, 8))
    rotation = _rotation(pitch, yaw, roll)
    # the sheet in its plane, centred, in units of its long side; the camera 1.4 long sides off
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    plane = np.column_stack([(corners - [w / 2, h / 2]) / max(w, h), np.zeros(4)])
    camera = plane @ rotation.T + [0.0, 0.0, 1.4]
    projected = focal * camera[:, :2] / camera[:, 2:] + [out_w / 2, out_h / 2]
    warp = cv2.getPerspectiveTransform(corners.astype(np.float32), projected.astype(np.float32))
    grain = cv2.resize(rng.normal(0, 1, (out_h // 8 + 1, 4)), (out_w, out_h))
    table = np.array([120, 80, 50]) + 18 * grain[..., None] + rng.normal(0, 4, (out_h, out_w, 1))
    flat = cv2.warpPerspective(sheet.astype(np.float32), warp, (out_w, out_h))
    covered = cv2.warpPerspective(np.ones((h, w), np.float32), warp, (out_w, out_h))[..., None]
    photo = table * (1 - covered) + flat * covered
    yy, xx = np.mgrid[0:out_h, 0:out_w] / max(out_h, out_w)
    angle = rng.uniform(0, 2 * np.pi)
    light = 1.0 - 0.35 * (np.cos(angle) * xx + np.sin(angle) * yy)  # falls off across
    sx, sy = rng.uniform(0.2, 0.8, 2)
    shadow = 1.0 - 0.3 * np.exp(-(((xx - sx) ** 2 + (yy - sy) ** 2) / 0.02))
    photo = photo * (light * shadow)[..., None] + rng.normal(0, 4, photo.shape)
    return cv2.GaussianBlur(np.clip(photo, 0, 255).astype(np.uint8), (3, 3), 0.7)


def _rotation(pitch: float, yaw: float, roll: float) -> np.ndarray:
    cx, sx = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    cz, sz = np.cos(roll), np.sin(roll)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass
class HandDrawnMap:
    """A house's drawing as Task HD hands it to the robot.

    Attributes:
        sketch: the drawing and its warp of the house.
        sheet: the drawing on paper, as a clean scan would show it (RGB).
        photo: the photo of the sheet (RGB).
        imported: the photo through the importer: the grid the robot is given.
        occupancy: that grid laid over the house as the drawing shows it
            (:class:`~cmn_taichi.grid.WarpedGridSpec`): what the evaluator knows, and the
            robot does not, to mark the goal and to draw episodes joined on the drawing.
    """

    sketch: HouseSketch
    sheet: np.ndarray
    photo: np.ndarray
    imported: ImportedDrawing
    occupancy: OccupancyMap


def hand_drawn_map(
    record: dict, seed: int = 0, cells: int = 40, style: SketchStyle = SketchStyle()
) -> HandDrawnMap:
    """The drawing of the generated house whose sidecar is ``record``, photographed and
    imported with ``cells`` on its long side; the same ``seed`` gives the same drawing and
    photo, and each house its own."""
    import zlib

    rng = np.random.default_rng([seed, zlib.crc32(record["name"].encode())])
    sketch = sketch_house(record, rng, style)
    sheet = sheet_image(sketch.ink, rng)
    photo = photograph(sheet, rng)
    imported = import_drawing(photo, cells)
    return HandDrawnMap(sketch, sheet, photo, imported, _laid_over(sketch, sheet, imported, cells))


def _laid_over(
    sketch: HouseSketch, sheet: np.ndarray, imported: ImportedDrawing, cells: int
) -> OccupancyMap:
    """The imported grid placed over the house: the sketch's warp to the sheet, then the sheet
    to the grid's cells as the drawing spans them on the clean sheet (the grid runs edge to edge
    of the ink)."""
    x0, y0, x1, y1 = import_drawing(sheet, cells).crop
    rows, cols = imported.grid.shape
    x_world, x_px = sketch.x_knots
    y_world, y_px = sketch.y_knots
    x_cells = tuple(float(v) for v in (x_px - x0) * cols / (x1 - x0))
    y_cells = tuple(float(v) for v in (y_px - y0) * rows / (y1 - y0))
    west, north = (
        float(np.interp(0.0, x_cells, x_world)),
        float(np.interp(0.0, y_cells[::-1], y_world[::-1])),
    )
    east = float(np.interp(cols, x_cells, x_world))
    spec = WarpedGridSpec(
        west,
        north,
        (east - west) / cols,
        rows,
        cols,
        x_knots=(tuple(float(v) for v in x_world), x_cells),
        y_knots=(tuple(float(v) for v in y_world), y_cells),
    )
    return OccupancyMap(imported.grid, spec)

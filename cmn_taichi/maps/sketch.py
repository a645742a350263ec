"""Drawings of houses as a person makes them, and the map a photo of one gives the robot: the
hand-drawn maps of Task HD, made where no person draws.

Three styles (:mod:`cmn_taichi.maps.sketch_styles`):

* **thin** (:class:`~cmn_taichi.maps.sketch_styles.SketchStyle`): :func:`sketch_house` draws a
  generated house from its layout (the rooms, doors and furniture of its sidecar) with the
  errors people make: each stretch between room walls drawn with its own scale along each axis
  (tens of percent off), walls wobbly and of varying thickness, doors moved along their wall,
  small furniture left out, large furniture as rough filled boxes.
* **filled** (:class:`~cmn_taichi.maps.sketch_styles.FilledStyle`), as people draw with a marker
  on a notebook page: :func:`sketch_house_filled` draws the walls as thick filled bands,
  furniture as hatched shapes (an outline and parallel strokes with paper between them) and
  doorways to the outside as gaps in the outer wall.
* **pad** (:class:`~cmn_taichi.maps.sketch_styles.PadStyle`), as a person draws a floor plan for
  a robot with one broad marker on a squared pad sheet: :func:`~cmn_taichi.maps.sketch_pad.
  sketch_house_pad` (thick outer bands coloured in with streaky strokes, desks with chairs,
  pillars).

Every sketch keeps what it covers with its shapes filled, so that :func:`known_grid` gives the
grid an importer should read from it, without any image.

:func:`photographed_drawing` puts a drawing on its paper (:mod:`cmn_taichi.maps.paper`: the thin
style's on plain paper, the filled style's on a lined notebook page, the pad style's on a
squared pad sheet) and photographs the sheet on a table (:mod:`cmn_taichi.maps.photo`).
:func:`imported_map` puts the photo through the importer (:mod:`cmn_taichi.maps.hand_drawn`), as
a user's would, and lays the grid it gives over the house as the drawing shows it.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import cv2
import numpy as np

from cmn_taichi.errors import CmnError
from cmn_taichi.grid import WarpedGridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.maps.hand_drawn import ImportedDrawing, import_drawing
from cmn_taichi.maps.paper import (
    marker_sheet,
    notebook_sheet,
    pad_sheet,
    punched_holes,
    sheet_image,
)
from cmn_taichi.maps.photo import photograph
from cmn_taichi.maps.sketch_styles import FilledStyle, PadStyle, SketchStyle

NOT_DRAWN = ("rug", "wall_cabinet")  # not in the way, or above the robot


@dataclass
class HouseSketch:
    """A drawing of a house.

    Attributes:
        ink: (H, W) bool, the strokes and filled boxes.
        x_knots, y_knots: world coordinates [m] and their places on the sheet [px] (x to the
            right, y down): the drawing's piecewise-linear warp along each axis.
        solid: (H, W) bool, what the drawing's shapes cover, hatched or streaked shapes filled
            (None: the ink itself).
        doorways: (H, W) bool, the gaps cut in its outer wall (None: none).
        stroke: the width of its thinnest walls [px]: a pen's line, a marker's inner band.
    """

    ink: np.ndarray
    x_knots: tuple[np.ndarray, np.ndarray]
    y_knots: tuple[np.ndarray, np.ndarray]
    solid: np.ndarray | None = None
    doorways: np.ndarray | None = None
    stroke: float = 1.0

    def to_sheet(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """World point(s) [m] -> where they are drawn on the sheet (x, y) [px]."""
        return np.interp(x, *self.x_knots), np.interp(y, *self.y_knots)


@dataclass
class FilledSketch(HouseSketch):
    """A drawing of a house in the filled style: its ink is the whole page (the sheet), and it
    keeps what it drew, for tests and figures.

    Attributes:
        px_per_mm: the sheet's pixels per mm of paper.
        band: the drawing's wall band width [px] (each wall's within ``band_vary`` of it).
        doors: the doors as drawn (moved along their wall): ``center`` [m], ``axis`` (0: the
            wall runs along x), ``width`` [m].
        openings: the doorways cut in the outer wall: ``center`` [m] (on the wall's middle),
            ``normal`` (out of the house), ``axis``, ``width`` [m], ``room`` (its index).
        boxes: the furniture drawn, each a (4, 2) polygon on the sheet [px].
    """

    px_per_mm: float = 1.0
    band: float = 1.0
    doors: list[dict] = field(default_factory=list)
    openings: list[dict] = field(default_factory=list)
    boxes: list[np.ndarray] = field(default_factory=list)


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
    widths = []
    for room in rooms:  # each room's outline, on the middle of its walls
        x0, y0, x1, y1 = room + np.array([-1, -1, 1, 1]) * inner / 2
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        for a, b in zip(corners[:-1], corners[1:], strict=True):
            widths.append(rng.uniform(*style.stroke) * long_side)
            _stroke(canvas, sketch, a, b, widths[-1], style.wobble * long_side, rng)
    sketch.stroke = float(np.median(widths))
    for door in record["doors"]:  # a gap, moved along its wall, of about the door's width
        _cut_door(canvas, sketch, door, [rooms[i] for i in door["rooms"]], inner, rng, style)
    for _, box in _furniture_drawn(record, rng, style):
        px = np.column_stack(sketch.to_sheet(box[:, 0], box[:, 1]))
        cv2.fillPoly(canvas, [np.round(px).astype(np.int32)], 1)
    sketch.ink[:] = canvas > 0
    return sketch


def _warp(spans, bounds, rng, style: SketchStyle | FilledStyle, wall: float):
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
    centre, axis, half = _door_as_drawn(door, rooms, wall, rng, style)
    normal = np.array(door["normal"], float)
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


def _door_as_drawn(
    door: dict, rooms, wall: float, rng, style: SketchStyle | FilledStyle
) -> tuple[np.ndarray, int, float]:
    """Where a person draws a door: its centre [m] moved along its wall but kept within the
    wall the two ``rooms`` share, the axis its wall runs along (0: x), and its half width [m]
    (about the door's)."""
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
    return centre, axis, float(half)


def sketch_house_filled(
    record: dict, rng: np.random.Generator, style: FilledStyle = FilledStyle()
) -> FilledSketch:
    """A person's drawing of the generated house whose sidecar is ``record``, made with a
    marker on a notebook page: the walls thick filled bands, the doors between rooms and a few
    doorways to the outside gaps in them, large furniture hatched. The stretches between walls
    are warped as :func:`sketch_house`'s; the ink is the whole page, the drawing within the
    page's writing area (right of the margin line, below the header)."""
    rooms = [np.array(room["bounds"], dtype=float) for room in record["rooms"]]
    inner = float(record["wall_thickness"]["inner"])
    x_knots = _warp([r[[0, 2]] for r in rooms], record["bounds"][0::2], rng, style, inner)
    y_knots = _warp([r[[1, 3]] for r in rooms], record["bounds"][1::2], rng, style, inner)
    shape, scale, left, bottom = _on_page(x_knots[1][-1], y_knots[1][-1], rng, style)
    mm = max(shape) / style.page_mm[0]
    sketch = FilledSketch(
        np.zeros(shape, bool),
        (x_knots[0], left + x_knots[1] * scale),
        (y_knots[0], bottom - y_knots[1] * scale),  # y grows up in the world, down the sheet
        px_per_mm=mm,
        band=rng.uniform(*style.band) * mm,
    )
    sketch.stroke = sketch.band
    canvas = np.zeros(shape, np.uint8)
    _room_bands(canvas, sketch, rooms, inner, style, rng)
    reach = sketch.band * (1 + style.band_vary) / 2 + (3 * style.wobble + 1) * mm
    for door in record["doors"]:
        centre, axis, half = _door_as_drawn(
            door, [rooms[i] for i in door["rooms"]], inner, rng, style
        )
        _erase_across(canvas, sketch, centre, axis, half, reach)
        sketch.doors.append({"center": centre, "axis": axis, "width": 2 * half})
    boxes = [box for _, box in _furniture_drawn(record, rng, style)]
    sketch.openings.extend(_outer_openings(rooms, inner, boxes, rng, style))
    doorways = np.zeros(shape, np.uint8)
    for opening in sketch.openings:
        centre = np.array(opening["center"])
        _erase_across(canvas, sketch, centre, opening["axis"], opening["width"] / 2, reach)
        _erase_across(doorways, sketch, centre, opening["axis"], opening["width"] / 2, reach, 1)
    angle = rng.uniform(*style.hatch_angle) * rng.choice([-1.0, 1.0])
    stroke = rng.uniform(*style.hatch_stroke) * mm
    gap = rng.uniform(*style.hatch_gap) * mm
    solid = canvas.copy()
    for box in boxes:
        px = np.column_stack(sketch.to_sheet(box[:, 0], box[:, 1]))
        _hatch(canvas, px, angle + rng.normal(0, 4), stroke, gap, rng)
        cv2.fillPoly(solid, [np.round(px).astype(np.int32)], 1)
        sketch.boxes.append(px)
    sketch.ink[:] = canvas > 0
    sketch.solid = (solid > 0) | sketch.ink
    sketch.doorways = doorways > 0
    return sketch


def _on_page(
    width: float, height: float, rng: np.random.Generator, style: FilledStyle
) -> tuple[tuple[int, int], float, float, float]:
    """Where a drawing ``width`` by ``height`` (warped metres) goes on a notebook page turned to
    its proportions: the page's shape (H, W) [px], the drawing's scale [px per warped metre],
    its left edge and its bottom [px]. It stays in the writing area, right of the holes and the
    margin line and below the header, a band's width clear of them, and fills most of it as a
    person's drawing does, not always all."""
    long_side = style.sheet_px
    short_side = int(round(long_side * style.page_mm[1] / style.page_mm[0]))
    w, h = (long_side, short_side) if width >= height else (short_side, long_side)
    mm = long_side / style.page_mm[0]
    clear = (style.band[1] * (1 + style.band_vary) / 2 + 3 * style.wobble + 4) * mm
    left = style.margin_line[1] * mm + clear
    right = w - 8 * mm - clear
    top = style.first_rule[1] * mm + clear
    low = h - 8 * mm - clear
    scale = min((right - left) / width, (low - top) / height) * rng.uniform(0.85, 1.0)
    x0 = left + rng.uniform(0, right - left - width * scale)
    bottom = low - rng.uniform(0, low - top - height * scale)
    return (h, w), float(scale), float(x0), float(bottom)


def _room_bands(
    canvas: np.ndarray,
    sketch: FilledSketch,
    rooms: list[np.ndarray],
    wall: float,
    style: FilledStyle,
    rng: np.random.Generator,
) -> None:
    """Each room's outline as a marker draws it on ``canvas``: a band on the middle of each of
    its walls (``wall`` thick), of the sketch's band width within ``style.band_vary``."""
    for room in rooms:
        x0, y0, x1, y1 = room + np.array([-1, -1, 1, 1]) * wall / 2
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        for a, b in zip(corners[:-1], corners[1:], strict=True):
            width = sketch.band * (1 + rng.uniform(-style.band_vary, style.band_vary))
            _band(canvas, sketch, a, b, width, style.wobble * sketch.px_per_mm, rng)


def _band(canvas, sketch: HouseSketch, a, b, width: float, wobble: float, rng) -> None:
    """A marker's wall from world point a to b: a filled band ``width`` px wide, drifting
    smoothly across its direction and with ragged edges (``wobble`` px), run on by half its
    width at each end so that walls meet in full corners."""
    ax, ay = sketch.to_sheet(*a)
    bx, by = sketch.to_sheet(*b)
    length = float(np.hypot(bx - ax, by - ay))
    if length < 1:
        return
    direction = np.array([bx - ax, by - ay]) / length
    normal = np.array([-direction[1], direction[0]])
    n = max(int((length + width) / 12), 2)
    t = np.linspace(-width / 2, length + width / 2, n + 1)

    def smooth(sigma: float) -> np.ndarray:
        return np.convolve(rng.normal(0, sigma, n + 5), np.ones(5) / np.sqrt(5), "valid")[: n + 1]

    drift = smooth(wobble)
    sides = (width / 2 + smooth(wobble / 2), -(width / 2 + smooth(wobble / 2)))
    centre = np.array([ax, ay]) + t[:, None] * direction + drift[:, None] * normal
    left, right = (centre + side[:, None] * normal for side in sides)
    outline = np.vstack([left, right[::-1]])
    cv2.fillPoly(canvas, [np.round(outline).astype(np.int32)], 1)


def _erase_across(
    canvas,
    sketch: HouseSketch,
    centre: np.ndarray,
    axis: int,
    half: float,
    reach: float | tuple[float, float],
    value: int = 0,
) -> None:
    """Erase a gap in the wall through ``centre`` [m] running along ``axis`` (0: x): ``half``
    [m] either side of it along the wall, and ``reach`` [px] either side across it (past a
    band's half width and its drift; two: towards lower and higher coordinates on the sheet),
    whatever the warp's scale there; ``value`` 1 marks the gap instead."""
    along = np.zeros(2)
    along[axis] = 1.0
    ends = np.array([centre - along * half, centre + along * half])
    px = np.column_stack(sketch.to_sheet(ends[:, 0], ends[:, 1]))
    low, high = (reach, reach) if isinstance(reach, float | int) else reach
    unit = np.array([0.0, 1.0]) if axis == 0 else np.array([1.0, 0.0])
    corners = np.array(
        [px[0] - low * unit, px[1] - low * unit, px[1] + high * unit, px[0] + high * unit]
    )
    cv2.fillPoly(canvas, [np.round(corners).astype(np.int32)], value)


def _furniture_drawn(
    record: dict, rng: np.random.Generator, style: SketchStyle | FilledStyle
) -> list[tuple[str, np.ndarray]]:
    """The furniture a person draws, each its kind and a (4, 2) box [m] with its corners
    jittered: pieces of at least ``style.min_furniture_area`` that stand in the way, less those
    forgotten."""
    boxes = []
    for piece in record["furniture"]:
        x0, y0, x1, y1 = piece["bounds"]
        if piece["kind"] in NOT_DRAWN or (x1 - x0) * (y1 - y0) < style.min_furniture_area:
            continue
        if rng.random() < style.forget:
            continue
        box = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
        boxes.append((piece["kind"], box + rng.normal(0, style.box_jitter, box.shape)))
    return boxes


OPENING_CLEARANCE = 0.3  # [m] a doorway keeps from a room's corner
OPENING_SPACING = 1.0  # [m] of wall at least between two doorways on one line
PAIR_TRIES = 8  # placings of a first doorway on a side tried before the side is given up
STEP = 0.05  # [m] the spacing of the places along an outer wall considered for a doorway


def _outer_openings(
    rooms: list[np.ndarray],
    wall: float,
    boxes: list[np.ndarray],
    rng: np.random.Generator,
    style: FilledStyle,
) -> list[dict]:
    """Doorways a person draws in the outer wall (the generated houses have none; a user's
    drawing shows its entrances as gaps): between ``style.openings`` of them, each
    ``style.opening_width`` wide, two on one side of the house where two fit (a front door and
    a garden door), the others on any side. Each lies along the outer part of one room's wall,
    clear of its corners, of the other doorways and of drawn furniture (``boxes`` [m]) against
    it inside."""
    places = _outer_wall_places(rooms, wall, boxes)
    count = int(rng.integers(style.openings[0], style.openings[1] + 1))
    widths = [float(rng.uniform(*style.opening_width)) for _ in range(count)]
    sides = sorted({p["side"] for p in places})
    chosen: list[dict] = []
    tries = [side for side in rng.permutation(len(sides)) for _ in range(PAIR_TRIES)]
    for side in tries:  # two on one side, where two fit
        pair: list[dict] = []
        for width in widths[:2]:
            found = _free_place(places, pair, width, rng, sides[side])
            if found is not None:
                pair.append(found)
        if len(pair) == 2:
            chosen = pair
            break
    for width in widths[len(chosen) :]:
        found = _free_place(places, chosen, width, rng)
        if found is not None:
            chosen.append(found)
    return chosen


def _outer_wall_places(rooms: list[np.ndarray], wall: float, boxes: list[np.ndarray]):
    """Each room edge with its places (every :data:`STEP` m along it) and which of them are
    on the outer wall (no room beyond it) with no drawn furniture in front of them inside
    (within 0.4 m of the wall: against it)."""
    extents = [(b[:, 0].min(), b[:, 1].min(), b[:, 0].max(), b[:, 1].max()) for b in boxes]
    places = []
    for index, room in enumerate(rooms):
        for bound, normal in (
            (room[1], (0.0, -1.0)),
            (room[3], (0.0, 1.0)),
            (room[0], (-1.0, 0.0)),
            (room[2], (1.0, 0.0)),
        ):
            axis = 0 if normal[1] != 0 else 1  # the wall runs along x when its normal is along y
            out = normal[1 - axis]
            along = np.arange(room[axis], room[axis + 2] + 1e-9, STEP)
            points = np.zeros((len(along), 2))
            points[:, axis], points[:, 1 - axis] = along, bound + out * (wall + 0.15)
            free = np.ones(len(along), bool)
            for other in rooms:  # a room beyond: an inner wall
                free &= ~np.all((points >= other[:2] - 0.02) & (points <= other[2:] + 0.02), 1)
            low, high = sorted((bound, bound - out * 0.4))
            for box in extents:
                if box[1 - axis] <= high and box[3 - axis] >= low:
                    free &= ~((along >= box[axis] - 0.1) & (along <= box[axis + 2] + 0.1))
            places.append(
                {
                    "side": normal,
                    "room": index,
                    "axis": axis,
                    "line": bound + out * wall / 2,  # the wall's middle
                    "along": along,
                    "free": free,
                }
            )
    return places


def _free_place(
    places: list[dict],
    taken: list[dict],
    width: float,
    rng: np.random.Generator,
    side: tuple[float, float] | None = None,
) -> dict | None:
    """A doorway ``width`` wide at a place drawn uniformly among those on ``side`` (any, where
    None) where it fits: its span and :data:`OPENING_CLEARANCE` either side on free places of
    one edge, :data:`OPENING_SPACING` from the ``taken`` doorways on the same line; None where
    there is none."""
    half = width / 2
    steps = int(np.ceil((half + OPENING_CLEARANCE) / STEP))
    options = []
    for place in places:
        if side is not None and place["side"] != side:
            continue
        free = place["free"]
        if len(free) <= 2 * steps:
            continue
        sums = np.concatenate([[0], np.cumsum(free)])
        window = sums[2 * steps + 1 :] - sums[: -2 * steps - 1]  # free places, centre +- steps
        centres = np.nonzero(window == 2 * steps + 1)[0] + steps
        for other in taken:
            if other["normal"] == place["side"] and abs(other["line"] - place["line"]) < 0.3:
                gap = np.abs(place["along"][centres] - other["center"][place["axis"]])
                centres = centres[gap >= half + other["width"] / 2 + OPENING_SPACING]
        options += [(place, int(k)) for k in centres]
    if not options:
        return None
    place, k = options[int(rng.integers(len(options)))]
    centre = [0.0, 0.0]
    centre[place["axis"]] = float(place["along"][k])
    centre[1 - place["axis"]] = float(place["line"])
    return {
        "center": centre,
        "normal": place["side"],
        "axis": place["axis"],
        "width": width,
        "room": place["room"],
        "line": float(place["line"]),
    }


def _hatch(canvas, polygon: np.ndarray, angle: float, stroke: float, gap: float, rng) -> None:
    """A piece of furniture as a person hatches it with a marker: the ``polygon``'s outline
    [px] and parallel strokes ``stroke`` px wide at ``angle`` degrees to the rows, ``gap`` px of
    paper between them (each stroke a little off its place and its angle), ending at the
    outline."""
    points = np.round(polygon).astype(np.int32)
    h, w = canvas.shape
    x0, y0 = np.maximum(points.min(axis=0) - 2, 0)
    x1, y1 = np.minimum(points.max(axis=0) + 3, [w, h])
    if x1 <= x0 or y1 <= y0:
        return
    local = points - [x0, y0]
    inside = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillPoly(inside, [local], 1)
    strokes = np.zeros_like(inside)
    thickness = max(int(round(stroke)), 1)
    normal = np.array([-np.sin(np.radians(angle)), np.cos(np.radians(angle))])
    offsets = local @ normal
    spacing = stroke + gap
    centre = local.mean(axis=0)
    span = float(x1 - x0 + y1 - y0)
    for offset in np.arange(offsets.min() + rng.uniform(0, spacing), offsets.max(), spacing):
        tilt = np.radians(angle + rng.normal(0, 1.5))
        direction = np.array([np.cos(tilt), np.sin(tilt)])
        middle = centre + normal * (offset + rng.normal(0, 0.1 * gap) - centre @ normal)
        a = np.round(middle - direction * span).astype(int)
        b = np.round(middle + direction * span).astype(int)
        cv2.line(strokes, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, thickness)
    strokes &= inside
    cv2.polylines(strokes, [local], True, 1, thickness)
    canvas[y0:y1, x0:x1] |= strokes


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


class PhotographedDrawing(NamedTuple):
    """A house's drawing, on paper and photographed, before it is imported.

    Attributes:
        sketch: the drawing and its warp of the house.
        sheet: the drawing on its paper, as a clean scan would show it (RGB).
        photo: the photo of the sheet (RGB).
        plain: the drawing on plain paper, scanned clean (RGB): where the drawing lies on the
            sheet, whatever is printed on the paper (the thin style's sheet is plain).
    """

    sketch: HouseSketch
    sheet: np.ndarray
    photo: np.ndarray
    plain: np.ndarray


def photographed_drawing(
    record: dict, seed: int = 0, style: SketchStyle | FilledStyle = SketchStyle()
) -> PhotographedDrawing:
    """The drawing of the generated house whose sidecar is ``record`` in ``style`` (thin: pen
    lines on plain paper; filled: marker bands and hatches on a notebook page, photographed
    with the page's holes, a table rim and the page's shadow; pad: a broad marker on a squared
    pad sheet, photographed nearly square-on under warm light, close, its file a JPEG), and
    its photo; the same
    ``seed`` gives the same drawing and photo, and each house its own."""
    rng = np.random.default_rng([seed, zlib.crc32(record["name"].encode())])
    if isinstance(style, PadStyle):
        from cmn_taichi.maps.sketch_pad import sketch_house_pad

        pad = sketch_house_pad(record, rng, style)
        sheet = pad_sheet(pad.ink, rng, style=style)
        holes = punched_holes(pad.ink.shape, style)
        photo = photograph(
            sheet,
            rng,
            style.tilt,
            holes=holes,
            drop_shadow=True,
            warm=style.warm,
            desk=True,
            jpeg=style.jpeg,
        )
        return PhotographedDrawing(pad, sheet, photo, marker_sheet(pad.ink, rng, style=style))
    if isinstance(style, FilledStyle):
        filled = sketch_house_filled(record, rng, style)
        sheet = notebook_sheet(filled.ink, rng, style=style)
        holes = punched_holes(filled.ink.shape, style)
        photo = photograph(sheet, rng, holes=holes, rim=True, drop_shadow=True)
        return PhotographedDrawing(filled, sheet, photo, marker_sheet(filled.ink, rng, style=style))
    sketch = sketch_house(record, rng, style)
    sheet = sheet_image(sketch.ink, rng)
    photo = photograph(sheet, rng)
    return PhotographedDrawing(sketch, sheet, photo, sheet)


def hand_drawn_map(
    record: dict, seed: int = 0, cells: int = 40, style: SketchStyle | FilledStyle = SketchStyle()
) -> HandDrawnMap:
    """The drawing of the generated house whose sidecar is ``record`` in ``style``,
    photographed (:func:`photographed_drawing`) and imported with ``cells`` on its long side;
    the same ``seed`` gives the same drawing and photo, and each house its own.

    Raises:
        CmnError: the importer cannot read the photo.
    """
    return imported_map(photographed_drawing(record, seed, style), cells)


def imported_map(drawing: PhotographedDrawing, cells: int = 40) -> HandDrawnMap:
    """``drawing``'s photo through the importer with ``cells`` on its long side, and the grid
    laid over the house.

    Raises:
        CmnError: the importer cannot read the photo.
    """
    imported = import_drawing(drawing.photo, cells)
    occupancy = _laid_over(drawing.sketch, drawing.plain, imported, cells)
    return HandDrawnMap(drawing.sketch, drawing.sheet, drawing.photo, imported, occupancy)


def known_grid(sketch: HouseSketch, cells: int, shape: tuple[int, int] | None = None) -> np.ndarray:
    """The grid a drawing's importer should give, from what was drawn and not from any image:
    the sketch's shapes (:attr:`HouseSketch.solid`) and the paper outside its outer walls
    (reached from beyond the drawing without crossing them, its doorways shut) occupied; over
    the box of its ink (as the importer crops), ``cells`` on the long side; a cell occupied
    where more than half of what its thinnest wall covers crossing it is covered (half the
    stroke over the cell, within [0.05, 0.5], the importer's rule with the stroke known).
    (rows, cols) uint8, 1 = occupied; of ``shape`` where given (the box split into that many
    rows and columns, as an importer that rounded the box's proportions otherwise did)."""
    from cmn_taichi.maps.hand_drawn import occupancy_threshold

    ys, xs = np.nonzero(sketch.ink)
    crop = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
    solid = (sketch.ink if sketch.solid is None else sketch.solid)[crop]
    shut = solid if sketch.doorways is None else solid | sketch.doorways[crop]
    padded = np.pad(~shut, 1, constant_values=True).astype(np.uint8)
    _, labels = cv2.connectedComponents(padded, connectivity=4)
    outside = (labels == labels[0, 0])[1:-1, 1:-1]
    occupied = (solid | outside).astype(np.float32)
    cell = max(solid.shape) / cells
    if shape is None:
        shape = (
            max(int(round(solid.shape[0] / cell)), 1),
            max(int(round(solid.shape[1] / cell)), 1),
        )
    covered = cv2.resize(occupied, shape[::-1], interpolation=cv2.INTER_AREA)
    return (covered > occupancy_threshold(sketch.stroke, cell)).astype(np.uint8)


def write_sketch(info: dict, seed: int, style: str, cells: int, stem: Path, force: bool):
    """Draw the generated house of ``info`` in ``style`` from ``seed``, photograph and import
    it, and write ``<stem>_sheet.png``, ``_photo.jpg``, ``_drawn.npy`` (the imported grid, 1 =
    occupied) and ``_preview.png``; the import and the files written.

    Raises:
        CmnError: a file exists (and not ``force``), or the photo does not import (the sheet
            and the photo are written first, to look at).
    """
    from PIL import Image

    from cmn_taichi.files import atomic_path
    from cmn_taichi.folders import check_writable
    from cmn_taichi.maps.import_preview import preview_figure
    from cmn_taichi.maps.sketch_styles import named_style

    paths = {
        "sheet": Path(f"{stem}_sheet.png"),
        "photo": Path(f"{stem}_photo.jpg"),
        "grid": Path(f"{stem}_drawn.npy"),
        "preview": Path(f"{stem}_preview.png"),
    }
    for path in paths.values():
        check_writable(path, force)
    drawing = photographed_drawing(info, seed, named_style(style))
    Path(stem).parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(paths["sheet"]) as partial:
        Image.fromarray(drawing.sheet).save(partial)
    with atomic_path(paths["photo"]) as partial:
        cv2.imwrite(str(partial), cv2.cvtColor(drawing.photo, cv2.COLOR_RGB2BGR))
    try:  # the drawing and its photo are kept to look at where the importer cannot read it
        drawn = imported_map(drawing, cells)
    except CmnError as exc:
        raise CmnError(
            f"wrote {paths['sheet']} and {paths['photo']}, but the photo does not import: {exc}"
        ) from exc
    with atomic_path(paths["grid"]) as partial:
        np.save(partial, drawn.imported.grid)
    preview_figure(drawn.photo, drawn.imported, paths["preview"])
    return drawn.imported, list(paths.values())


def _laid_over(
    sketch: HouseSketch, sheet: np.ndarray, imported: ImportedDrawing, cells: int
) -> OccupancyMap:
    """The imported grid placed over the house: the sketch's warp to the sheet, then the sheet
    to the grid's cells as the drawing spans them on ``sheet``, the drawing on plain paper
    scanned clean (the grid runs edge to edge of the ink)."""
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

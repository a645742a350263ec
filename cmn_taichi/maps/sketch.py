"""Drawings of houses as a person makes them, and photos of them as a phone takes them: the
hand-drawn maps of Task HD, made where no person draws.

Two styles (:data:`STYLES`):

* **thin** (:class:`SketchStyle`): :func:`sketch_house` draws a generated house from its layout
  (the rooms, doors and furniture of its sidecar) with the errors people make: each stretch
  between room walls drawn with its own scale along each axis (tens of percent off), walls
  wobbly and of varying thickness, doors moved along their wall, small furniture left out, large
  furniture as rough filled boxes. :func:`sheet_image` puts the ink on plain paper.
* **filled** (:class:`FilledStyle`), as people draw with a marker on a notebook page:
  :func:`sketch_house_filled` draws the walls as thick filled bands, furniture as hatched shapes
  (an outline and parallel strokes with paper between them) and doorways to the outside as gaps
  in the outer wall; :func:`notebook_sheet` puts the ink, in a dark purple marker, on a lined
  notebook page (ruled lines, a printed header, a margin line, punched holes);
  :func:`marker_sheet` puts it on plain paper.

:func:`photograph` takes a photo of the sheet lying on a table: perspective, paper colour, uneven
light, a shadow, noise (for a notebook page, also its holes showing the table, a painted table
rim and the sheet's shadow). The photo then goes through the importer
(:mod:`cmn_taichi.maps.hand_drawn`), as a user's would.
"""

from __future__ import annotations

import colorsys
import zlib
from dataclasses import dataclass, field
from typing import NamedTuple

import cv2
import numpy as np

from cmn_taichi.config import SKETCH_STYLES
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


@dataclass(frozen=True)
class FilledStyle:
    """How a person draws a house with a marker on a notebook page (each drawn per house from
    its seed). Lengths on paper are in mm of an A4 sheet (:attr:`page_mm`), whatever the sheet's
    size in pixels: a marker's band, a notebook's rules and holes have a size on paper, not a
    share of the house.

    Attributes:
        scale_error, door_shift, min_furniture_area, forget, box_jitter: as
            :class:`SketchStyle`'s.
        band: range of a wall band's width [mm]: a marker's wall, drawn in one or two passes.
            Each drawing draws its width; each wall varies it by ``band_vary`` (a share).
        band_vary: how much a band's width varies from wall to wall (a share of it).
        wobble: standard deviation of a band's drift across its wall, and of its edges' [mm].
        hatch_stroke: range of a hatch stroke's width [mm] (the marker's tip, in one pass).
        hatch_gap: range of the paper left between two hatch strokes [mm].
        hatch_angle: range of the hatch's angle to the sheet's rows [degrees], either way; each
            drawing draws one, each box turns it a few degrees.
        marker_hue: range of the marker's hue [degrees]: a dark purple.
        marker_saturation: range of its saturation (0-1): low, unlike a red goal mark's.
        marker_value: range of its brightness (0-1): dark.
        openings: least and most doorways drawn in the outer wall (a house has entrances;
            people draw them as gaps), at least two on one side where they fit.
        opening_width: range of such a doorway's width [m of the house].
        page_mm: the sheet's long and short side [mm] (A4); the drawing's sheet is this page.
        sheet_px: the sheet's long side [px].
        rule: range of the ruled lines' spacing [mm] (7-8.5 mm: "college" to "wide" ruled).
        first_rule: range of the first ruled line's distance from the top edge [mm]; the
            header is printed above it.
        margin_line: range of the margin line's distance from the left edge [mm].
        holes: number of punched holes along the left edge.
        hole_mm: their diameter, their centres' spacing, and their centres' distance from the
            left edge [mm] (ISO 838: 6 mm holes 80 mm apart, 12 mm in).
    """

    scale_error: float = 0.15
    door_shift: float = 0.15
    min_furniture_area: float = 0.6
    forget: float = 0.15
    box_jitter: float = 0.08
    band: tuple[float, float] = (3.0, 8.0)
    band_vary: float = 0.12
    wobble: float = 0.35
    hatch_stroke: tuple[float, float] = (1.5, 2.5)
    hatch_gap: tuple[float, float] = (2.0, 3.5)
    hatch_angle: tuple[float, float] = (30.0, 60.0)
    marker_hue: tuple[float, float] = (290.0, 310.0)
    marker_saturation: tuple[float, float] = (0.3, 0.42)
    marker_value: tuple[float, float] = (0.28, 0.36)
    openings: tuple[int, int] = (2, 4)
    opening_width: tuple[float, float] = (0.8, 1.0)
    page_mm: tuple[float, float] = (297.0, 210.0)
    sheet_px: int = 1200
    rule: tuple[float, float] = (7.0, 8.5)
    first_rule: tuple[float, float] = (18.0, 24.0)
    margin_line: tuple[float, float] = (26.0, 32.0)
    holes: int = 3
    hole_mm: tuple[float, float, float] = (6.0, 80.0, 12.0)


STYLES = SKETCH_STYLES  # the drawing styles, by name: SketchStyle and FilledStyle


def named_style(name: str) -> SketchStyle | FilledStyle:
    """The default style named ``name`` (one of :data:`STYLES`)."""
    if name not in STYLES:
        raise ValueError(f"no drawing style {name!r}; styles are {', '.join(STYLES)}")
    return SketchStyle() if name == "thin" else FilledStyle()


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
    for room in rooms:  # each room's outline, on the middle of its walls
        x0, y0, x1, y1 = room + np.array([-1, -1, 1, 1]) * inner / 2
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        for a, b in zip(corners[:-1], corners[1:], strict=True):
            width = rng.uniform(*style.stroke) * long_side
            _stroke(canvas, sketch, a, b, width, style.wobble * long_side, rng)
    for door in record["doors"]:  # a gap, moved along its wall, of about the door's width
        _cut_door(canvas, sketch, door, [rooms[i] for i in door["rooms"]], inner, rng, style)
    for box in _furniture_drawn(record, rng, style):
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
    canvas = np.zeros(shape, np.uint8)
    for room in rooms:  # each room's outline, on the middle of its walls
        x0, y0, x1, y1 = room + np.array([-1, -1, 1, 1]) * inner / 2
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        for a, b in zip(corners[:-1], corners[1:], strict=True):
            width = sketch.band * (1 + rng.uniform(-style.band_vary, style.band_vary))
            _band(canvas, sketch, a, b, width, style.wobble * mm, rng)
    reach = sketch.band * (1 + style.band_vary) / 2 + (3 * style.wobble + 1) * mm
    for door in record["doors"]:
        centre, axis, half = _door_as_drawn(
            door, [rooms[i] for i in door["rooms"]], inner, rng, style
        )
        _erase_across(canvas, sketch, centre, axis, half, reach)
        sketch.doors.append({"center": centre, "axis": axis, "width": 2 * half})
    boxes = _furniture_drawn(record, rng, style)
    sketch.openings.extend(_outer_openings(rooms, inner, boxes, rng, style))
    for opening in sketch.openings:
        centre = np.array(opening["center"])
        _erase_across(canvas, sketch, centre, opening["axis"], opening["width"] / 2, reach)
    angle = rng.uniform(*style.hatch_angle) * rng.choice([-1.0, 1.0])
    stroke = rng.uniform(*style.hatch_stroke) * mm
    gap = rng.uniform(*style.hatch_gap) * mm
    for box in boxes:
        px = np.column_stack(sketch.to_sheet(box[:, 0], box[:, 1]))
        _hatch(canvas, px, angle + rng.normal(0, 4), stroke, gap, rng)
        sketch.boxes.append(px)
    sketch.ink[:] = canvas > 0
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
    canvas, sketch: HouseSketch, centre: np.ndarray, axis: int, half: float, reach: float
) -> None:
    """Erase a gap in the wall through ``centre`` [m] running along ``axis`` (0: x): ``half``
    [m] either side of it along the wall, and ``reach`` [px] either side across it (past a
    band's half width and its drift), whatever the warp's scale there."""
    along = np.zeros(2)
    along[axis] = 1.0
    ends = np.array([centre - along * half, centre + along * half])
    px = np.column_stack(sketch.to_sheet(ends[:, 0], ends[:, 1]))
    across = np.array([0.0, reach]) if axis == 0 else np.array([reach, 0.0])
    corners = np.array([px[0] - across, px[1] - across, px[1] + across, px[0] + across])
    cv2.fillPoly(canvas, [np.round(corners).astype(np.int32)], 0)


def _furniture_drawn(
    record: dict, rng: np.random.Generator, style: SketchStyle | FilledStyle
) -> list[np.ndarray]:
    """The furniture a person draws, each a (4, 2) box [m] with its corners jittered: pieces
    of at least ``style.min_furniture_area`` that stand in the way, less those forgotten."""
    boxes = []
    for piece in record["furniture"]:
        x0, y0, x1, y1 = piece["bounds"]
        if piece["kind"] in NOT_DRAWN or (x1 - x0) * (y1 - y0) < style.min_furniture_area:
            continue
        if rng.random() < style.forget:
            continue
        box = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
        boxes.append(box + rng.normal(0, style.box_jitter, box.shape))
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


def _paper_colour(rng: np.random.Generator) -> np.ndarray:
    """An off-white paper's RGB, a little yellowish, as plain sheets vary."""
    return np.array([rng.uniform(225, 250), rng.uniform(220, 245), rng.uniform(200, 235)])


def sheet_image(
    ink: np.ndarray,
    rng: np.random.Generator,
    marks: dict[str, tuple[float, float]] | None = None,
) -> np.ndarray:
    """The drawing on paper: (H, W, 3) uint8 RGB, the ink in a dark pen colour on off-white
    paper, with anti-aliased edges; ``marks`` (x, y) [px] drawn as a red (goal) or green
    (start) dot."""
    paper = _paper_colour(rng)
    pen = rng.choice([[25, 25, 30], [20, 30, 90], [40, 40, 40]]).astype(float)
    soft = cv2.GaussianBlur(ink.astype(np.float32), (0, 0), 0.8)[..., None]
    sheet = paper * (1 - soft) + pen * soft
    _dots(sheet, marks)
    return np.clip(sheet, 0, 255).astype(np.uint8)


MARK_RGB = {"goal": (200, 30, 30), "start": (30, 150, 40)}  # the marks' dots, red and green


def _dots(sheet: np.ndarray, marks: dict[str, tuple[float, float]] | None) -> None:
    """Draw ``marks`` (x, y) [px] on ``sheet`` (float RGB) as a red (goal) or green (start)
    dot of about a hundredth of the sheet's long side."""
    radius = max(int(0.012 * max(sheet.shape[:2])), 4)
    for name, (x, y) in (marks or {}).items():
        cv2.circle(sheet, (int(round(x)), int(round(y))), radius, MARK_RGB[name], -1, cv2.LINE_AA)


def marker_colour(rng: np.random.Generator, style: FilledStyle = FilledStyle()) -> np.ndarray:
    """A dark, greyish purple marker's colour, RGB (0-255), drawn within ``style``'s hue,
    saturation and brightness: the colour users' markers have, dark like a pen's but not
    black, and far from the saturated red of a goal mark."""
    hue = rng.uniform(*style.marker_hue) / 360.0
    saturation = rng.uniform(*style.marker_saturation)
    value = rng.uniform(*style.marker_value)
    return 255.0 * np.array(colorsys.hsv_to_rgb(hue, saturation, value))


def _marker_on(
    paper: np.ndarray, ink: np.ndarray, colour: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """``ink`` in a marker of ``colour`` over ``paper`` (float RGB): a marker's dye filters the
    light (what is printed beneath shows through, faintly), a little unevenly; anti-aliased
    edges."""
    h, w = ink.shape
    soft = cv2.GaussianBlur(ink.astype(np.float32), (0, 0), 0.8)[..., None]
    blotch = cv2.resize(rng.normal(0, 0.05, (h // 16 + 1, w // 16 + 1)), (w, h))
    dye = np.clip(colour / 255.0 * (1 + blotch[..., None]), 0, 1)
    return paper * (1 - soft * (1 - dye))


def marker_sheet(
    ink: np.ndarray,
    rng: np.random.Generator,
    marks: dict[str, tuple[float, float]] | None = None,
    style: FilledStyle = FilledStyle(),
) -> np.ndarray:
    """The drawing in marker on plain paper, as a clean scan shows it: (H, W, 3) uint8 RGB,
    off-white paper, the ink in a colour of :func:`marker_colour`; ``marks`` (x, y) [px] as
    :func:`sheet_image` draws them. The notebook page's drawing without the notebook."""
    paper = _paper_colour(rng)
    sheet = _marker_on(np.broadcast_to(paper, (*ink.shape, 3)), ink, marker_colour(rng, style), rng)
    _dots(sheet, marks)
    return np.clip(sheet, 0, 255).astype(np.uint8)


HEADER = "Date ______  No. ____"  # printed at the top of a notebook page
TABLE_RGB = (120, 80, 50)  # the wooden table a sheet is photographed on, before its grain
HOLE_RGB = TABLE_RGB  # what a punched hole shows on a clean sheet: the table's brown


def notebook_sheet(
    ink: np.ndarray,
    rng: np.random.Generator,
    marks: dict[str, tuple[float, float]] | None = None,
    style: FilledStyle = FilledStyle(),
) -> np.ndarray:
    """The drawing in marker on a notebook page, as a clean scan shows it: (H, W, 3) uint8
    RGB, ``ink`` (the whole page) in a colour of :func:`marker_colour` over the page's print
    (:func:`notebook_paper`), ``marks`` (x, y) [px] as :func:`sheet_image` draws them, and the
    page's punched holes (:func:`punched_holes`) through it all."""
    paper = notebook_paper(ink.shape, rng, style)
    sheet = _marker_on(paper, ink, marker_colour(rng, style), rng)
    _dots(sheet, marks)
    holes = punched_holes(ink.shape, style)[..., None]
    sheet = sheet * (1 - holes) + np.array(HOLE_RGB, float) * holes
    return np.clip(sheet, 0, 255).astype(np.uint8)


def notebook_paper(
    shape: tuple[int, int], rng: np.random.Generator, style: FilledStyle = FilledStyle()
) -> np.ndarray:
    """A blank notebook page of ``shape`` (H, W) [px], its long side ``style.page_mm[0]`` mm:
    (H, W, 3) float RGB, white paper with faint light blue-grey ruled lines (``style.rule``
    apart, from ``style.first_rule`` down), a faint red margin line ``style.margin_line`` from
    the left edge, and a small header printed in dark grey above the first line, at the
    right."""
    h, w = shape
    mm = max(shape) / style.page_mm[0]
    white = rng.uniform(238, 250)
    tint = np.array([white, white - rng.uniform(0, 3), white - rng.uniform(2, 8)])
    page = np.broadcast_to(tint, (h, w, 3)) + rng.normal(0, 1.5, (h, w, 1))
    first = rng.uniform(*style.first_rule) * mm
    spacing = rng.uniform(*style.rule) * mm
    rules = np.zeros(shape, np.float32)
    for y in np.arange(first, h - 6 * mm, spacing):  # sub-pixel places: shift 4 (1/16 px)
        row = int(round(y * 16))
        cv2.line(rules, (0, row), ((w - 1) * 16, row), 1.0, 1, cv2.LINE_AA, shift=4)
    blue = np.array([rng.uniform(140, 165), rng.uniform(165, 185), rng.uniform(195, 215)])
    page = _printed(page, rules, blue, rng.uniform(0.4, 0.6))
    margin = np.zeros(shape, np.float32)
    column = int(round(rng.uniform(*style.margin_line) * mm * 16))
    cv2.line(margin, (column, 0), (column, (h - 1) * 16), 1.0, 1, cv2.LINE_AA, shift=4)
    red = np.array([rng.uniform(215, 235), rng.uniform(80, 150), rng.uniform(100, 160)])
    page = _printed(page, margin, red, rng.uniform(0.5, 0.85))
    header = np.zeros(shape, np.uint8)  # putText draws on 8-bit images only
    scale = 2.6 * mm / 22  # FONT_HERSHEY_SIMPLEX's capitals are 22 px high at scale 1
    (text_w, _), _ = cv2.getTextSize(HEADER, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    origin = (int(w - 12 * mm - text_w), int(first - 3 * mm))
    cv2.putText(header, HEADER, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, 255, 1, cv2.LINE_AA)
    grey = rng.uniform(70, 100)
    return _printed(page, header / 255.0, np.array([grey, grey, grey + 4]), 0.9)


def _printed(page: np.ndarray, mask: np.ndarray, colour: np.ndarray, alpha: float) -> np.ndarray:
    """``page`` (float RGB) with ``colour`` printed where ``mask`` (0-1) is, at ``alpha``."""
    cover = alpha * mask[..., None]
    return page * (1 - cover) + colour * cover


def punched_holes(shape: tuple[int, int], style: FilledStyle = FilledStyle()) -> np.ndarray:
    """Where a notebook page of ``shape`` (H, W) [px], its long side ``style.page_mm[0]`` mm,
    is punched: (H, W) float32, 1 in a hole (anti-aliased): ``style.holes`` round holes along
    the left edge, centred on it, of ``style.hole_mm`` diameter, spacing and inset. The same
    for every page of a style, as a punch makes them."""
    h, _ = shape
    mm = max(shape) / style.page_mm[0]
    diameter, spacing, inset = style.hole_mm
    holes = np.zeros(shape, np.float32)
    for k in range(style.holes):
        y = h / 2 + (k - (style.holes - 1) / 2) * spacing * mm
        centre = (int(round(inset * mm * 16)), int(round(y * 16)))
        cv2.circle(holes, centre, int(round(diameter / 2 * mm * 16)), 1.0, -1, cv2.LINE_AA, 4)
    return holes


def photograph(
    sheet: np.ndarray,
    rng: np.random.Generator,
    tilt: float = 20.0,
    *,
    holes: np.ndarray | None = None,
    rim: bool = False,
    drop_shadow: bool = False,
) -> np.ndarray:
    """A phone photo of ``sheet`` lying on a wooden table: a pinhole camera (a phone's main
    camera, :data:`~cmn_taichi.maps.hand_drawn.PHONE_FOCAL` photo long sides of focal length,
    square pixels, centred) looking down at it from up to ``tilt`` degrees off vertical, turned
    a little; a light falling off across the sheet, a soft shadow, sensor noise and a little
    blur. (H, W, 3) uint8 RGB.

    For a notebook page: ``holes`` (H, W) (1 where the sheet is punched through,
    :func:`punched_holes`) show the table; ``rim`` paints a band of the table's edge across one
    side of the photo in another colour; ``drop_shadow`` casts the sheet's shadow on the table
    around it (a page that does not lie quite flat). Without them, the photo is the one the
    thin style has always had, draw for draw."""
    h, w = sheet.shape[:2]
    out_w, out_h = int(w * 1.3), int(h * 1.3)
    warp = _camera_warp(w, h, out_w, out_h, rng, tilt)
    grain = cv2.resize(rng.normal(0, 1, (out_h // 8 + 1, 4)), (out_w, out_h))
    table = np.array(TABLE_RGB) + 18 * grain[..., None] + rng.normal(0, 4, (out_h, out_w, 1))
    if rim:
        table = _painted_rim(table, rng)
    flat = cv2.warpPerspective(sheet.astype(np.float32), warp, (out_w, out_h))
    paper = np.ones((h, w), np.float32) if holes is None else 1 - holes.astype(np.float32)
    covered = cv2.warpPerspective(paper, warp, (out_w, out_h))[..., None]
    if drop_shadow:
        table = table * _shadow_around(covered[..., 0], rng)[..., None]
    photo = table * (1 - covered) + flat * covered
    yy, xx = np.mgrid[0:out_h, 0:out_w] / max(out_h, out_w)
    angle = rng.uniform(0, 2 * np.pi)
    light = 1.0 - 0.35 * (np.cos(angle) * xx + np.sin(angle) * yy)  # falls off across
    sx, sy = rng.uniform(0.2, 0.8, 2)
    shadow = 1.0 - 0.3 * np.exp(-(((xx - sx) ** 2 + (yy - sy) ** 2) / 0.02))
    photo = photo * (light * shadow)[..., None] + rng.normal(0, 4, photo.shape)
    return cv2.GaussianBlur(np.clip(photo, 0, 255).astype(np.uint8), (3, 3), 0.7)


def _camera_warp(
    w: int, h: int, out_w: int, out_h: int, rng: np.random.Generator, tilt: float
) -> np.ndarray:
    """The perspective warp (3, 3) of a sheet ``w`` by ``h`` [px] into a photo ``out_w`` by
    ``out_h``: a pinhole camera of :data:`~cmn_taichi.maps.hand_drawn.PHONE_FOCAL` 1.4 sheet
    long sides above its centre, up to ``tilt`` degrees off vertical each way and turned up to
    8 degrees."""
    focal = PHONE_FOCAL * max(out_w, out_h)
    pitch, yaw = np.radians(rng.uniform(-tilt, tilt, 2))
    roll = np.radians(rng.uniform(-8, 8))
    rotation = _rotation(pitch, yaw, roll)
    # the sheet in its plane, centred, in units of its long side; the camera 1.4 long sides off
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]], float)
    plane = np.column_stack([(corners - [w / 2, h / 2]) / max(w, h), np.zeros(4)])
    camera = plane @ rotation.T + [0.0, 0.0, 1.4]
    projected = focal * camera[:, :2] / camera[:, 2:] + [out_w / 2, out_h / 2]
    return cv2.getPerspectiveTransform(corners.astype(np.float32), projected.astype(np.float32))


RIM_RGB = ((40, 40, 45), (55, 105, 70), (45, 65, 115), (170, 45, 40), (190, 150, 50))


def _painted_rim(table: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``table`` (H, W, 3 float) with its painted edge across one side of the photo: a band of
    4-9 % of the photo, a little askew, in one of :data:`RIM_RGB` (black, green, blue, red,
    ochre: coloured or dark, unlike paper), its paint a little uneven."""
    h, w = table.shape[:2]
    side = int(rng.integers(4))
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    depth = (yy, h - 1 - yy, xx, w - 1 - xx)[side]  # distance from that side of the photo
    across = (xx - w / 2, xx - w / 2, yy - h / 2, yy - h / 2)[side]
    size = h if side < 2 else w
    edge = rng.uniform(0.04, 0.09) * size + np.tan(np.radians(rng.uniform(-3, 3))) * across
    band = np.clip(edge - depth + 0.5, 0, 1)[..., None]  # a one-pixel soft edge
    paint = np.array(RIM_RGB[int(rng.integers(len(RIM_RGB)))], float) + rng.normal(0, 8, 3)
    return table * (1 - band) + (paint + rng.normal(0, 3, (h, w, 1))) * band


def _shadow_around(covered: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The light left on the table by a sheet covering ``covered`` (H, W, 0-1) that casts a
    soft shadow: 1 far from it, 0.8-0.9 at its edge, 0.55-0.75 under it (where its holes show
    the table), the shadow offset a little towards one side (the light comes from the
    other)."""
    h, w = covered.shape
    size = max(h, w)
    dx, dy = rng.uniform(-0.006, 0.006, 2) * size
    shift = np.array([[1, 0, dx], [0, 1, dy]], np.float32)
    moved = cv2.warpAffine(covered, shift, (w, h))
    soft = cv2.GaussianBlur(moved, (0, 0), rng.uniform(0.004, 0.01) * size)
    return 1.0 - rng.uniform(0.25, 0.45) * soft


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
    with the page's holes, a table rim and the page's shadow), and its photo; the same
    ``seed`` gives the same drawing and photo, and each house its own."""
    rng = np.random.default_rng([seed, zlib.crc32(record["name"].encode())])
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

"""The pad style of Task HD's drawings (:class:`~cmn_taichi.maps.sketch_styles.PadStyle`): a
house drawn as a person draws a floor plan for a robot with one broad marker on a squared pad
sheet. The outer walls are thick bands drawn outward from the rooms (thicker along the top and
bottom than on the sides), coloured in with diagonal strokes that leave streaks of paper between
some of them; the inner walls one or two passes of the marker; furniture coloured in the same
way, desks and tables with round bumps for their chairs; a few pillars hung from the outer walls
inside; doorways to the outside cut through the bands. What the drawing covers with its shapes
filled is kept (:attr:`~cmn_taichi.maps.sketch.HouseSketch.solid`), so that its known grid
(:func:`~cmn_taichi.maps.sketch.known_grid`) is the importer's test.
"""

from __future__ import annotations

import cv2
import numpy as np

from cmn_taichi.maps.sketch import (
    FilledSketch,
    _door_as_drawn,
    _erase_across,
    _free_place,
    _furniture_drawn,
    _outer_openings,
    _outer_wall_places,
    _room_bands,
    _warp,
)
from cmn_taichi.maps.sketch_styles import PadStyle

CHAIRED = ("desk", "dining_table")  # drawn with their chairs as bumps along their long sides


def sketch_house_pad(
    record: dict, rng: np.random.Generator, style: PadStyle = PadStyle()
) -> FilledSketch:
    """A person's drawing of the generated house whose sidecar is ``record``, made with a broad
    marker on a pad sheet (the module's description); the stretches between walls are warped
    as :func:`~cmn_taichi.maps.sketch.sketch_house`'s. The ink is the whole sheet."""
    rooms = [np.array(room["bounds"], dtype=float) for room in record["rooms"]]
    inner = float(record["wall_thickness"]["inner"])
    x_knots = _warp([r[[0, 2]] for r in rooms], record["bounds"][0::2], rng, style, inner)
    y_knots = _warp([r[[1, 3]] for r in rooms], record["bounds"][1::2], rng, style, inner)
    width, height = x_knots[1][-1], y_knots[1][-1]
    long_side = style.sheet_px
    short_side = int(round(long_side * style.page_mm[1] / style.page_mm[0]))
    shape = (short_side, long_side) if width >= height else (long_side, short_side)
    mm = long_side / style.page_mm[0]
    thick = rng.uniform(*style.outer_band) * short_side  # the top and bottom bands [px]
    side = thick * rng.uniform(*style.side_band)  # the left and right ones
    scale, left, bottom = _on_pad(width, height, shape, thick, side, rng, style)
    sketch = FilledSketch(
        np.zeros(shape, bool),
        (x_knots[0], left + x_knots[1] * scale),
        (y_knots[0], bottom - y_knots[1] * scale),
        px_per_mm=mm,
        band=rng.uniform(*style.band) * mm,
    )
    sketch.stroke = sketch.band
    solid = np.zeros(shape, np.uint8)  # the shapes as drawn, filled
    outer = _outer_band(sketch, rooms, inner, thick, side, style.wobble * mm, rng)
    _room_bands(solid, sketch, rooms, inner, style, rng)  # the inner walls, one pass each
    reach = sketch.band * (1 + style.band_vary) / 2 + (3 * style.wobble + 1) * mm
    for door in record["doors"]:
        centre, axis, half = _door_as_drawn(
            door, [rooms[i] for i in door["rooms"]], inner, rng, style
        )
        for mask in (outer, solid):  # the walls between rooms lie in the outer band's too
            _erase_across(mask, sketch, centre, axis, half, reach)
        sketch.doors.append({"center": centre, "axis": axis, "width": 2 * half})
    drawn = _furniture_drawn(record, rng, style)
    boxes = [box for _, box in drawn]
    sketch.openings.extend(_outer_openings(rooms, inner, boxes, rng, style))
    doorways = np.zeros(shape, np.uint8)
    for opening in sketch.openings:  # through the band, from the wall's inside face outward
        centre = np.array(opening["center"])
        inward = reach
        outward = max(thick, side) + inner * scale + 4 * style.wobble * mm
        out = opening["normal"][1 - opening["axis"]]  # +1: towards higher world coordinates
        # y grows down the sheet: out of the house is down the sheet where the normal is -y
        towards_high = out > 0 if opening["axis"] == 1 else out < 0
        across = (inward, outward) if towards_high else (outward, inward)
        half = opening["width"] / 2
        for mask in (outer, solid):
            _erase_across(mask, sketch, centre, opening["axis"], half, across)
        _erase_across(doorways, sketch, centre, opening["axis"], half, across, 1)
    angle = rng.uniform(*style.hatch_angle) * rng.choice([-1.0, 1.0])
    stroke = rng.uniform(*style.hatch_stroke) * mm
    streaks = style.streak[0], style.streak[1] * mm, style.streak[2] * mm
    ink = solid.copy()  # the inner walls' bands are solid marker
    _coloured_in(ink, outer, angle, stroke, streaks, rng)
    solid |= outer
    shapes = [_with_chairs(sketch, kind, box, rng, style) for kind, box in drawn]
    shapes += _pillars(sketch, rooms, inner, boxes, rng, style)
    for shape_mask in shapes:
        _coloured_in(ink, shape_mask, angle + rng.normal(0, 4), stroke, streaks, rng)
        solid |= shape_mask
    sketch.ink[:] = ink > 0
    sketch.solid = solid > 0
    sketch.doorways = doorways > 0
    return sketch


def _on_pad(
    width: float,
    height: float,
    shape: tuple[int, int],
    thick: float,
    side: float,
    rng: np.random.Generator,
    style: PadStyle,
) -> tuple[float, float, float]:
    """Where a drawing ``width`` by ``height`` (warped metres) goes on a pad sheet of ``shape``
    (H, W) [px] whose outer bands are ``thick`` px (top, bottom) and ``side`` px (left, right):
    its scale [px per warped metre], its left edge and its bottom [px]. The bands stay clear of
    the holes and the header at the top and of the sheet's edges, and the drawing fills most of
    the sheet, not always all."""
    h, w = shape
    mm = style.sheet_px / style.page_mm[0]
    rim = (3 * style.wobble + 10) * mm  # a margin left on the sheet
    top = (style.hole_mm[2] + style.hole_mm[0] / 2 + 3) * mm + thick + rim  # below the holes
    low, left, right = h - thick - rim, side + rim, w - side - rim
    scale = min((right - left) / width, (low - top) / height) * rng.uniform(0.9, 1.0)
    x0 = left + rng.uniform(0, right - left - width * scale)
    bottom = low - rng.uniform(0, low - top - height * scale)
    return float(scale), float(x0), float(bottom)


def _outer_band(
    sketch: FilledSketch,
    rooms: list[np.ndarray],
    wall: float,
    thick: float,
    side: float,
    wobble: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """The outer walls' band (H, W) uint8: from the rooms' inside faces outward, ``thick`` px
    beyond the walls' middle above and below the house, ``side`` px left and right of it, its
    outer edge ragged by up to twice ``wobble`` px."""
    shape = sketch.ink.shape
    footprint = np.zeros(shape, np.uint8)  # the house to its walls' middle
    inside = np.zeros(shape, np.uint8)  # the rooms to their walls' inside faces
    for room in rooms:
        for mask, grow in ((footprint, wall / 2), (inside, -wall / 2)):
            x0, y0, x1, y1 = room + np.array([-1, -1, 1, 1]) * grow
            xs, ys = sketch.to_sheet(np.array([x0, x1]), np.array([y0, y1]))
            corners = np.array([[xs[0], ys[0]], [xs[1], ys[0]], [xs[1], ys[1]], [xs[0], ys[1]]])
            cv2.fillPoly(mask, [np.round(corners).astype(np.int32)], 1)
    kernel = np.ones((2 * int(round(thick)) + 1, 2 * int(round(side)) + 1), np.uint8)
    grown = cv2.dilate(footprint, kernel)
    depth = cv2.distanceTransform(grown, cv2.DIST_L2, 5)  # from the band's outer edge
    small = rng.uniform(0, 2 * wobble, (shape[0] // 24 + 2, shape[1] // 24 + 2))
    ragged = cv2.GaussianBlur(cv2.resize(small.astype(np.float32), shape[::-1]), (0, 0), 6)
    return ((depth > ragged) & (grown > 0) & (inside == 0)).astype(np.uint8)


def _coloured_in(
    canvas: np.ndarray,
    region: np.ndarray,
    angle: float,
    stroke: float,
    streaks: tuple[float, float, float],
    rng: np.random.Generator,
) -> None:
    """Colour ``region`` (H, W, 0/1) in on ``canvas`` with a broad marker: parallel strokes
    ``stroke`` px wide at ``angle`` degrees to the rows, each a little off its angle, that
    overlap their neighbour but, with chance ``streaks[0]``, leave a streak of paper of
    ``streaks[1:]`` px between them; the strokes end at the region's edge."""
    ys, xs = np.nonzero(region)
    if ys.size == 0:
        return
    x0, y0 = max(xs.min() - 2, 0), max(ys.min() - 2, 0)
    x1, y1 = min(xs.max() + 3, region.shape[1]), min(ys.max() + 3, region.shape[0])
    local = region[y0:y1, x0:x1]
    strokes = np.zeros_like(local)
    normal = np.array([-np.sin(np.radians(angle)), np.cos(np.radians(angle))])
    box = np.array([[0, 0], [x1 - x0, 0], [x1 - x0, y1 - y0], [0, y1 - y0]], float)
    offsets = box @ normal
    centre = box.mean(axis=0)
    span = float(x1 - x0 + y1 - y0)
    thickness = max(int(round(stroke)), 1)
    chance, narrow, wide = streaks
    offset = offsets.min() - stroke / 2
    while offset < offsets.max() + stroke:
        tilt = np.radians(angle + rng.normal(0, 1.0))
        direction = np.array([np.cos(tilt), np.sin(tilt)])
        middle = centre + normal * (offset - centre @ normal)
        a = np.round(middle - direction * span).astype(int)
        b = np.round(middle + direction * span).astype(int)
        cv2.line(strokes, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), 1, thickness)
        gap = rng.uniform(narrow, wide) if rng.random() < chance else -rng.uniform(0, 0.3) * stroke
        offset += stroke + gap
    canvas[y0:y1, x0:x1] |= strokes & local


def _with_chairs(
    sketch: FilledSketch, kind: str, box: np.ndarray, rng: np.random.Generator, style: PadStyle
) -> np.ndarray:
    """A piece of furniture's shape on the sheet (H, W, 0/1): its box [m], and for a desk or
    a table (:data:`CHAIRED`) a row of round bumps, its chairs, along one of its long sides
    (a desk) or both (a table), each ``style.chairs`` across, spaced about 0.7 m."""
    mask = np.zeros(sketch.ink.shape, np.uint8)
    px = np.column_stack(sketch.to_sheet(box[:, 0], box[:, 1]))
    cv2.fillPoly(mask, [np.round(px).astype(np.int32)], 1)
    if kind not in CHAIRED:
        return mask
    lo, hi = box.min(axis=0), box.max(axis=0)
    along = int(np.argmax(hi - lo))  # the long sides run along this axis
    length = float(hi[along] - lo[along])
    count = max(int(round(length / 0.7)), 1)
    sides = [int(rng.integers(2))] if kind == "desk" else [0, 1]
    for which in sides:
        for k in range(count):
            diameter = rng.uniform(*style.chairs)
            centre = np.empty(2)
            centre[along] = lo[along] + (k + 0.5) * length / count
            edge = (lo, hi)[which][1 - along]
            centre[1 - along] = edge + (1 if which else -1) * 0.3 * diameter
            cx, cy = sketch.to_sheet(centre[0], centre[1])
            rx, _ = sketch.to_sheet(centre[0] + diameter / 2, centre[1])
            radius = max(int(round(abs(float(rx) - float(cx)))), 1)
            cv2.circle(mask, (int(round(float(cx))), int(round(float(cy)))), radius, 1, -1)
    return mask


def _pillars(
    sketch: FilledSketch,
    rooms: list[np.ndarray],
    wall: float,
    boxes: list[np.ndarray],
    rng: np.random.Generator,
    style: PadStyle,
) -> list[np.ndarray]:
    """Between ``style.pillars`` pillars hung from the outer walls inside (H, W, 0/1 each):
    squares ``style.pillar`` [m] across against a wall's inside face, clear of its corners, of
    the doorways and of the furniture against it."""
    places = _outer_wall_places(rooms, wall, boxes)
    taken = list(sketch.openings)
    shapes = []
    for _ in range(int(rng.integers(style.pillars[0], style.pillars[1] + 1))):
        size = float(rng.uniform(*style.pillar))
        found = _free_place(places, taken, size, rng)
        if found is None:
            break
        taken.append(found)
        centre = np.array(found["center"]) - np.array(found["normal"]) * (wall + size) / 2
        corners = centre + np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) * size / 2
        mask = np.zeros(sketch.ink.shape, np.uint8)
        px = np.column_stack(sketch.to_sheet(corners[:, 0], corners[:, 1]))
        cv2.fillPoly(mask, [np.round(px).astype(np.int32)], 1)
        shapes.append(mask)
    return shapes

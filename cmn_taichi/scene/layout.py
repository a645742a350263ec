"""The floor plan of a generated house: its rooms, walls and doors, and the floor kept clear in
front of each door for the furniture.

A house is one floor of 3 to 7 rooms (living room, kitchen, bedrooms, bathrooms, corridor) of
11-17 m^2 each in a 5-20 m footprint, sometimes L-shaped: the size of the single-floor Gibson
homes that navigation benchmarks use (median 5 rooms, 66 m^2). The footprint is split like a BSP
tree into rectangular rooms on a 1 cm grid; rooms that share a long enough wall are linked by
doors, first along a random spanning tree of that adjacency (so every room is reachable) and
then a few more for loops. Walls are boxes centred on the room boundaries, as thick as a real
home's (:class:`HouseStyle`), with door openings and lintels. Each room is furnished by its kind
(:mod:`cmn_taichi.scene.furniture`), never in front of a door (:func:`_door_zones`).

World frame: metres, z up, floor at z = 0.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from cmn_taichi.scene.furniture import ROBOT_RADIUS, Box, Rect


@dataclass(frozen=True)
class HouseStyle:
    """The dimensions houses are built to, each a (smallest, largest) range drawn once per house.

    The defaults are those of real homes and build the fixed house set: finished interior walls
    of 0.115-0.13 m (US 2x4 studs with drywall, European 11.5 cm partitions with plaster),
    exterior walls of 0.16-0.30 m (timber frame to masonry), interior doors of 0.70-0.86 m clear
    width (24-34 in leaves) and hallways of 0.95-1.25 m clear width (building codes ask for at
    least 0.91 m). Other values serve sensitivity studies (``scripts/sensitivity.py``); equal
    ends fix a dimension.

    Attributes:
        inner_wall: interior wall thickness [m].
        outer_wall: outer wall thickness [m].
        door_width: door opening [m], on the 0.01 m layout grid.
        hallway_width: clear width of a corridor [m], on the layout grid.
    """

    inner_wall: tuple[float, float] = (0.115, 0.13)
    outer_wall: tuple[float, float] = (0.16, 0.30)
    door_width: tuple[float, float] = (0.70, 0.86)
    hallway_width: tuple[float, float] = (0.95, 1.25)

    @property
    def door_ticks(self) -> tuple[int, int]:
        return _ticks(self.door_width[0]), _ticks(self.door_width[1])

    @property
    def door_end_margin(self) -> int:
        """Ticks kept at each end of a shared wall: half the thickest wall plus a 0.1 m jamb."""
        return math.ceil(round((self.outer_wall[1] / 2 + 0.1) / _TICK, 6))

    @property
    def corridor_ticks(self) -> tuple[int, int]:
        """Corridor width between wall centre lines [ticks]: the clear width plus the thickest
        interior wall, so that no corridor is narrower than ``hallway_width`` allows."""
        return _ticks(self.hallway_width[0] + self.inner_wall[1]), _ticks(
            self.hallway_width[1] + self.inner_wall[1]
        )


@dataclass(frozen=True)
class _Dimensions:
    """One house's draw from its :class:`HouseStyle` [m]."""

    inner_wall: float
    outer_wall: float

    @classmethod
    def draw(cls, rng: np.random.Generator, style: HouseStyle) -> _Dimensions:
        return cls(
            inner_wall=round(float(rng.uniform(*style.inner_wall)), 3),
            outer_wall=round(float(rng.uniform(*style.outer_wall)), 3),
        )


DOOR_HEIGHT = 2.1
"""Top of every door opening; a lintel fills the wall above [m]."""
DOOR_CLEARANCE = 0.8
"""Depth kept free of furniture in front of a door, on both sides [m]."""

ROOM_KINDS = ("living_room", "kitchen", "bedroom", "bathroom", "corridor")


# The layout is drawn on a grid of ticks so that shared walls compare exactly; at 1 cm the walls
# of a house fall anywhere with respect to a coarse map's sample points, as in a real home.
_TICK = 0.01  # [m]
_MIN_ROOM_SIDE = 200  # [ticks]
_NARROW_STRIP_MAX_LENGTH = 450  # [ticks] longest wall of a narrow strip room
_NARROW_STRIP_MAX_EXTRA = 60  # [ticks] a narrow strip is at most this much over the minimum
_HALLWAY = (220, 2.2)  # a room at most this wide [ticks] and this elongated is a hallway
_MIN_CORRIDOR_LENGTH = 500  # [ticks] a corridor is cut only into a cell this long


# --------------------------------------------------------------------------------------------
# Layout: cells (rooms between wall centre lines) on the tick grid, shared walls, doors

TickRect = tuple[int, int, int, int]
_T = TypeVar("_T")


def _four(values: Iterable[_T]) -> tuple[_T, _T, _T, _T]:
    """The four values of a rectangle (``TickRect``, ``Rect``) edited as a list."""
    a, b, c, d = values
    return a, b, c, d


@dataclass(frozen=True)
class _Edge:
    """The wall two cells share: the line ``coord`` across ``axis`` from ``start`` to ``end``.

    ``axis`` 0 means the wall is the plane x = coord; ``low`` is the cell on the smaller side.
    """

    low: int
    high: int
    axis: int
    coord: int
    start: int
    end: int


@dataclass(frozen=True)
class _Door:
    edge: _Edge
    start: int  # along the wall [ticks]
    end: int


@dataclass(frozen=True)
class _Layout:
    cells: list[TickRect]
    kinds: list[str]
    edges: list[_Edge]
    doors: list[_Door]


def _side(rect: TickRect, axis: int) -> int:
    return rect[axis + 2] - rect[axis]


def _area(rect: TickRect) -> int:
    return _side(rect, 0) * _side(rect, 1)


def _split(rect: TickRect, axis: int, at: int) -> tuple[TickRect, TickRect]:
    low, high = list(rect), list(rect)
    low[axis + 2], high[axis] = at, at
    return _four(low), _four(high)


def _draw_footprint(rng: np.random.Generator, rooms: int) -> TickRect:
    """A rectangle of about 11-17 m^2 per room, each side 5-20 m."""
    area = rooms * rng.uniform(11.0, 17.0)
    aspect = rng.uniform(1.0, 1.8)
    long_side = float(np.clip(math.sqrt(area * aspect), 5.5, 19.5))
    short_side = float(np.clip(area / long_side, 5.0, 19.5))
    sides = [round(long_side / _TICK), round(short_side / _TICK)]
    if rng.random() < 0.5:
        sides.reverse()
    return (0, 0, sides[0], sides[1])


def _cut_corner(rng: np.random.Generator, rect: TickRect) -> list[TickRect]:
    """Split across the long side and shorten one half: an L-shaped footprint."""
    axis = 0 if _side(rect, 0) >= _side(rect, 1) else 1
    other = 1 - axis
    at = rect[axis] + round(_side(rect, axis) * rng.uniform(0.4, 0.65))
    halves = list(_split(rect, axis, at))
    which = int(rng.integers(2))
    keep = round(_side(rect, other) * rng.uniform(0.45, 0.75))
    cut = list(halves[which])
    if rng.random() < 0.5:
        cut[other + 2] = cut[other] + keep
    else:
        cut[other] = cut[other + 2] - keep
    halves[which] = _four(cut)
    return halves


def _add_corridor(
    rng: np.random.Generator, cells: list[TickRect], corridor: list[bool], style: HouseStyle
) -> None:
    """Split the largest wide enough cell into room strip | corridor | room strip."""
    narrowest, widest = style.corridor_ticks
    width = int(rng.integers(narrowest, widest + 1))
    fits = [
        i
        for i, c in enumerate(cells)
        if min(_side(c, 0), _side(c, 1)) >= 2 * _MIN_ROOM_SIDE + width
        and max(_side(c, 0), _side(c, 1)) >= _MIN_CORRIDOR_LENGTH
    ]
    if not fits:
        return
    i = max(fits, key=lambda k: (_area(cells[k]), -k))
    rect = cells[i]
    across = 0 if _side(rect, 0) < _side(rect, 1) else 1
    low, high = rect[across] + _MIN_ROOM_SIDE, rect[across + 2] - _MIN_ROOM_SIDE - width
    at = int(rng.integers(low, high + 1))
    first, rest = _split(rect, across, at)
    hall, second = _split(rest, across, at + width)
    cells[i] = first
    cells += [hall, second]
    corridor += [True, False]


def _split_some_cell(rng: np.random.Generator, cells: list[TickRect], corridor: list[bool]) -> bool:
    """Split one cell (large ones more likely) in two; False when no cell can be split."""
    splittable = [
        i
        for i, c in enumerate(cells)
        if not corridor[i] and max(_side(c, 0), _side(c, 1)) >= 2 * _MIN_ROOM_SIDE
    ]
    if not splittable:
        return False
    weights = np.array([_area(cells[i]) for i in splittable], dtype=np.float64) ** 2
    i = splittable[int(rng.choice(len(splittable), p=weights / weights.sum()))]
    rect = cells[i]
    axes = [a for a in (0, 1) if _side(rect, a) >= 2 * _MIN_ROOM_SIDE]
    longest = max(axes, key=lambda a: _side(rect, a))
    nearly_square = max(_side(rect, 0), _side(rect, 1)) < 1.3 * min(_side(rect, 0), _side(rect, 1))
    axis = axes[int(rng.integers(len(axes)))] if nearly_square else longest
    low, high = rect[axis] + _MIN_ROOM_SIDE, rect[axis + 2] - _MIN_ROOM_SIDE
    if _side(rect, 1 - axis) <= _NARROW_STRIP_MAX_LENGTH and rng.random() < 0.4:
        # A narrow strip at one end: room for a bathroom or a small bedroom.
        narrow = int(rng.integers(0, min(_NARROW_STRIP_MAX_EXTRA, high - low) + 1))
        at = low + narrow if rng.random() < 0.5 else high - narrow
    else:
        at = int(rng.integers(low, high + 1))
    cells[i], new = _split(rect, axis, at)
    cells.append(new)
    corridor.append(False)
    return True


def _draw_cells(
    rng: np.random.Generator, rooms: int, style: HouseStyle
) -> tuple[list[TickRect], list[bool]]:
    """BSP-like split of a (maybe L-shaped) footprint into about ``rooms`` cells."""
    cells = [_draw_footprint(rng, rooms)]
    if rooms >= 4 and rng.random() < 0.45:
        cells = _cut_corner(rng, cells[0])
    corridor = [False] * len(cells)
    if rooms >= 5 and rng.random() < 0.55:
        _add_corridor(rng, cells, corridor, style)
    while len(cells) < rooms and _split_some_cell(rng, cells, corridor):
        pass
    return cells, corridor


def _is_hallway(cell: TickRect) -> bool:
    short, long = sorted((_side(cell, 0), _side(cell, 1)))
    return short <= _HALLWAY[0] and long >= _HALLWAY[1] * short


def _assign_kinds(
    rng: np.random.Generator, cells: list[TickRect], corridor: list[bool]
) -> list[str]:
    """Corridors and hallway-shaped rooms: corridor; largest other room: living room;
    smallest: bathroom(s); one of the rest: kitchen; the others: bedrooms."""
    corridor = [
        is_corridor or _is_hallway(c) for c, is_corridor in zip(cells, corridor, strict=True)
    ]
    if all(corridor):
        corridor = [False] * len(cells)
    kinds = ["corridor" if is_corridor else "bedroom" for is_corridor in corridor]
    by_size = sorted(
        (i for i in range(len(cells)) if not corridor[i]), key=lambda i: (-_area(cells[i]), i)
    )
    kinds[by_size[0]] = "living_room"
    rest = by_size[1:]
    bathrooms = 2 if len(rest) >= 6 else 1
    for i in rest[-bathrooms:]:
        kinds[i] = "bathroom"
    middle = rest[:-bathrooms]
    if middle and (len(middle) >= 2 or rng.random() < 0.5):
        kinds[middle[int(rng.integers(len(middle)))]] = "kitchen"
    return kinds


def _shared_edges(cells: list[TickRect]) -> list[_Edge]:
    """Every wall segment two cells share, in a fixed order."""
    edges = []
    for i, a in enumerate(cells):
        for j in range(i + 1, len(cells)):
            b = cells[j]
            for axis in (0, 1):
                if a[axis + 2] == b[axis]:
                    low, high = i, j
                elif b[axis + 2] == a[axis]:
                    low, high = j, i
                else:
                    continue
                other = 1 - axis
                start, end = max(a[other], b[other]), min(a[other + 2], b[other + 2])
                if end > start:
                    edges.append(_Edge(low, high, axis, cells[high][axis], start, end))
    return edges


def _find(parent: list[int], i: int) -> int:
    while parent[i] != i:
        i = parent[i]
    return i


def _place_doors(
    rng: np.random.Generator, kinds: list[str], edges: list[_Edge], style: HouseStyle
) -> list[_Door] | None:
    """Doors on a random spanning tree of the room adjacency, plus a few for loops.

    Bathrooms and bedrooms are kept at the leaves where possible (one door leaves more wall for
    a bed), corridors and living rooms favoured as hubs, and doors are often put near a corner.
    Returns None when the rooms cannot all be linked.
    """
    (narrowest, widest), margin = style.door_ticks, style.door_end_margin
    usable = [e for e in edges if e.end - e.start >= widest + 2 * margin]

    def touches(edge: _Edge, *wanted: str) -> bool:
        return kinds[edge.low] in wanted or kinds[edge.high] in wanted

    weights = rng.random(len(usable))
    for k, edge in enumerate(usable):
        weights[k] += (
            1.0 * touches(edge, "bathroom")
            + 0.5 * touches(edge, "bedroom")
            - 0.5 * touches(edge, "corridor", "living_room")
        )
    parent = list(range(len(kinds)))
    chosen = []
    for k in sorted(range(len(usable)), key=lambda k: (weights[k], k)):
        a, b = _find(parent, usable[k].low), _find(parent, usable[k].high)
        if a != b:
            parent[a] = b
            chosen.append(k)
    if len({_find(parent, i) for i in range(len(kinds))}) != 1:
        return None
    for k, edge in enumerate(usable):
        loop_chance = 0.6 if touches(edge, "corridor") else 0.3
        private = touches(edge, "bathroom", "bedroom")
        if k not in chosen and not private and rng.random() < loop_chance:
            chosen.append(k)
    doors = []
    for k in sorted(chosen):
        edge = usable[k]
        width = int(rng.integers(narrowest, widest + 1))
        first, last = edge.start + margin, edge.end - margin - width
        place = rng.random()
        start = (
            first if place < 0.3 else last if place < 0.6 else int(rng.integers(first, last + 1))
        )
        doors.append(_Door(edge, start, start + width))
    return doors


def _draw_layout(rng: np.random.Generator, style: HouseStyle) -> _Layout:
    """Cells, room kinds and doors; redrawn until every room can be reached."""
    for _ in range(1000):
        cells, corridor = _draw_cells(rng, int(rng.integers(3, 8)), style)
        if len(cells) < 3:
            continue
        kinds = _assign_kinds(rng, cells, corridor)
        edges = _shared_edges(cells)
        doors = _place_doors(rng, kinds, edges, style)
        if doors is not None:
            return _Layout(cells, kinds, edges, doors)
    raise RuntimeError("no connected layout in 1000 draws")


# --------------------------------------------------------------------------------------------
# Rooms and walls in metres


@dataclass(frozen=True)
class _Room:
    """A room: ``cell`` runs to the wall centre lines, ``interior`` to the wall faces, ``floor``
    to the faces of its thinnest wall on each side [m].

    A side that an interior and an outer wall share has its interior at the outer wall's face
    (furniture stays clear of both) and its floor at the interior wall's (the floor meets every
    wall; under the thicker one it lies hidden).
    """

    kind: str
    name: str
    cell: Rect
    interior: Rect
    floor: Rect


@dataclass(frozen=True)
class _Wall:
    """A straight wall: the plane ``coord`` across ``axis`` (0: x = coord), from ``start`` to
    ``end`` along it, with door ``openings`` (intervals along it) [m]."""

    axis: int
    coord: float
    start: float
    end: float
    thickness: float
    openings: tuple[tuple[float, float], ...] = ()


def _m(ticks: int) -> float:
    return ticks * _TICK


def _ticks(metres: float) -> int:
    return round(metres / _TICK)


def _outer_intervals(
    layout: _Layout, cell: int, axis: int, high_side: bool
) -> list[tuple[int, int]]:
    """Parts of one side of a cell that no other cell shares: the outer wall there [ticks]."""
    rect = layout.cells[cell]
    other = 1 - axis
    shared = sorted(
        (e.start, e.end)
        for e in layout.edges
        if e.axis == axis and (e.low == cell if high_side else e.high == cell)
    )
    intervals, cursor = [], rect[other]
    for start, end in shared + [(rect[other + 2], rect[other + 2])]:
        if start > cursor:
            intervals.append((cursor, start))
        cursor = max(cursor, end)
    return intervals


def _rooms(layout: _Layout, dims: _Dimensions) -> list[_Room]:
    """Rooms with names (``bedroom_0``, ...), interiors and floors shrunk by half the wall
    thickness."""
    counts: dict[str, int] = {}
    rooms = []
    for i, (cell, kind) in enumerate(zip(layout.cells, layout.kinds, strict=True)):
        interior, floor = [_m(v) for v in cell], [_m(v) for v in cell]
        for axis in (0, 1):
            for high_side, sign in ((False, 1.0), (True, -1.0)):
                outer = _outer_intervals(layout, i, axis, high_side)
                shared = any(
                    e.axis == axis and (e.low == i if high_side else e.high == i)
                    for e in layout.edges
                )
                k = axis + 2 * high_side
                interior[k] += sign * (dims.outer_wall if outer else dims.inner_wall) / 2
                floor[k] += sign * (dims.inner_wall if shared else dims.outer_wall) / 2
        name = f"{kind}_{counts.get(kind, 0)}"
        counts[kind] = counts.get(kind, 0) + 1
        rooms.append(_Room(kind, name, _four(_m(v) for v in cell), _four(interior), _four(floor)))
    return rooms


def _walls(layout: _Layout, dims: _Dimensions) -> list[_Wall]:
    """Interior walls (one per shared edge, with its doors) and outer walls.

    Outer walls run past a footprint corner by half their thickness, so corners close; where
    two outer walls of neighbouring rooms continue one another they just meet.
    """
    walls = []
    for edge in layout.edges:
        openings = tuple((_m(d.start), _m(d.end)) for d in layout.doors if d.edge == edge)
        walls.append(
            _Wall(
                edge.axis,
                _m(edge.coord),
                _m(edge.start),
                _m(edge.end),
                dims.inner_wall,
                openings,
            )
        )
    outer = []
    for i, cell in enumerate(layout.cells):
        for axis in (0, 1):
            for high_side in (False, True):
                coord = cell[axis + 2] if high_side else cell[axis]
                for start, end in _outer_intervals(layout, i, axis, high_side):
                    outer.append((axis, coord, high_side, start, end))
    starts = {(axis, coord, side, start) for axis, coord, side, start, _ in outer}
    stops = {(axis, coord, side, end) for axis, coord, side, _, end in outer}
    half = dims.outer_wall / 2
    for axis, coord, side, start, end in outer:
        continued_before = (axis, coord, side, start) in stops
        continued_after = (axis, coord, side, end) in starts
        walls.append(
            _Wall(
                axis,
                _m(coord),
                _m(start) - (0.0 if continued_before else half),
                _m(end) + (0.0 if continued_after else half),
                dims.outer_wall,
            )
        )
    return walls


def _wall_box(wall: _Wall, start: float, end: float, bottom: float, top: float) -> Box:
    half = wall.thickness / 2
    if wall.axis == 0:
        return (wall.coord - half, start, bottom, wall.coord + half, end, top)
    return (start, wall.coord - half, bottom, end, wall.coord + half, top)


def _wall_boxes(wall: _Wall, wall_height: float) -> list[Box]:
    """Full-height pieces between the openings (none where an opening reaches the wall's end,
    as where an office's corridors meet), and a lintel over each opening."""
    boxes, cursor = [], wall.start
    for start, end in sorted(wall.openings):
        if start > cursor:
            boxes.append(_wall_box(wall, cursor, start, 0.0, wall_height))
        boxes.append(_wall_box(wall, start, end, DOOR_HEIGHT, wall_height))
        cursor = end
    if wall.end > cursor:
        boxes.append(_wall_box(wall, cursor, wall.end, 0.0, wall_height))
    return boxes


def _door_floors(door: _Door, rooms: list[_Room]) -> list[tuple[int, Rect]]:
    """The floor of a door opening: from the wall's centre line to each room's floor, in that
    room's floor covering."""
    edge = door.edge
    along = (_m(door.start), _m(door.end))
    across = {
        edge.low: (rooms[edge.low].floor[edge.axis + 2], _m(edge.coord)),
        edge.high: (_m(edge.coord), rooms[edge.high].floor[edge.axis]),
    }
    floors = []
    for index, (low, high) in across.items():
        if edge.axis == 0:
            floors.append((index, (low, along[0], high, along[1])))
        else:
            floors.append((index, (along[0], low, along[1], high)))
    return floors


def _door_zones(room_index: int, room: _Room, layout: _Layout) -> list[Rect]:
    """Floor to keep clear in front of each of the room's doors [m]."""
    zones = []
    x0, y0, x1, y1 = room.interior
    for door in layout.doors:
        edge = door.edge
        if room_index not in (edge.low, edge.high):
            continue
        along = (
            max(_m(door.start) - ROBOT_RADIUS, (x0, y0)[1 - edge.axis]),
            min(_m(door.end) + ROBOT_RADIUS, (x1, y1)[1 - edge.axis]),
        )
        if room_index == edge.low:
            across = (room.interior[edge.axis + 2] - DOOR_CLEARANCE, room.interior[edge.axis + 2])
        else:
            across = (room.interior[edge.axis], room.interior[edge.axis] + DOOR_CLEARANCE)
        if edge.axis == 0:
            zones.append((across[0], along[0], across[1], along[1]))
        else:
            zones.append((along[0], across[0], along[1], across[1]))
    return zones

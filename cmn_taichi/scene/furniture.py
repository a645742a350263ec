"""Furniture for the generated houses and offices: pieces built from boxes by room kind, and
their placement in a room.

Each piece is built in a local frame (front at y = 0, back at the largest y) from boxes of named
materials (keys of :func:`cmn_taichi.scene.textures.furniture_surfaces`), some on legs, some
mounted high (kitchen wall cabinets start at :data:`WALL_WAIST`, above the robot), so that what
blocks the robot is not only what the camera sees. Pieces go mostly along the walls, never into
a door's clearance zone, never into each other, and a piece is dropped when it would cut the free
floor of its room (as seen by a robot of radius :data:`ROBOT_RADIUS`) off from the room's doors,
or leave no walkway of :data:`WALKWAY` between two of the room's doors. Open-plan desks and
meeting tables are laid out to their room's size and centred in it, leaving
:data:`OPEN_PLAN_WALKWAY` round and between them; a stair core's flights fill it.
All draws come from the caller's generator, so a seed gives the same furniture.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
from scipy import ndimage

from cmn_taichi.scene import textures

Rect = tuple[float, float, float, float]
"""(x_min, y_min, x_max, y_max) [m]."""
Box = tuple[float, float, float, float, float, float]
"""(x_min, y_min, z_min, x_max, y_max, z_max) [m]."""


class _PointMap(Protocol):
    """A map of a local point (x, y) to another [m]. A protocol, not a ``Callable``, so that
    mypy accepts the lambdas that bind a loop variable as a defaulted third parameter."""

    def __call__(self, x: float, y: float, /) -> tuple[float, float]: ...


ROBOT_RADIUS = 0.1
"""Radius of the robot the free-floor check keeps room for [m]."""
OBSTACLE_BAND = (0.1, 1.5)
"""Heights above the floor where geometry blocks the robot [m]."""
WALL_WAIST = 1.55
"""Bottom of kitchen wall cabinets: above the robot's height, so open underneath [m]."""
WALKWAY = 0.6
"""Clear width kept between a room's doors [m]: the least circulation space of a furnished
home (24 in; design guides ask 0.6 m beside beds and between furniture, 0.9 m preferred)."""
OPEN_PLAN_WALKWAY = 0.9
"""Clear width kept round and between the desk clusters of an open-plan area [m]: an
accessible route (36 in, ADA 403.5.1)."""

_FOOTPRINT_CELL = 0.05  # [m] resolution of the free-floor check
# Passages must be a little wider than the robot, so that grids at other resolutions and
# alignments than this check's still see them open.
_PASSAGE_MARGIN = 0.05  # [m]
_MAX_POCKET_CELLS = 16  # free cells a room may lose to tiny unreachable pockets
_BUILD_ATTEMPTS = 3  # fresh draws of an item's sizes before it is left out
_SPOT_STEP = 0.1  # [m] spacing of the spots tried along a wall
_FREE_TRIES = 30  # random spots tried for a free-standing group
_MAX_FLOOR_CHECKS = 6  # spots that would cut the free floor before a group is given up
_CENTRE_SHIFT = 0.25  # [m] how far a centred group may move off the middle, out of a door's way
_CHAIR_ROOM = 0.51  # [m] a chair (0.46 m deep) pulled up 0.05 m from a table or desk


@dataclass(frozen=True)
class _Part:
    box: Box
    material: str  # a key of textures.furniture_surfaces


@dataclass(frozen=True)
class _Piece:
    """One item of furniture (a bed, a chair): the unit recorded in the house info."""

    kind: str
    parts: tuple[_Part, ...]

    @cached_property
    def footprint(self) -> Rect:
        boxes = np.array([p.box for p in self.parts])
        return (boxes[:, 0].min(), boxes[:, 1].min(), boxes[:, 3].max(), boxes[:, 4].max())

    @cached_property
    def z_range(self) -> tuple[float, float]:
        boxes = np.array([p.box for p in self.parts])
        return (float(boxes[:, 2].min()), float(boxes[:, 5].max()))

    @property
    def is_rug(self) -> bool:
        return self.kind == "rug"

    @property
    def is_obstacle(self) -> bool:
        z_min, z_max = self.z_range
        return z_min < OBSTACLE_BAND[1] and z_max > OBSTACLE_BAND[0]

    def mapped(self, point: _PointMap, dz: float = 0.0) -> _Piece:
        parts = []
        for part in self.parts:
            x0, y0, z0, x1, y1, z1 = part.box
            (ax, ay), (bx, by) = point(x0, y0), point(x1, y1)
            box = (min(ax, bx), min(ay, by), z0 + dz, max(ax, bx), max(ay, by), z1 + dz)
            parts.append(_Part(box, part.material))
        return _Piece(self.kind, tuple(parts))


@dataclass(frozen=True)
class _Group:
    """Pieces placed together (a bed with its nightstands), in a local [0, w] x [0, d] frame."""

    pieces: tuple[_Piece, ...]
    width: float
    depth: float


@dataclass(frozen=True)
class _Space:
    """What a builder may size itself by: the room's clear floor and height [m]."""

    width: float
    depth: float
    wall_height: float


def _group(pieces: list[_Piece]) -> _Group:
    """Shift pieces so the bounding box of all but rugs starts at the local origin.

    Rugs that come with furniture may reach past that box: they are dropped where they do not
    fit, so they do not make the group too large for a room.
    """
    rects = np.array([p.footprint for p in pieces if not p.is_rug] or [p.footprint for p in pieces])
    dx, dy = -rects[:, 0].min(), -rects[:, 1].min()
    shifted = tuple(p.mapped(lambda x, y: (x + dx, y + dy)) for p in pieces)
    return _Group(shifted, float(rects[:, 2].max() + dx), float(rects[:, 3].max() + dy))


def _material(rng: np.random.Generator, role: str) -> str:
    return f"{role}_{int(rng.integers(textures.FURNITURE_SURFACE_COUNTS[role]))}"


def _wood_or_paint(rng: np.random.Generator) -> str:
    return _material(rng, "wood" if rng.random() < 0.6 else "paint")


def _legs(
    x0: float, y0: float, x1: float, y1: float, top: float, size: float, material: str
) -> list[_Part]:
    return [
        _Part((x, y, 0.0, x + size, y + size, top), material)
        for x in (x0, x1 - size)
        for y in (y0, y1 - size)
    ]


def _table(kind: str, width: float, depth: float, height: float, material: str) -> _Piece:
    """A top on four legs, open underneath."""
    top = 0.04
    legs = _legs(0.03, 0.03, width - 0.03, depth - 0.03, height - top, 0.05, material)
    return _Piece(kind, (_Part((0.0, 0.0, height - top, width, depth, height), material), *legs))


def _chair(seat: str, frame: str) -> _Piece:
    """A chair on legs facing -y, its back at the largest y."""
    width, depth, seat_height = 0.44, 0.46, 0.45
    legs = _legs(0.0, 0.0, width, depth, seat_height - 0.04, 0.04, frame)
    return _Piece(
        "chair",
        (
            *legs,
            _Part((0.0, 0.0, seat_height - 0.04, width, depth, seat_height), seat),
            _Part((0.0, depth - 0.05, seat_height, width, depth, 0.9), frame),
        ),
    )


def _cabinet(
    kind: str,
    width: float,
    depth: float,
    height: float,
    body: str,
    front: str,
    doors: int,
    drawers: int = 1,
) -> _Piece:
    """A closed box with a grid of door or drawer fronts on its face."""
    parts = [_Part((0.0, 0.02, 0.0, width, depth, height), body)]
    gap = 0.01
    for col in range(doors):
        for row in range(drawers):
            x0, x1 = width * col / doors + gap, width * (col + 1) / doors - gap
            z0 = 0.06 + (height - 0.09) * row / drawers + gap
            z1 = 0.06 + (height - 0.09) * (row + 1) / drawers - gap
            parts.append(_Part((x0, 0.0, z0, x1, 0.02, z1), front))
    return _Piece(kind, tuple(parts))


def _bed_set(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """Bed (frame, mattress, headboard, cover, pillows) with nightstands and maybe a rug."""
    width = float(rng.choice([0.9, 1.2, 1.4, 1.6] if space.width > 3.0 else [0.9, 1.2]))
    length, frame, cover = 2.05, _wood_or_paint(rng), _material(rng, "fabric")
    head = float(rng.uniform(0.8, 1.1))
    pillows = 1 if width < 1.3 else 2
    pillow_width = (width - 0.1) / pillows - 0.05
    bed = [
        _Part((0.0, 0.0, 0.0, width, length - 0.06, 0.3), frame),
        _Part((0.0, length - 0.06, 0.0, width, length, head), frame),
        _Part((0.03, 0.03, 0.3, width - 0.03, length - 0.08, 0.5), "bedding"),
        _Part((0.0, 0.0, 0.5, width, 0.65 * length, 0.54), cover),
        *(
            _Part((x, length - 0.5, 0.5, x + pillow_width, length - 0.12, 0.62), "bedding")
            for x in 0.075 + np.arange(pillows) * (pillow_width + 0.05)
        ),
    ]
    pieces = [_Piece("bed", tuple(bed))]
    stand = _cabinet("nightstand", 0.45, 0.4, 0.55, frame, _wood_or_paint(rng), 1, 2)
    # A narrow room has space for one nightstand at most.
    chance = 0.75 if min(space.width, space.depth) > width + 1.2 else 0.35
    for x in (-0.5, width + 0.05):
        if rng.random() < chance:
            pieces.append(stand.mapped(lambda px, py, x=x: (px + x, py + length - 0.4)))
    if rng.random() < 0.5:
        rug = (-0.4, -0.5, 0.0, width + 0.4, 1.0, 0.01)
        pieces.append(_Piece("rug", (_Part(rug, _material(rng, "rug")),)))
    return pieces


def _wardrobe(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    width = float(rng.choice([1.0, 1.2, 1.5, 2.0]))
    height = min(2.2, space.wall_height - 0.2)
    doors = 2 if width < 1.4 else 3
    return [
        _cabinet("wardrobe", width, 0.6, height, _wood_or_paint(rng), _wood_or_paint(rng), doors)
    ]


def _dresser(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    width = float(rng.uniform(0.8, 1.3))
    return [_cabinet("dresser", width, 0.45, 0.85, _wood_or_paint(rng), _wood_or_paint(rng), 2, 3)]


def _sideboard(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    width = float(rng.uniform(1.2, 1.8))
    doors = int(rng.integers(2, 5))
    return [
        _cabinet("sideboard", width, 0.45, 0.8, _wood_or_paint(rng), _wood_or_paint(rng), doors)
    ]


def _desk_and_chair(
    width: float, depth: float, height: float, material: str, seat: str
) -> list[_Piece]:
    """A desk on legs, its back at the largest y, with a chair in front of it facing it."""
    desk = _table("desk", width, depth, height, material).mapped(lambda x, y: (x, y + 0.55))
    # The chair faces the desk: turned half round, centred on it.
    chair = _chair(seat, material).mapped(lambda x, y: (width / 2 + 0.22 - x, 0.46 - y))
    return [desk, chair]


def _desk_set(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A desk on legs against the wall with a chair in front of it."""
    width = float(rng.uniform(1.0, 1.4))
    material = _wood_or_paint(rng)
    return _desk_and_chair(width, 0.6, 0.75, material, _material(rng, "fabric"))


def _office_desk(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """An office desk against the wall (1.4-1.8 x 0.8 m, 0.74 m high: EN 527-1's fixed-height
    desks) with its chair."""
    width = float(rng.choice([1.4, 1.6, 1.8]))
    material = _wood_or_paint(rng)
    return _desk_and_chair(width, 0.8, 0.74, material, _material(rng, "fabric"))


def _desk_clusters(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """Clusters of office desks (two rows facing each other, or one row) with a chair at
    each, on a grid that leaves :data:`OPEN_PLAN_WALKWAY` between the clusters and round them:
    the clusters (of 1-3 desks a row, either way round) that seat the most; none where not
    one desk fits."""
    desk_width, desk_depth = float(rng.choice([1.4, 1.6])), 0.8
    material, seat = _wood_or_paint(rng), _material(rng, "fabric")
    walk = OPEN_PLAN_WALKWAY
    usable = (space.width - 2 * walk, space.depth - 2 * walk)
    best: tuple[int, int, int, bool, int, int] | None = None
    for rows in (2, 1):
        for cols in (3, 2, 1):
            for along_x in (True, False):
                size = (cols * desk_width, rows * (desk_depth + _CHAIR_ROOM))
                fw, fd = size if along_x else size[::-1]
                nx, ny = (
                    max(0, math.floor((u + walk) / (f + walk)))
                    for u, f in zip(usable, (fw, fd), strict=True)
                )
                seats = nx * ny * rows * cols
                if seats and (best is None or seats > best[0]):
                    best = (seats, rows, cols, along_x, nx, ny)
    if best is None:
        return []
    _, rows, cols, along_x, nx, ny = best
    cluster: list[_Piece] = []
    for col in range(cols):
        x = col * desk_width
        for row in range(rows):
            # the first row's chairs at y = 0 face +y; the second row's desks back onto it
            desk_y = _CHAIR_ROOM + row * desk_depth
            desk = _table("desk", desk_width, desk_depth, 0.74, material)
            cluster.append(desk.mapped(lambda px, py, x=x, y=desk_y: (px + x, py + y)))
            chair = _chair(seat, material)
            if row == 0:
                cx = x + desk_width / 2 + 0.22
                cluster.append(chair.mapped(lambda px, py, cx=cx: (cx - px, 0.46 - py)))
            else:
                cx, cy = x + desk_width / 2 - 0.22, desk_y + desk_depth + 0.05
                cluster.append(chair.mapped(lambda px, py, cx=cx, cy=cy: (px + cx, py + cy)))
    if not along_x:
        cluster = [p.mapped(lambda px, py: (py, px)) for p in cluster]
    unit = _group(cluster)
    pitch_x, pitch_y = unit.width + walk, unit.depth + walk
    return [
        piece.mapped(lambda px, py, i=i, j=j: (px + i * pitch_x, py + j * pitch_y))
        for i in range(nx)
        for j in range(ny)
        for piece in unit.pieces
    ]


def _bookcase(rng: np.random.Generator, space: _Space, height: float | None = None) -> list[_Piece]:
    """Sides, back, shelves, and rows of books of a few colours on each shelf."""
    width = float(rng.choice([0.6, 0.8, 1.0, 1.2]))
    height = float(rng.uniform(1.8, 2.1)) if height is None else height
    depth, board, frame = 0.32, 0.02, _wood_or_paint(rng)
    levels = max(2, int((height - 0.08) / 0.38))
    pitch = (height - 0.08) / levels
    parts = [
        _Part((0.0, 0.0, 0.0, board, depth, height), frame),
        _Part((width - board, 0.0, 0.0, width, depth, height), frame),
        _Part((board, depth - board, 0.0, width - board, depth, height), frame),
        _Part((board, 0.0, 0.0, width - board, depth - board, 0.06), frame),
    ]
    for level in range(levels + 1):
        z = 0.06 + level * pitch - (board if level == levels else 0.0)
        parts.append(_Part((board, 0.0, z, width - board, depth - board, z + board), frame))
        if level == levels:
            break
        x = board + float(rng.uniform(0.0, 0.1))
        while True:
            book_width = float(rng.uniform(0.1, 0.35))
            if x + book_width > width - board - 0.01:
                break
            top = z + board + float(rng.uniform(0.16, min(0.3, pitch - 0.06)))
            parts.append(
                _Part(
                    (
                        x,
                        depth - board - float(rng.uniform(0.2, 0.26)),
                        z + board,
                        x + book_width,
                        depth - board,
                        top,
                    ),
                    _material(rng, "book"),
                )
            )
            x += book_width + float(rng.uniform(0.0, 0.12))
    return [_Piece("bookcase" if height > 1.5 else "shelf", tuple(parts))]


def _low_shelf(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    return _bookcase(rng, space, height=float(rng.uniform(0.8, 1.2)))


def _sofa(kind: str, width: float, fabric: str) -> _Piece:
    """Base, seat cushions, back and arms."""
    depth, arm, back = 0.9, 0.18, 0.22
    seats = max(1, round((width - 2 * arm) / 0.6))
    seat_width = (width - 2 * arm) / seats
    cushions = [
        _Part(
            (
                arm + k * seat_width + 0.005,
                0.02,
                0.3,
                arm + (k + 1) * seat_width - 0.005,
                depth - back,
                0.45,
            ),
            fabric,
        )
        for k in range(seats)
    ]
    return _Piece(
        kind,
        (
            _Part((arm, 0.0, 0.0, width - arm, depth, 0.3), fabric),
            _Part((arm, depth - back, 0.3, width - arm, depth, 0.85), fabric),
            _Part((0.0, 0.0, 0.0, arm, depth, 0.62), fabric),
            _Part((width - arm, 0.0, 0.0, width, depth, 0.62), fabric),
            *cushions,
        ),
    )


def _sofa_set(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A sofa against the wall, a coffee table in front of it, usually a rug under the table."""
    width = float(rng.uniform(1.6, 2.4))
    sofa = _sofa("sofa", width, _material(rng, "fabric"))
    table_width, table_depth = float(rng.uniform(0.9, 1.2)), float(rng.uniform(0.5, 0.6))
    table_front = -0.4 - table_depth
    table = _table("coffee_table", table_width, table_depth, 0.42, _wood_or_paint(rng))
    table = table.mapped(lambda x, y: (x + (width - table_width) / 2, y + table_front))
    pieces = [sofa, table]
    if rng.random() < 0.8:
        rug = (
            width / 2 - table_width / 2 - 0.5,
            table_front - 0.5,
            0.0,
            width / 2 + table_width / 2 + 0.5,
            0.1,
            0.01,
        )
        pieces.append(_Piece("rug", (_Part(rug, _material(rng, "rug")),)))
    return pieces


def _armchair(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    return [_sofa("armchair", float(rng.uniform(0.8, 0.95)), _material(rng, "fabric"))]


def _tv_stand(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A low cabinet with a flat screen standing on it."""
    width = float(rng.uniform(1.2, 1.8))
    stand = _cabinet("tv_stand", width, 0.45, 0.5, _wood_or_paint(rng), _wood_or_paint(rng), 2)
    screen = float(rng.uniform(0.8, min(1.4, width - 0.2)))
    x0 = (width - screen) / 2
    tv = (
        _Part((width / 2 - 0.15, 0.2, 0.5, width / 2 + 0.15, 0.35, 0.55), "dark"),
        _Part((x0, 0.25, 0.55, x0 + screen, 0.3, 0.55 + 0.5625 * screen), "dark"),
    )
    return [_Piece("tv_stand", stand.parts + tv)]


def _seated_table(
    kind: str, width: float, depth: float, material: str, seat: str, ends: bool
) -> list[_Piece]:
    """A table on legs with chairs on its long sides, one per 0.6 m, and at its ``ends``,
    facing it."""
    pieces = [_table(kind, width, depth, 0.75, material)]
    per_side = max(1, int(width / 0.6))
    chair = _chair(seat, material)
    for k in range(per_side):
        x = width * (k + 0.5) / per_side - 0.22
        pieces.append(chair.mapped(lambda cx, cy, x=x: (cx + x, cy + depth + 0.05)))
        pieces.append(chair.mapped(lambda cx, cy, x=x: (x + 0.44 - cx, -0.05 - cy)))
    if ends:
        y = depth / 2 - 0.22
        pieces.append(chair.mapped(lambda cx, cy: (-0.05 - cy, y + cx)))
        pieces.append(chair.mapped(lambda cx, cy: (width + 0.05 + cy, y + 0.44 - cx)))
    return pieces


def _dining_set(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A table on legs with chairs on its long sides (and maybe its ends), facing it."""
    width = float(rng.uniform(1.2, 1.8)) if space.width * space.depth > 14 else 0.9
    depth = float(rng.uniform(0.8, 0.95))
    material, seat = _wood_or_paint(rng), _material(rng, "fabric")
    ends = width >= 1.5 and rng.random() < 0.5
    return _seated_table("dining_table", width, depth, material, seat, ends)


def _meeting_table(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A meeting table along the room's long side, 1.2-4.8 m by 0.8-1.2 m, as large as leaves
    a chair and :data:`WALKWAY` round it, with chairs round it; none in a room too small for
    one."""
    long_side, short_side = max(space.width, space.depth), min(space.width, space.depth)
    around = 2 * (_CHAIR_ROOM + 0.05 + WALKWAY)
    width, depth = min(4.8, long_side - around), min(1.2, short_side - around)
    if width < 1.2 or depth < 0.8:
        return []
    material, seat = _wood_or_paint(rng), _material(rng, "fabric")
    pieces = _seated_table("meeting_table", width, depth, material, seat, ends=width >= 2.4)
    if space.depth > space.width:
        pieces = [p.mapped(lambda x, y: (y, x)) for p in pieces]
    return pieces


def _kitchen_run(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """Counter (cabinets, stone top, sink, hob), wall cabinets above it, maybe a fridge."""
    length = float(np.clip(rng.uniform(0.35, 0.85) * max(space.width, space.depth), 1.2, 3.6))
    depth, body, front = 0.62, _material(rng, "paint"), _wood_or_paint(rng)
    doors = max(2, round(length / 0.6))
    counter = _cabinet("counter", length, depth - 0.03, 0.86, body, front, doors)
    counter = counter.mapped(lambda x, y: (x, y + 0.03))
    sink = float(rng.uniform(0.1, length - 0.7))
    hob = sink + 0.7 if sink + 1.4 < length else sink - 0.7
    top: tuple[_Part, ...] = (
        _Part((0.0, 0.0, 0.86, length, depth, 0.9), "stone"),
        _Part((sink, 0.12, 0.9, sink + 0.6, 0.5, 0.905), "metal"),
    )
    if hob >= 0.0:
        top += (_Part((hob, 0.08, 0.9, hob + 0.6, 0.55, 0.91), "dark"),)
    pieces = [_Piece("counter", counter.parts + top)]
    cabinet_top = min(2.25, space.wall_height - 0.15)
    wall = _cabinet("wall_cabinet", length, 0.35, cabinet_top - WALL_WAIST, body, front, doors)
    pieces.append(wall.mapped(lambda x, y: (x, y + depth - 0.35), dz=WALL_WAIST))
    if rng.random() < 0.8:
        x = length + 0.02 if rng.random() < 0.5 else -0.72
        shell = _material(rng, "paint") if rng.random() < 0.3 else "metal"
        fridge = (
            _Part((x, 0.0, 0.0, x + 0.7, 0.7, 1.2), shell),
            _Part((x, 0.01, 1.2, x + 0.7, 0.7, 1.22), "dark"),
            _Part((x, 0.0, 1.22, x + 0.7, 0.7, 1.85), shell),
        )
        pieces.append(_Piece("fridge", fridge).mapped(lambda px, py: (px, py - 0.08)))
    return pieces


def _bathtub(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A tub with a floor and four rims, open on top."""
    width, depth, height, rim = float(rng.uniform(1.5, 1.7)), 0.72, 0.55, 0.07
    return [
        _Piece(
            "bathtub",
            (
                _Part((0.0, 0.0, 0.0, width, depth, 0.15), "white"),
                _Part((0.0, 0.0, 0.15, width, rim, height), "white"),
                _Part((0.0, depth - rim, 0.15, width, depth, height), "white"),
                _Part((0.0, rim, 0.15, rim, depth - rim, height), "white"),
                _Part((width - rim, rim, 0.15, width, depth - rim, height), "white"),
            ),
        )
    ]


def _toilet(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    return [
        _Piece(
            "toilet",
            (
                _Part((0.1, 0.1, 0.0, 0.3, 0.45, 0.38), "white"),
                _Part((0.02, 0.0, 0.38, 0.38, 0.5, 0.43), "white"),
                _Part((0.0, 0.5, 0.0, 0.4, 0.68, 0.8), "white"),
            ),
        )
    ]


def _sink_cabinet(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A vanity cabinet with a basin, and a mirror on the wall above it."""
    width = float(rng.uniform(0.6, 1.0))
    cabinet = _cabinet(
        "sink_cabinet", width, 0.5, 0.82, _wood_or_paint(rng), _wood_or_paint(rng), 2
    )
    basin = width / 2 - 0.22
    extra = (
        _Part((0.0, 0.0, 0.82, width, 0.5, 0.86), "white"),
        _Part((basin, 0.08, 0.86, basin + 0.44, 0.42, 0.92), "white"),
        _Part((0.05, 0.48, 1.2, width - 0.05, 0.5, 1.9), "mirror"),
    )
    return [_Piece("sink_cabinet", cabinet.parts + extra)]


def _cubicles(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A row of WC cubicles (0.85-1.0 m by 1.5 m) against a wall: a toilet at the back of each,
    partitions between them from 0.15 m to 2.0 m above the floor, fronts open (doors standing
    open); up to four, and no more than the longest wall holds beside a door's clearance."""
    width, depth, panel = float(rng.uniform(0.85, 1.0)), 1.5, 0.025
    most = min(4, int((max(space.width, space.depth) - 1.0 - panel) // width))
    if most < 1:
        return []
    count = int(rng.integers(max(1, most - 2), most + 1))
    pieces = [
        _Piece(
            "partition", (_Part((k * width, 0.0, 0.15, k * width + panel, depth, 2.0), "white"),)
        )
        for k in range(count + 1)
    ]
    (toilet,) = _toilet(rng, space)
    for k in range(count):
        x = k * width + panel + (width - panel - 0.4) / 2
        pieces.append(toilet.mapped(lambda px, py, x=x: (px + x, py + depth - 0.68)))
    return pieces


def _stairs(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """The flights of a stair core, filling it: a dog-leg whose first flight rises from the
    floor along one half of the core to a landing across its far end (at half the ceiling
    height), and whose second flight climbs back along the other half to the ceiling. Treads
    of about 0.28 m with dark nosings, each a block down to the floor, on a base whose top
    (0.15 m up) covers the whole core: a concrete stair, none of whose core is free floor."""
    long_side, short_side = max(space.width, space.depth), min(space.width, space.depth)
    landing = min(1.5, 0.3 * long_side)
    run = long_side - landing
    steps = max(3, round(run / 0.28))
    going, landing_height = run / steps, space.wall_height / 2
    rise = landing_height / steps
    half = short_side / 2
    parts = [
        _Part((0.0, 0.0, 0.0, short_side, long_side, 0.15), "stone"),
        _Part((0.0, run, 0.0, short_side, long_side, landing_height), "stone"),
    ]
    nosing = (0.05, 0.005)  # [m] a dark strip along each tread's front edge, and its height
    for i in range(steps):
        top, front = (i + 1) * rise, i * going
        parts.append(_Part((0.0, front, 0.0, half, front + going, top), "stone"))
        parts.append(_Part((0.0, front, top, half, front + nosing[0], top + nosing[1]), "dark"))
        top, front = landing_height + (i + 1) * rise, run - i * going
        parts.append(_Part((half, front - going, 0.0, short_side, front, top), "stone"))
        box = (half, front - nosing[0], top, short_side, front, top + nosing[1])
        parts.append(_Part(box, "dark"))
    stairs = _Piece("stairs", tuple(parts))
    if space.width > space.depth:
        stairs = stairs.mapped(lambda x, y: (y, x))
    return [stairs]


def _tall_cabinet(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    width = float(rng.uniform(0.4, 0.6))
    return [_cabinet("cabinet", width, 0.35, 1.8, _wood_or_paint(rng), _wood_or_paint(rng), 1)]


def _console(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    width = float(rng.uniform(0.8, 1.2))
    return [_table("console_table", width, 0.35, 0.8, _wood_or_paint(rng))]


def _plant(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    crown = float(rng.uniform(1.0, 1.5))
    return [
        _Piece(
            "plant",
            (
                _Part((0.05, 0.05, 0.0, 0.35, 0.35, 0.35), "pot"),
                _Part((0.0, 0.0, 0.35, 0.4, 0.4, 0.8), "leaves"),
                _Part((0.08, 0.08, 0.8, 0.32, 0.32, crown), "leaves"),
            ),
        )
    ]


def _rug(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    """A flat rug (1 cm), a runner in corridors."""
    width = float(rng.uniform(0.5, 0.8) * space.width)
    depth = float(rng.uniform(0.5, 0.8) * space.depth)
    return [_Piece("rug", (_Part((0.0, 0.0, 0.0, width, depth, 0.01), _material(rng, "rug")),))]


def _bath_mat(rng: np.random.Generator, space: _Space) -> list[_Piece]:
    return [_Piece("rug", (_Part((0.0, 0.0, 0.0, 0.8, 0.5, 0.01), _material(rng, "rug")),))]


Builder = Callable[[np.random.Generator, _Space], list[_Piece]]

_FURNISHING: dict[str, list[tuple[Builder, str, float]]] = {
    # room kind: (builder, placement, probability), biggest items first
    "living_room": [
        (_sofa_set, "wall", 1.0),
        (_tv_stand, "wall", 0.8),
        (_dining_set, "free", 0.4),
        (_armchair, "wall", 0.5),
        (_bookcase, "wall", 0.6),
        (_sideboard, "wall", 0.4),
        (_low_shelf, "wall", 0.3),
        (_plant, "corner", 0.6),
        (_plant, "corner", 0.3),
    ],
    "bedroom": [
        (_bed_set, "wall", 1.0),
        (_wardrobe, "wall", 0.8),
        (_desk_set, "wall", 0.5),
        (_dresser, "wall", 0.5),
        (_bookcase, "wall", 0.3),
        (_plant, "corner", 0.3),
    ],
    "kitchen": [
        (_kitchen_run, "wall", 1.0),
        (_dining_set, "free", 0.6),
        (_low_shelf, "wall", 0.3),
        (_tall_cabinet, "wall", 0.3),
        (_plant, "corner", 0.2),
    ],
    "bathroom": [
        (_bathtub, "corner", 0.8),
        (_toilet, "wall", 1.0),
        (_sink_cabinet, "wall", 1.0),
        (_tall_cabinet, "wall", 0.4),
        (_bath_mat, "free", 0.5),
    ],
    "corridor": [
        (_rug, "free", 0.5),
        (_console, "wall", 0.4),
        (_low_shelf, "wall", 0.3),
        (_plant, "corner", 0.3),
    ],
    # offices (cmn_taichi.scene.office_layout)
    "cellular_office": [
        (_office_desk, "wall", 1.0),
        (_tall_cabinet, "wall", 1.0),
        (_low_shelf, "wall", 0.5),
        (_plant, "corner", 0.3),
    ],
    "open_plan": [(_desk_clusters, "centre", 1.0)],
    "meeting_room": [
        (_meeting_table, "centre", 1.0),
        (_tv_stand, "wall", 0.5),
        (_sideboard, "wall", 0.3),
        (_plant, "corner", 0.4),
    ],
    "toilets": [
        (_cubicles, "wall", 1.0),
        (_sink_cabinet, "wall", 1.0),
        (_sink_cabinet, "wall", 0.6),
    ],
    "stair_core": [(_stairs, "corner", 1.0)],
    "office_corridor": [],  # an escape route, kept clear (fire codes)
}


def _overlap(a: Rect, b: Rect, eps: float = 1e-9) -> bool:
    return a[0] < b[2] - eps and b[0] < a[2] - eps and a[1] < b[3] - eps and b[1] < a[3] - eps


def _inside(a: Rect, b: Rect, eps: float = 1e-9) -> bool:
    return a[0] >= b[0] - eps and a[1] >= b[1] - eps and a[2] <= b[2] + eps and a[3] <= b[3] + eps


def _robot_disk(radius: float, cell: float) -> np.ndarray:
    r = int(round(radius / cell))
    offsets = np.arange(-r, r + 1)
    return offsets[:, None] ** 2 + offsets[None, :] ** 2 <= r * r


def _cell_span(low: float, high: float, origin: float) -> slice:
    """Indices of the free-floor cells that [low, high] touches, cells starting at origin."""
    first = math.floor((low - origin) / _FOOTPRINT_CELL + 1e-9)
    return slice(max(0, first), math.ceil((high - origin) / _FOOTPRINT_CELL - 1e-9))


class _Furnisher:
    """Places furniture groups in one room: inside it, clear of doors and of each other, and
    keeping the room's free floor (for a robot of :data:`ROBOT_RADIUS`) joined to its doors."""

    def __init__(self, interior: Rect, door_zones: list[Rect], strict: bool):
        self.interior = interior
        self.door_zones = door_zones
        self.strict = strict
        self.pieces: list[_Piece] = []
        x0, y0, x1, y1 = interior
        shape = (
            math.ceil((y1 - y0) / _FOOTPRINT_CELL - 1e-9),
            math.ceil((x1 - x0) / _FOOTPRINT_CELL - 1e-9),
        )
        self.blocked = np.zeros(shape, dtype=bool)
        self.doorways = np.zeros(shape, dtype=bool)
        for zone in door_zones:
            self.doorways[self._cells(zone)] = True
        self.disk = _robot_disk(ROBOT_RADIUS + _PASSAGE_MARGIN, _FOOTPRINT_CELL)
        self.robot = _robot_disk(ROBOT_RADIUS, _FOOTPRINT_CELL)
        self.person = _robot_disk(WALKWAY / 2, _FOOTPRINT_CELL)

    def _cells(self, rect: Rect) -> tuple[slice, slice]:
        """Grid cells (rows along y, columns along x) a rectangle touches."""
        return (
            _cell_span(rect[1], rect[3], self.interior[1]),
            _cell_span(rect[0], rect[2], self.interior[0]),
        )

    def place(self, rng: np.random.Generator, group: _Group, mode: str) -> bool:
        """Put ``group`` at a random spot that fits (``mode``: wall, corner, free or centre).

        A rug that does not fit is left out rather than the whole group.
        """
        floor_checks = 0
        for turns, fx, fy in self._spots(rng, group, mode):
            candidate = self._turned(group, turns, fx, fy)
            pieces = [p for p in candidate if not p.is_rug or self._rug_fits(p)]
            if not pieces or not self._clear(pieces):
                continue
            if not self._floor_stays_joined(pieces):
                floor_checks += 1
                if floor_checks == _MAX_FLOOR_CHECKS:
                    return False
                continue
            for piece in pieces:
                if piece.is_obstacle:
                    self.blocked[self._cells(piece.footprint)] = True
            self.pieces += pieces
            return True
        return False

    def _spots(
        self, rng: np.random.Generator, group: _Group, mode: str
    ) -> list[tuple[int, float, float]]:
        """Candidate (turns, x, y) placements in random order; see :meth:`_turned`.

        ``wall``: back against a wall, every :data:`_SPOT_STEP` along it; ``corner``: back
        against a wall and a side against another; ``free``: anywhere, at random; ``centre``:
        as built, in the middle of the room, or else up to :data:`_CENTRE_SHIFT` off it (out
        of a door's way), for groups laid out to the room's size.
        """
        x0, y0, x1, y1 = self.interior
        w, d = group.width, group.depth
        spots = []
        if mode == "centre":
            cx, cy = (x0 + x1 - w) / 2, (y0 + y1 - d) / 2
            sx, sy = (
                min(_CENTRE_SHIFT, max(0.0, (x1 - x0 - w) / 2)),
                min(_CENTRE_SHIFT, max(0.0, (y1 - y0 - d) / 2)),
            )
            return [(0, cx + i * sx, cy + j * sy) for i in (0, -1, 1) for j in (0, -1, 1)]
        if mode == "free":
            for _ in range(_FREE_TRIES):
                turns = int(rng.integers(4))
                fw, fd = (w, d) if turns % 2 == 0 else (d, w)
                slack_x, slack_y = x1 - x0 - fw, y1 - y0 - fd
                if slack_x >= 0 and slack_y >= 0:
                    # Keep a walkway round free-standing groups where the room allows.
                    margin_x, margin_y = min(0.5, slack_x / 2), min(0.5, slack_y / 2)
                    fx = x0 + float(rng.uniform(margin_x, slack_x - margin_x))
                    fy = y0 + float(rng.uniform(margin_y, slack_y - margin_y))
                    spots.append((turns, fx, fy))
            return spots
        for turns in range(4):
            # turns: the wall the group's back goes against: 0 north, 1 west, 2 south, 3 east.
            length = (x1 - x0) if turns % 2 == 0 else (y1 - y0)
            room_depth = (y1 - y0) if turns % 2 == 0 else (x1 - x0)
            if w > length or d > room_depth:
                continue
            along = [0.0, length - w]
            if mode == "wall":
                along += np.arange(_SPOT_STEP, length - w, _SPOT_STEP).tolist()
            for t in along:
                corner = {
                    0: (x0 + t, y1 - d),
                    1: (x0, y0 + t),
                    2: (x0 + t, y0),
                    3: (x1 - d, y0 + t),
                }
                spots.append((turns, *corner[turns]))
        return [spots[k] for k in rng.permutation(len(spots)).tolist()]

    @staticmethod
    def _turned(group: _Group, turns: int, fx: float, fy: float) -> list[_Piece]:
        """The group turned by ``turns`` quarter turns anticlockwise (its back from north to
        west, south, east), its footprint's lower corner at (fx, fy)."""
        w, d = group.width, group.depth
        maps = {
            0: lambda x, y: (fx + x, fy + y),
            1: lambda x, y: (fx + d - y, fy + x),
            2: lambda x, y: (fx + w - x, fy + d - y),
            3: lambda x, y: (fx + y, fy + w - x),
        }
        return [piece.mapped(maps[turns]) for piece in group.pieces]

    def _rug_fits(self, rug: _Piece) -> bool:
        """Inside the room and off other rugs (rugs may lie under furniture and doors)."""
        rect = rug.footprint
        return _inside(rect, self.interior) and not any(
            o.is_rug and _overlap(rect, o.footprint) for o in self.pieces
        )

    def _clear(self, pieces: list[_Piece]) -> bool:
        """Whether pieces other than rugs lie inside the room, off the doorways and off other
        furniture at the same heights."""
        for piece in pieces:
            rect = piece.footprint
            if piece.is_rug:
                continue
            if not _inside(rect, self.interior):
                return False
            if any(_overlap(rect, zone) for zone in self.door_zones):
                return False
            low, high = piece.z_range
            for other in self.pieces:
                other_low, other_high = other.z_range
                if not other.is_rug and low < other_high and other_low < high:
                    if _overlap(rect, other.footprint):
                        return False
        return True

    def _floor_stays_joined(self, pieces: list[_Piece]) -> bool:
        """Whether the robot could still reach all free floor of the room from its doors (a room
        without doors, a stair core, has none to reach)."""
        obstacles = [p for p in pieces if p.is_obstacle]
        if not obstacles or not self.door_zones:
            return True
        blocked = self.blocked.copy()
        for piece in obstacles:
            blocked[self._cells(piece.footprint)] = True
        free = ~ndimage.binary_dilation(blocked, structure=self.disk, border_value=1)
        labels, _ = ndimage.label(free)
        reached = np.unique(labels[self.doorways & free])
        reached = reached[reached > 0]
        if len(reached) != 1:
            return False
        pockets = 0 if self.strict else _MAX_POCKET_CELLS
        if int(free.sum() - (labels == reached[0]).sum()) > pockets:
            return False
        if self.strict and not self._one_piece_for_the_robot(blocked):
            return False
        return self._doors_stay_linked(blocked)

    def _one_piece_for_the_robot(self, blocked: np.ndarray) -> bool:
        """Whether the free floor of a robot of :data:`ROBOT_RADIUS` itself (no passage
        margin: slots too narrow for the check above, yet wide enough for its centre) is one
        piece that reaches the doors."""
        free = ~ndimage.binary_dilation(blocked, structure=self.robot, border_value=1)
        labels, count = ndimage.label(free)
        return count == 1 and bool((labels[self.doorways] == 1).any())

    def _doors_stay_linked(self, blocked: np.ndarray) -> bool:
        """Whether a walkway of :data:`WALKWAY` still joins every door of the room."""
        if len(self.door_zones) < 2:
            return True
        walkable = ~ndimage.binary_dilation(blocked, structure=self.person, border_value=1)
        labels, _ = ndimage.label(walkable)
        pieces = []
        for zone in self.door_zones:
            at_door = labels[self._cells(zone)]
            pieces.append(set(np.unique(at_door[at_door > 0]).tolist()))
        return bool(set.intersection(*pieces))


def furnish(
    rng: np.random.Generator,
    kind: str,
    interior: Rect,
    zones: list[Rect],
    wall_height: float,
    strict: bool = False,
) -> list[_Piece]:
    """Furniture for a room of ``kind`` whose floor between the wall faces is ``interior``,
    keeping ``zones`` (door clearances) free; items that do not fit are left out. A house's
    room may lose a few cells of free floor to tiny pockets cut off from its doors; a
    ``strict`` room (an office's) none, at the robot's own radius too."""
    x0, y0, x1, y1 = interior
    space = _Space(x1 - x0, y1 - y0, wall_height)
    furnisher = _Furnisher(interior, zones, strict)
    for builder, mode, probability in _FURNISHING[kind]:
        if rng.random() >= probability:
            continue
        for _ in range(_BUILD_ATTEMPTS):
            pieces = builder(rng, space)
            if not pieces:  # the room is too small for it
                break
            if furnisher.place(rng, _group(pieces), mode):
                break
    return furnisher.pieces

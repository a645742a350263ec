"""The floor plan of a generated office building: one storey of rooms along corridors, as the
same cells, walls and doors a house's plan is made of (:class:`~cmn_taichi.scene.layout._Layout`),
so that its rooms, walls, door openings, meshes and furniture are built as a house's are.

A storey is planned as office floors are (the facts, and where they come from, are in
:class:`OfficeStyle`): a rectangular floor plate with a band of rooms along each facade, as deep
as a cellular office, and corridors inside the bands. Two plans:

- double-loaded: one corridor down the middle of a slab 10-14 m deep, rooms on both sides, a
  stair core at each end of the building;
- ring: a corridor round a central core (stair cores, toilets, meeting rooms and windowless
  open-plan areas), rooms along the four facades; the ring's four legs meet through openings
  as wide as the corridor (a bulkhead over each, where a held-open fire door's frame would be).

Each facade band is cut into bays on the building's planning grid: runs of identical cellular
offices (the same width, depth and door, and furnished alike), broken by open-plan areas,
meeting rooms, toilets and stair cores. Every room but a stair core has a door onto a corridor,
all doors of one width; a stair core is walled all round with no door on this storey (its
flights fill it, :mod:`cmn_taichi.scene.furniture`).

World frame: metres, z up, floor at z = 0; the plan lies on the 0.01 m tick grid of
:mod:`cmn_taichi.scene.layout`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cmn_taichi.scene.layout import (
    _TICK,
    TickRect,
    _Dimensions,
    _Door,
    _Edge,
    _Layout,
    _m,
    _shared_edges,
    _ticks,
)

CORRIDOR = "office_corridor"
OFFICE_KINDS = ("cellular_office", "open_plan", "meeting_room", "toilets", "stair_core", CORRIDOR)
PLANS = ("double_loaded", "ring")


@dataclass(frozen=True)
class OfficeStyle:
    """The dimensions office storeys are built to, each a (smallest, largest) range drawn once
    per building; equal ends fix a dimension.

    The defaults are those of real office buildings. Floor plates run from about 500 m² (a
    small slab) to 3,000 m² (deep-plan floors); the default draws 500-1,500 m², which keeps a
    building to seconds of generation, and larger plates are a style away. Corridors are
    1.5-2.4 m clear: 1.5 m lets a wheelchair turn (ADA's 60 in circle, DIN 18040-1), 1.8 m lets
    two pass (BS 8300), and main corridors run wider. A cellular office has 9-15 m² of clear
    floor, for one or two people (ASR A1.2 asks 8-10 m² a workplace), and is 3.6-5.2 m deep,
    as far as daylight reaches from the facade; its width is 2 or 3 modules of the planning
    grid that facades and partitions follow, 1.20-1.35 m (1.20, 1.25 and 1.35 m are the common
    grids). Doors are 0.80-1.0 m clear (ADA asks 32 in, 0.81 m; DIN 18040-1 0.90 m), interior
    walls are 0.10-0.15 m drywall partitions (75-100 mm metal studs boarded on both sides),
    facades 0.25-0.40 m, and ceilings 2.6-3.0 m above the floor (ASR A1.2: 2.50 m for rooms up
    to 50 m², 2.75 m up to 100 m², 3.00 m beyond).

    Attributes:
        floor_plate: gross floor area, to the outer walls' faces [m²].
        corridor_width: clear width of a corridor [m].
        office_area: clear floor of a cellular office [m²].
        office_depth: clear depth of a cellular office, facade to corridor wall [m].
        planning_grid: the module offices are 2 or 3 of [m].
        door_width: door opening [m], one per building.
        inner_wall: interior wall thickness [m].
        outer_wall: outer wall thickness [m].
        ceiling_height: floor to ceiling [m].
    """

    floor_plate: tuple[float, float] = (500.0, 1500.0)
    corridor_width: tuple[float, float] = (1.5, 2.4)
    office_area: tuple[float, float] = (9.0, 15.0)
    office_depth: tuple[float, float] = (3.6, 5.2)
    planning_grid: tuple[float, float] = (1.20, 1.35)
    door_width: tuple[float, float] = (0.80, 1.0)
    inner_wall: tuple[float, float] = (0.10, 0.15)
    outer_wall: tuple[float, float] = (0.25, 0.40)
    ceiling_height: tuple[float, float] = (2.6, 3.0)

    @property
    def door_end_margin(self) -> int:
        """Ticks kept at each end of a door's wall: half the thickest wall plus a 0.1 m jamb."""
        return math.ceil(round((self.outer_wall[1] / 2 + 0.1) / _TICK, 6))


# Bays other than offices, by kind: width along the band [m]. A stair core holds a dog-leg of
# two 1.2-1.5 m flights; a toilet room three or four cubicles and basins; a meeting room seats
# 6-12; an open-plan area a few clusters of desks.
_BAY_WIDTH = {
    "stair_core": (2.6, 3.2),
    "toilets": (3.0, 4.5),
    "meeting_room": (3.6, 6.0),
    "open_plan": (7.0, 14.0),
}
_FLEXIBLE = ("meeting_room", "open_plan")  # bays that take up the length offices leave over
_MAX_SLAB_LENGTH = 90.0  # [m] a longer double-loaded slab is built in wings instead
_SLAB_SHARE = 0.75  # chance of a double-loaded plan where the plate allows one
_GROUP_SPACING = 25.0  # [m] about one meeting room or open-plan area per this much facade
_MIN_RUN = 3  # the fewest offices in a run along a long facade
_RING_ASPECT = (1.0, 2.0)  # length / depth of a ring plan's plate
_CORE_DEPTH = (4.5, 14.0)  # [m] a ring plan's core; from twice the first, two rows of rooms
_CORE_ROW = 4.5  # [m] the shallowest row of core rooms: a stair's length


@dataclass(frozen=True)
class _Modules:
    """One building's draw of the sizes its bays are made of [ticks]."""

    office: int  # a cellular office's width between partition centre lines
    band: int  # a facade band: facade centre line to corridor wall centre line
    corridor: int  # a corridor between its walls' centre lines
    door: int  # every door's opening
    margin: int  # wall kept at each end of a door's wall

    @property
    def door_reach(self) -> int:
        """The length of shared wall a door needs."""
        return self.door + 2 * self.margin


@dataclass(frozen=True)
class _Bay:
    """A room along a band: its kind, its width along the band [ticks] and, for an office,
    the run of identical offices it belongs to (-1 for other rooms)."""

    kind: str
    width: int
    run: int = -1


def _draw_office_dimensions(
    rng: np.random.Generator, style: OfficeStyle
) -> tuple[_Dimensions, float]:
    """One building's wall thicknesses and its ceiling height [m] (on the tick grid)."""
    dims = _Dimensions(
        inner_wall=round(float(rng.uniform(*style.inner_wall)), 3),
        outer_wall=round(float(rng.uniform(*style.outer_wall)), 3),
    )
    return dims, _m(_ticks(float(rng.uniform(*style.ceiling_height))))


def _tick_draw(rng: np.random.Generator, bounds: tuple[float, float], walls: float) -> int | None:
    """A length [ticks] drawn on the tick grid whose clear part, less ``walls`` [m], lies in
    ``bounds`` [m]; None when no tick's does."""
    low = math.ceil(round((bounds[0] + walls) / _TICK, 6))
    high = math.floor(round((bounds[1] + walls) / _TICK, 6))
    return None if low > high else int(rng.integers(low, high + 1))


def _draw_modules(
    rng: np.random.Generator, style: OfficeStyle, dims: _Dimensions
) -> _Modules | None:
    """Corridor, door and office sizes: an office of 2 or 3 grid modules, as deep as makes its
    clear floor an area of the style's; None when neither width allows one."""
    inner, outer = dims.inner_wall, dims.outer_wall
    grid = _ticks(float(rng.uniform(*style.planning_grid)))
    corridor = _tick_draw(rng, style.corridor_width, inner)
    door = _tick_draw(rng, style.door_width, 0.0)
    if corridor is None or door is None:
        return None
    for modules in rng.permutation([2, 3]).tolist():
        office = modules * grid
        clear = _m(office) - inner
        depths = (
            max(style.office_depth[0], style.office_area[0] / clear),
            min(style.office_depth[1], style.office_area[1] / clear),
        )
        band = _tick_draw(rng, depths, (inner + outer) / 2)
        if band is not None:
            return _Modules(office, band, corridor, door, style.door_end_margin)
    return None


def _plate_length(area: float, depth: int, outer: float, bounds: tuple[float, float]) -> int:
    """The plate's length [ticks] that makes its gross area (to the outer walls' faces) with
    ``depth`` [ticks] about ``area`` [m²], within ``bounds`` where a tick allows."""
    across = _m(depth) + outer
    length = round((area / across - outer) / _TICK)
    while (_m(length) + outer) * across > bounds[1]:
        length -= 1
    while (_m(length) + outer) * across < bounds[0]:
        length += 1
    return length


def _flexible_kind(rng: np.random.Generator) -> str:
    return "meeting_room" if rng.random() < 0.6 else "open_plan"


def _bay_width(rng: np.random.Generator, kind: str) -> int:
    return _ticks(float(rng.uniform(*_BAY_WIDTH[kind])))


def _band_bays(
    rng: np.random.Generator,
    length: int,
    unreached: tuple[int, int],
    ends: tuple[str, str],
    middle: list[tuple[str, ...]],
    modules: _Modules,
    min_run: int,
) -> list[_Bay] | None:
    """The bays of a facade band ``length`` ticks long whose first and last ``unreached``
    ticks no corridor runs along: a bay of each of the ``ends`` kinds (reaching a door's
    width past that stretch), the ``middle`` groups of bays in order, and a run of at least
    ``min_run`` identical offices before, between and after them (groups are dropped, toilets
    last, until the runs fit). The length the offices leave over widens the meeting rooms and
    open-plan areas. A band too short for both ends is one open-plan area; None when not even
    that fits.
    """
    reach = modules.door_reach
    first = max(_bay_width(rng, ends[0]), unreached[0] + reach)
    last = max(_bay_width(rng, ends[1]), unreached[1] + reach)
    if first + last > length:  # a short band: one open-plan area along it, if one is that long
        fits = length - unreached[0] - unreached[1] >= reach
        widest = _ticks(_BAY_WIDTH["open_plan"][1])
        return [_Bay("open_plan", length)] if fits and length <= widest else None
    groups = [[_Bay(kind, _bay_width(rng, kind)) for kind in group] for group in middle]
    while True:
        rest = length - first - last - sum(bay.width for group in groups for bay in group)
        offices = max(rest, 0) // modules.office
        if rest >= 0 and offices >= min_run * (len(groups) + 1):
            runs = len(groups) + 1
            break
        if not groups:
            offices, runs = 0, 0
            break
        others = [i for i, group in enumerate(groups) if group[0].kind != "toilets"]
        groups.pop(others[-1] if others else -1)
    extra = rng.multinomial(offices - min_run * runs, [1 / runs] * runs).tolist() if runs else []
    sequence = [[_Bay(ends[0], first)]]
    for run, count in enumerate(extra):
        sequence.append([_Bay("cellular_office", modules.office, run)] * (min_run + count))
        if run < len(groups):
            sequence.append(groups[run])
    sequence.append([_Bay(ends[1], last)])
    bays = [bay for part in sequence for bay in part]
    leftover = length - sum(bay.width for bay in bays)
    takers = next(
        found
        for kinds in (_FLEXIBLE, ("toilets",), ("stair_core",))
        if (found := [i for i, bay in enumerate(bays) if bay.kind in kinds])
    )
    for k, i in enumerate(takers):
        share = leftover // len(takers) + (k < leftover % len(takers))
        bays[i] = _Bay(bays[i].kind, bays[i].width + share)
    return bays


def _middle_groups(rng: np.random.Generator, length: int, toilets: bool) -> list[tuple[str, ...]]:
    """Meeting rooms and open-plan areas along a band (about one per :data:`_GROUP_SPACING`),
    with a pair of toilet rooms among them where ``toilets``."""
    count = int(rng.integers(0, 1 + int(_m(length) // _GROUP_SPACING)))
    groups: list[tuple[str, ...]] = [(_flexible_kind(rng),) for _ in range(count)]
    if toilets:
        groups.insert(int(rng.integers(len(groups) + 1)), ("toilets", "toilets"))
    return groups


@dataclass
class _Plan:
    """Cells being cut, with their kinds and runs (see :class:`_Bay`)."""

    cells: list[TickRect]
    kinds: list[str]
    runs: list[int]

    def add(self, cell: TickRect, kind: str, run: int = -1) -> None:
        self.cells.append(cell)
        self.kinds.append(kind)
        self.runs.append(run)

    def cut(self, rect: TickRect, axis: int, bays: list[_Bay]) -> None:
        """Cut ``rect`` along ``axis`` into ``bays``, their runs numbered after those so far."""
        offset = max(self.runs, default=-1) + 1
        at = rect[axis]
        for bay in bays:
            cell = list(rect)
            cell[axis], cell[axis + 2] = at, at + bay.width
            run = bay.run + offset if bay.run >= 0 else -1
            self.add((cell[0], cell[1], cell[2], cell[3]), bay.kind, run)
            at += bay.width


def _double_loaded(rng: np.random.Generator, length: int, modules: _Modules) -> _Plan | None:
    """A slab ``length`` ticks long: a corridor from end wall to end wall between two facade
    bands, a stair core at each end of the building (in either band), a pair of toilet rooms
    in one band, meeting rooms and open-plan areas between the runs of offices."""
    band, corridor = modules.band, modules.corridor
    plan = _Plan([], [], [])
    plan.add((0, band, length, band + corridor), CORRIDOR)
    stairs = rng.integers(2, size=2).tolist()  # the band of the west and of the east stair
    toilets = int(rng.integers(2))
    for side, low in enumerate((0, band + corridor)):
        west, east = ("stair_core" if s == side else _flexible_kind(rng) for s in stairs)
        middle = _middle_groups(rng, length, toilets == side)
        bays = _band_bays(rng, length, (0, 0), (west, east), middle, modules, _MIN_RUN)
        if bays is None:
            return None
        plan.cut((0, low, length, low + band), 0, bays)
    return plan


def _core_rows(rng: np.random.Generator, rect: TickRect, plan: _Plan) -> bool:
    """Cut a ring plan's core into one or two rows of rooms along x, each room touching the
    ring: stair cores at opposite ends with toilets beside them, and between them meeting
    rooms and open-plan areas (windowless, as an inner zone's are). False when that leaves no
    room for a meeting room."""
    x0, y0, x1, y1 = rect
    if y1 - y0 >= 2 * _ticks(_CORE_ROW):
        middle = (y0 + y1) // 2
        rows = [(x0, y0, x1, middle), (x0, middle, x1, y1)]
        services = [["stair_core", "toilets"], ["stair_core", "toilets"]]
    else:
        rows = [rect]
        services = [["stair_core", "toilets", "toilets", "stair_core"]]
    smallest = _ticks(_BAY_WIDTH["meeting_room"][0])
    for r, (row, kinds) in enumerate(zip(rows, services, strict=True)):
        bays = [_Bay(kind, _bay_width(rng, kind)) for kind in kinds]
        rest = (x1 - x0) - sum(bay.width for bay in bays)
        if rest < smallest:
            return False
        inner = []
        while rest > 0:
            kind = _flexible_kind(rng)
            width = _bay_width(rng, kind)
            if rest - width < smallest:  # the last one takes what is left
                width = rest
                kind = kind if width >= _ticks(_BAY_WIDTH[kind][0]) else "meeting_room"
            inner.append(_Bay(kind, width))
            rest -= width
        bays[2:2] = inner
        plan.cut(row, 0, bays[::-1] if r == 1 else bays)
    return True


def _ring(
    rng: np.random.Generator,
    area: float,
    style: OfficeStyle,
    outer: float,
    modules: _Modules,
) -> _Plan | None:
    """A plate of about ``area`` m²: facade bands on all four sides, a ring corridor inside
    them (four legs, meeting through full-width openings) and a core inside the ring."""
    band, corridor = modules.band, modules.corridor
    aspect = float(rng.uniform(*_RING_ASPECT))
    core = _ticks(math.sqrt(area / aspect) - outer) - 2 * (band + corridor)
    core = int(np.clip(core, _ticks(_CORE_DEPTH[0]), _ticks(_CORE_DEPTH[1])))
    depth = 2 * (band + corridor) + core
    length = _plate_length(area, depth, outer, style.floor_plate)
    west, south = band + corridor, band + corridor  # the ring's inner sides
    east, north = length - west, depth - south
    plan = _Plan([], [], [])
    plan.add((band, band, length - band, south), CORRIDOR)
    plan.add((band, north, length - band, depth - band), CORRIDOR)
    plan.add((band, south, west, north), CORRIDOR)
    plan.add((east, south, length - band, north), CORRIDOR)
    facades = [
        ((0, 0, length, band), 0, band, _MIN_RUN),
        ((0, depth - band, length, depth), 0, band, _MIN_RUN),
        ((0, band, band, depth - band), 1, corridor, 2),
        ((length - band, band, length, depth - band), 1, corridor, 2),
    ]
    for rect, axis, unreached, min_run in facades:
        run_length = rect[axis + 2] - rect[axis]
        middle = _middle_groups(rng, run_length, False) if axis == 0 else []
        ends = (_flexible_kind(rng), _flexible_kind(rng))
        bays = _band_bays(rng, run_length, (unreached, unreached), ends, middle, modules, min_run)
        if bays is None:
            return None
        plan.cut(rect, axis, bays)
    return plan if _core_rows(rng, (west, south, east, north), plan) else None


def _office_doors(
    rng: np.random.Generator,
    plan: _Plan,
    edges: list[_Edge],
    modules: _Modules,
) -> list[_Door]:
    """Openings as wide as the wall where two corridors meet, and a door from every room but a
    stair core onto a corridor, in its longest wall on one: the offices of a run at the same
    end of their wall, open-plan areas with room for two a door near each end."""
    corridor = [kind == CORRIDOR for kind in plan.kinds]
    doors = [_Door(e, e.start, e.end) for e in edges if corridor[e.low] and corridor[e.high]]
    near_start: dict[int, bool] = {}
    for i, kind in enumerate(plan.kinds):
        if corridor[i] or kind == "stair_core":
            continue
        onto = [e for e in edges if i in (e.low, e.high) and corridor[e.low + e.high - i]]
        edge = max(onto, key=lambda e: e.end - e.start)
        first, last = edge.start + modules.margin, edge.end - modules.margin - modules.door
        if last < first:
            raise RuntimeError(f"room {i} ({kind}) has no corridor wall long enough for a door")
        if plan.runs[i] >= 0:
            at_start = near_start.setdefault(plan.runs[i], bool(rng.random() < 0.5))
            starts = [first if at_start else last]
        elif kind == "open_plan" and last - first >= 2 * modules.door_reach:
            starts = [first, last]
        else:
            starts = [int(rng.integers(first, last + 1))]
        doors += [_Door(edge, start, start + modules.door) for start in starts]
    return doors


def _draw_office_layout(
    rng: np.random.Generator, style: OfficeStyle, dims: _Dimensions
) -> tuple[_Layout, str]:
    """One storey's cells, room kinds and doors, and its plan (one of :data:`PLANS`), for the
    building's wall thicknesses ``dims``; redrawn until its bays fit."""
    for _ in range(100):
        modules = _draw_modules(rng, style, dims)
        if modules is None:
            continue
        area = float(rng.uniform(*style.floor_plate))
        slab = 2 * modules.band + modules.corridor
        length = _plate_length(area, slab, dims.outer_wall, style.floor_plate)
        if _m(length) <= _MAX_SLAB_LENGTH and rng.random() < _SLAB_SHARE:
            which, plan = PLANS[0], _double_loaded(rng, length, modules)
        else:
            which, plan = PLANS[1], _ring(rng, area, style, dims.outer_wall, modules)
        if plan is None:
            continue
        if rng.random() < 0.5:  # the long side along y
            plan.cells = [(y0, x0, y1, x1) for x0, y0, x1, y1 in plan.cells]
        edges = _shared_edges(plan.cells)
        doors = _office_doors(rng, plan, edges, modules)
        return _Layout(plan.cells, plan.kinds, edges, doors), which
    raise RuntimeError("no office plan fitted in 100 draws")

"""The office generator: the fixed office set beside the houses, floor plates, corridors,
offices and doors of real office sizes, runs of identical offices, rooms a robot can reach,
reproducible bytes, and a world (Task CG's coarse map) built from an office by name.

Sizes are measured on the scene's triangles: rays at a height above the door lintels and below
every ceiling (where the walls are unbroken) from a room's inside to the faces of its walls, and
at 1 m from a door's centre along its wall to its jambs; reachability on the navigable grid cut
out of the mesh as every world's is. The generator's own bookkeeping only says where to look.
"""

import os
import subprocess
import sys

import numpy as np
import pytest
from scipy import ndimage

from cmn_taichi.errors import CmnError
from cmn_taichi.scene.houses import (
    GENERATOR_VERSION,
    OFFICE_GENERATOR_VERSION,
    OFFICE_SPLITS,
    SPLITS,
    generate_named,
    generate_office,
    generator_version,
    house_names,
    house_seed,
    is_generated,
    write_house,
)
from cmn_taichi.scene.loading import mesh_from_scene
from cmn_taichi.scene.navigable import compute_navigable_space
from cmn_taichi.scene.office_layout import OFFICE_KINDS, OfficeStyle

ABOVE_DOORS = 2.3  # [m] above every lintel (2.1 m), below every ceiling (2.6 m or more)
STYLE = OfficeStyle()
LARGE = OfficeStyle(floor_plate=(2000.0, 3000.0))
TOL = 1e-6


# One worker generates the module's offices once (each worker would, were its tests spread)
pytestmark = pytest.mark.xdist_group("offices")


@pytest.fixture(scope="module")
def offices():
    names = house_names("office_test") + house_names("office_train")
    return {name: generate_named(name) for name in names}


@pytest.fixture(scope="module")
def large():
    return {seed: generate_office(seed, f"large_{seed}", LARGE) for seed in (7000, 7001)}


def _area(bounds) -> float:
    return (bounds[2] - bounds[0]) * (bounds[3] - bounds[1])


def _wall_faces(house) -> np.ndarray:
    """(T, 3, 3) triangles of the walls (their faces, jambs, lintels and tops)."""
    parts = [
        g.vertices[g.faces]
        for name, g in house.scene.geometry.items()
        if name.startswith("wall_") or name in ("door_trim", "exterior")
    ]
    return np.concatenate(parts)


def _reach(faces: np.ndarray, point, axis: int) -> tuple[float, float]:
    """How far a horizontal ray from ``point`` (x, y, z) along -``axis`` and +``axis`` runs to
    the first face across it. The walls are axis-aligned boxes, so each of their triangles
    across the axis is flat in it and a ray meets one where its bounds span the point."""
    lo, hi = faces.min(axis=1), faces.max(axis=1)
    other = 1 - axis
    across = np.isclose(lo[:, axis], hi[:, axis])
    spans = (lo[:, other] < point[other]) & (hi[:, other] > point[other])
    spans &= (lo[:, 2] < point[2]) & (hi[:, 2] > point[2])
    at = lo[across & spans, axis] - point[axis]
    return float(-at[at < 0].max()), float(at[at > 0].min())


def _clear_sides(faces: np.ndarray, room) -> tuple[float, float]:
    """A room's clear width along x and along y between its walls' faces, measured from its
    middle above the doors."""
    x0, y0, x1, y1 = room["bounds"]
    point = ((x0 + x1) / 2 + 0.0123, (y0 + y1) / 2 + 0.0171, ABOVE_DOORS)
    return tuple(sum(_reach(faces, point, axis)) for axis in (0, 1))


# --------------------------------------------------------------------------------------------


def test_the_office_set_sits_beside_the_45_houses():
    assert house_names("office_train") == [f"office_train_{i:02d}" for i in range(8)]
    assert house_names("office_test") == [f"office_test_{i:02d}" for i in range(9)]
    assert [house_seed(n) for n in house_names("office_test")] == list(range(5000, 5009))
    assert [house_seed(n) for n in house_names("office_train")] == list(range(4000, 4008))
    # the houses are as they were: split "all" is their 45, built by generator version 2
    assert len(house_names("all")) == 45 and set(SPLITS) == {"train", "val", "test"}
    assert not set(house_names("all")) & {n for p in OFFICE_SPLITS.values() for n, _ in p}
    assert GENERATOR_VERSION == 2 and generator_version("test_00") == 2
    assert generator_version("office_test_00") == OFFICE_GENERATOR_VERSION
    assert is_generated("office_train_07") and is_generated("val_02")
    assert not is_generated("office_train_08") and not is_generated("office_test")
    with pytest.raises(CmnError, match="office_test_00"):
        house_seed("office_test_09")
    with pytest.raises(CmnError):
        house_names("offices")


def test_offices_record_their_generator_and_rooms_of_office_kinds(offices):
    plans = set()
    for name, office in offices.items():
        info = office.info
        assert info["generator_version"] == OFFICE_GENERATOR_VERSION, name
        assert info["seed"] == house_seed(name) and info["name"] == name
        kinds = {room["kind"] for room in info["rooms"]}
        assert kinds <= set(OFFICE_KINDS), name
        assert {"cellular_office", "stair_core", "toilets", "office_corridor"} <= kinds, name
        plans.add(info["plan"])
    assert plans == {"double_loaded", "ring"}


def test_floor_plates_lie_in_the_style_range(offices, large):
    """The gross floor area over the outer walls' faces, from the mesh's extent."""
    for style, buildings in ((STYLE, offices), (LARGE, large)):
        for name, office in buildings.items():
            vertices = np.concatenate([g.vertices for g in office.scene.geometry.values()])
            (x0, y0, z0), (x1, y1, z1) = vertices.min(axis=0), vertices.max(axis=0)
            low, high = style.floor_plate
            assert low - TOL <= (x1 - x0) * (y1 - y0) <= high + TOL, name
            assert style.ceiling_height[0] <= z1 - z0 <= style.ceiling_height[1], name


def test_corridors_are_1_5_to_2_4_m_clear_between_their_walls(offices, large):
    """Across each corridor, every metre along it: the clear width between the wall faces."""
    for name, office in {**offices, **large}.items():
        faces = _wall_faces(office)
        for room in office.info["rooms"]:
            if room["kind"] != "office_corridor":
                continue
            x0, y0, x1, y1 = room["bounds"]
            along = 0 if x1 - x0 > y1 - y0 else 1
            start, end = room["bounds"][along] + 0.5, room["bounds"][along + 2] - 0.5
            middle = (room["bounds"][1 - along] + room["bounds"][3 - along]) / 2 + 0.013
            for at in np.arange(start, end, 1.0) + 0.017:
                point = [0.0, 0.0, ABOVE_DOORS]
                point[along], point[1 - along] = at, middle
                width = sum(_reach(faces, point, 1 - along))
                assert 1.5 - TOL <= width <= 2.4 + TOL, (name, room["name"], at, width)


def test_cellular_offices_have_9_to_15_m2_of_clear_floor(offices):
    counted = 0
    for name, office in offices.items():
        faces = _wall_faces(office)
        for room in office.info["rooms"]:
            if room["kind"] == "cellular_office":
                width, depth = _clear_sides(faces, room)
                assert 9.0 - TOL <= width * depth <= 15.0 + TOL, (name, room["name"])
                assert 3.6 - TOL <= max(width, depth) <= 5.2 + TOL, (name, room["name"])
                counted += 1
    assert counted > 200


def test_doors_are_0_8_to_1_0_m_clear_and_stair_cores_have_none(offices):
    """Each door's opening between its jambs, on the mesh at 1 m just off its wall's centre
    line; where corridors meet, the wall is open across the whole corridor."""
    for name, office in offices.items():
        faces, rooms = _wall_faces(office), office.info["rooms"]
        inner = office.info["wall_thickness"]["inner"]
        for door in office.info["doors"]:
            kinds = {rooms[i]["kind"] for i in door["rooms"]}
            assert "stair_core" not in kinds, (name, door)
            across = 0 if door["normal"][0] else 1
            centre = np.array([*door["center"], 1.0])
            if kinds == {"office_corridor"}:
                half = (door["width"] - inner) / 2 - 0.01
                for offset in np.linspace(-half, half, 9):
                    point = centre.copy()
                    point[1 - across] += offset
                    assert min(_reach(faces, point, across)) > 0.3, (name, door, offset)
                continue
            point = centre.copy()
            point[across] += 0.01
            opening = sum(_reach(faces, point, 1 - across))
            assert opening == pytest.approx(door["width"], abs=1e-6), (name, door)
            assert 0.8 - TOL <= opening <= 1.0 + TOL, (name, door)
            assert "office_corridor" in kinds, (name, door)


def _furniture_triangles(office, bounds) -> np.ndarray:
    """The furniture's triangles whose centres lie in ``bounds`` (or on them: a cabinet's
    back against the wall), moved so that the bounds' corner is the origin, rounded to 0.1 mm
    and in a fixed order."""
    parts = [g.vertices[g.faces] for n, g in office.scene.geometry.items() if "furniture" in n]
    triangles = np.concatenate(parts)
    centres, edge = triangles.mean(axis=1), 1e-3
    inside = (
        (centres[:, 0] > bounds[0] - edge)
        & (centres[:, 0] < bounds[2] + edge)
        & (centres[:, 1] > bounds[1] - edge)
        & (centres[:, 1] < bounds[3] + edge)
    )
    moved = triangles[inside] - np.array([bounds[0], bounds[1], 0.0])
    rows = np.round(moved.reshape(len(moved), 9), 4)
    return rows[np.lexsort(rows.T[::-1])]


def test_each_office_has_a_run_of_at_least_3_identical_offices_along_a_corridor(offices):
    """Offices side by side (one interior wall apart) opening onto one corridor, with the same
    clear floor, the door at the same place and the same furniture triangles."""
    for name, office in offices.items():
        info = office.info
        inner = info["wall_thickness"]["inner"]
        rows: dict[tuple, list] = {}  # (corridor, side of it): [(office, door centre)]
        for door in info["doors"]:
            for room, corridor in (door["rooms"], door["rooms"][::-1]):
                if info["rooms"][room]["kind"] == "cellular_office":
                    x0, y0, x1, y1 = info["rooms"][corridor]["bounds"]
                    along = 0 if x1 - x0 > y1 - y0 else 1
                    side = round(info["rooms"][room]["bounds"][1 - along], 3)
                    rows.setdefault((corridor, along, side), []).append((room, door["center"]))
        longest = 1
        for (_, along, _), members in rows.items():
            bounds = {room: info["rooms"][room]["bounds"] for room, _ in members}
            members.sort(key=lambda m: bounds[m[0]][along])
            run = 1
            for (a, door_a), (b, door_b) in zip(members, members[1:], strict=False):
                ba, bb = np.array(bounds[a]), np.array(bounds[b])
                alike = (
                    abs(bb[along] - ba[along + 2] - inner) < 1e-3
                    and np.allclose(ba[2:] - ba[:2], bb[2:] - bb[:2], atol=1e-3)
                    and np.allclose(np.subtract(door_a, ba[:2]), np.subtract(door_b, bb[:2]))
                )
                if alike:
                    fa, fb = _furniture_triangles(office, ba), _furniture_triangles(office, bb)
                    alike = fa.shape == fb.shape and len(fa) > 0 and np.allclose(fa, fb, atol=2e-4)
                run = run + 1 if alike else 1
                longest = max(longest, run)
        assert longest >= 3, (name, longest)


def _free_outside_furniture(space, info) -> np.ndarray:
    """Free floor outside every piece's footprint (the inside of a tall cabinet, seen only by
    its sides, is floor no robot reaches)."""
    free = space.free.copy()
    x, y = space.spec.cell_to_world(*np.indices(space.spec.shape))
    for item in info["furniture"]:
        x0, y0, x1, y1 = item["bounds"]
        free &= ~((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1))
    return free


def test_every_room_is_reached_and_the_free_floor_is_one_piece(offices):
    """On the navigable grid of the mesh (0.05 m, robot radius 0.1 m): the free floor is one
    4-connected piece, every room but a stair core holds some of it, and a stair core none."""
    for name in house_names("office_test"):
        office = offices[name]
        space = compute_navigable_space(mesh_from_scene(office.scene, up="z"))
        free = _free_outside_furniture(space, office.info)
        labels, count = ndimage.label(free)
        assert count == 1, (name, count, np.bincount(labels.ravel())[1:])
        assert np.array_equal(free, free & space.navigable), name
        x, y = space.spec.cell_to_world(*np.indices(space.spec.shape))
        for room in office.info["rooms"]:
            x0, y0, x1, y1 = room["bounds"]
            inside = (x > x0) & (x < x1) & (y > y0) & (y < y1)
            reached = (space.navigable & inside).sum() * space.spec.cell_size**2
            if room["kind"] == "stair_core":
                assert not (space.free & inside).any(), (name, room["name"])
            else:
                assert reached > 0.25 * _area(room["bounds"]), (name, room["name"])


def test_rooms_are_furnished_for_what_they_are(offices):
    counts: dict[str, list[int]] = {}
    for name, office in offices.items():
        info = office.info
        for index, room in enumerate(info["rooms"]):
            kinds = [f["kind"] for f in info["furniture"] if f["room"] == index]
            kind = room["kind"]
            if kind == "cellular_office":
                assert {"desk", "chair"} <= set(kinds), (name, room["name"])
                counts.setdefault("storage", []).append(bool({"cabinet", "shelf"} & set(kinds)))
            elif kind == "meeting_room":
                assert "meeting_table" in kinds and kinds.count("chair") >= 4, (name, room)
            elif kind == "open_plan":
                assert kinds.count("desk") >= 2 and kinds.count("desk") == kinds.count("chair")
            elif kind == "toilets":
                assert "toilet" in kinds and "sink_cabinet" in kinds, (name, room["name"])
            elif kind == "stair_core":
                assert kinds == ["stairs"], (name, room["name"])
            else:
                assert kinds == [], (name, room["name"])  # corridors are kept clear
    assert np.mean(counts["storage"]) > 0.9


def test_open_plan_desks_leave_walkways_of_0_9_m(offices):
    """On a 1 cm raster of each open-plan area: the floor a 0.9 m wide person can stand on
    (0.45 m from every piece of furniture and wall) is one piece that runs past every chair
    (the person within 0.1 m of it) and reaches in front of the area's doors."""
    cell, half = 0.01, 0.45
    for name in house_names("office_test"):
        info = offices[name].info
        for index, room in enumerate(info["rooms"]):
            if room["kind"] != "open_plan":
                continue
            x0, y0, x1, y1 = room["bounds"]
            xs = x0 + cell * (np.arange(round((x1 - x0) / cell)) + 0.5)
            ys = y0 + cell * (np.arange(round((y1 - y0) / cell)) + 0.5)
            gx, gy = np.meshgrid(xs, ys)
            items = [f for f in info["furniture"] if f["room"] == index]
            free = np.ones(gx.shape, bool)
            for item in items:
                bx0, by0, bx1, by1 = item["bounds"]
                free &= ~((gx > bx0) & (gx < bx1) & (gy > by0) & (gy < by1))
            clearance = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * cell
            labels, count = ndimage.label(clearance >= half - cell)
            assert count == 1, (name, room["name"], count)
            for chair in (item for item in items if item["kind"] == "chair"):
                bx0, by0, bx1, by1 = chair["bounds"]
                grow = half + 0.1
                near = (gx > bx0 - grow) & (gx < bx1 + grow) & (gy > by0 - grow) & (gy < by1 + grow)
                assert (labels[near] == 1).any(), (name, room["name"], chair)
            for door in info["doors"]:
                if index in door["rooms"]:
                    (cx, cy), normal = door["center"], np.array(door["normal"])
                    step = normal if door["rooms"][1] == index else -normal
                    px, py = cx + 0.6 * step[0], cy + 0.6 * step[1]
                    row, col = int((py - y0) / cell), int((px - x0) / cell)
                    assert labels[row, col] == 1, (name, room["name"], door)


def test_same_seed_gives_identical_files_here_and_in_another_process(tmp_path):
    here = write_house(generate_office(5003, "o"), tmp_path / "here")
    again = write_house(generate_office(5003, "o"), tmp_path / "again")
    script = (
        "import sys; from pathlib import Path;"
        "from cmn_taichi.scene.houses import generate_office, write_house;"
        "write_house(generate_office(5003, 'o'), Path(sys.argv[1]))"
    )
    env = dict(os.environ, PYTHONHASHSEED="4321")
    subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "there")], cwd=tmp_path, env=env, check=True
    )
    for path, other in zip(here, again, strict=True):
        assert path.read_bytes() == other.read_bytes()
        assert path.read_bytes() == (tmp_path / "there" / path.name).read_bytes()
    assert generate_office(5004).info["rooms"] != generate_office(5003).info["rooms"]


def test_a_world_built_from_office_test_00_by_name_gives_task_cg_its_coarse_map():
    """The coarse map at MPP 0.5 (as Task CG hands it), cell by cell against the office's
    rooms: a sample point well inside a room other than a stair core, away from furniture,
    must be free; one in a wall (not in a doorway), in furniture or in a stair core occupied.
    The points near an edge decide nothing, and bound the map's free share."""
    from cmn_taichi.sim.world import load_world

    world = load_world("office_test_00")
    info = generate_named("office_test_00").info
    coarse = world.coarse_map(0.5)
    rows, cols = np.indices(coarse.grid.shape)
    x, y = coarse.spec.cell_to_world(rows.ravel(), cols.ravel())
    margin = 0.1 + 0.1  # the robot's radius, and a fine cell either side of an edge

    def within(bounds, grow):
        x0, y0, x1, y1 = bounds
        return (x > x0 - grow) & (x < x1 + grow) & (y > y0 - grow) & (y < y1 + grow)

    free = np.zeros(x.shape, bool)
    occupied = ~np.any([within(r["bounds"], 0.05) for r in info["rooms"]], axis=0)
    for room in info["rooms"]:
        if room["kind"] == "stair_core":
            occupied |= within(room["bounds"], 0.0)
        else:
            free |= within(room["bounds"], -margin)
    for door in info["doors"]:
        (cx, cy), half = door["center"], door["width"] / 2 + margin
        across = info["wall_thickness"]["inner"] / 2 + margin
        wide, deep = (across, half) if door["normal"][0] else (half, across)
        occupied &= ~within((cx - wide, cy - deep, cx + wide, cy + deep), 0.0)
    for item in info["furniture"]:
        if item["z_min"] < 1.5 and item["height"] > 0.1:
            free &= ~within(item["bounds"], margin)
            occupied |= within(item["bounds"], -0.05)
    free &= ~occupied
    grid = coarse.grid.ravel()
    b, (height, width) = world.coarse_config.border_cells, coarse.grid.shape
    inner = ((rows >= b) & (rows < height - b) & (cols >= b) & (cols < width - b)).ravel()
    assert (grid[free & inner] == 0).mean() > 0.995
    assert (grid[occupied & inner] == 1).mean() > 0.995
    undecided = ~free & ~occupied & inner
    share = (grid[inner] == 0).mean()
    assert free[inner].mean() - 0.005 <= share <= (free | undecided)[inner].mean() + 0.005
    assert 0.3 < share < 0.8

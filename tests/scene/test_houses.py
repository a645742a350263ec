"""The house generator: fixed splits, reproducibility, plausible layouts, furniture that keeps
out of walls, doors and each other, open space under tables, rooms a robot can reach, and .glb
files that keep their textures.

Geometric claims are checked on the scene's triangles with small oracles written here (a
vertical-ray winding count, an obstacle raster), not with the generator's own bookkeeping.
"""

import hashlib
import itertools
import json
import os
import subprocess
import sys

import numpy as np
import pytest
import trimesh
from PIL import Image
from scipy import ndimage

from cmn_taichi.errors import CmnError
from cmn_taichi.scene.houses import (
    SPLITS,
    generate_house,
    house_names,
    house_seed,
    write_house,
)
from cmn_taichi.scene.layout import ROOM_KINDS

ROBOT_RADIUS = 0.1  # [m]
OBSTACLE_BAND = (0.1, 1.5)  # [m]
# Houses the slower geometric oracles run on: small and large, L-shaped and not.
SAMPLE = house_names("all")


# One worker generates the module's houses once (each worker would, were its tests spread)
pytestmark = pytest.mark.xdist_group("houses")


@pytest.fixture(scope="module")
def houses():
    return {name: generate_house(house_seed(name), name) for name in house_names("all")}


def _triangles(house, keep) -> np.ndarray:
    """(T, 3, 3) corners of the triangles of every geometry whose name passes ``keep``."""
    parts = [g.vertices[g.faces] for name, g in house.scene.geometry.items() if keep(name)]
    return np.concatenate(parts) if parts else np.zeros((0, 3, 3))


def _is_wall(name: str) -> bool:
    return name.startswith("wall_") or name in ("door_trim", "exterior")


def _winding(triangles: np.ndarray, points: np.ndarray) -> np.ndarray:
    """How many closed solids contain each point, counted along a ray going up.

    Each horizontal face above the point that the ray crosses adds +1 if it faces up (leaving a
    solid) and -1 if it faces down (entering one), so the count needs no bottoms on the floor.
    """
    normal = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    length = np.linalg.norm(normal, axis=1)
    flat = np.abs(normal[:, 2]) > 0.99 * length
    tri, sign = triangles[flat], np.sign(normal[flat, 2])
    p = points[:, None, :2]

    def side(a, b):
        return (b[None, :, 0] - a[None, :, 0]) * (p[..., 1] - a[None, :, 1]) - (
            b[None, :, 1] - a[None, :, 1]
        ) * (p[..., 0] - a[None, :, 0])

    a, b, c = tri[:, 0, :2], tri[:, 1, :2], tri[:, 2, :2]
    s1, s2, s3 = side(a, b), side(b, c), side(c, a)
    inside = ((s1 >= 0) & (s2 >= 0) & (s3 >= 0)) | ((s1 <= 0) & (s2 <= 0) & (s3 <= 0))
    above = tri[None, :, 0, 2] > points[:, None, 2]
    return (inside & above).astype(np.int64) @ sign.astype(np.int64)


def _near(triangles: np.ndarray, rect, margin: float = 0.01) -> np.ndarray:
    """Triangles whose xy bounding box meets ``rect`` (x0, y0, x1, y1)."""
    lo, hi = triangles[:, :, :2].min(axis=1), triangles[:, :, :2].max(axis=1)
    keep = (
        (lo[:, 0] <= rect[2] + margin)
        & (hi[:, 0] >= rect[0] - margin)
        & (lo[:, 1] <= rect[3] + margin)
        & (hi[:, 1] >= rect[1] - margin)
    )
    return triangles[keep]


def _samples(rect, z: float, step: float = 0.037, inset: float = 0.004) -> np.ndarray:
    """Points on a grid over ``rect`` at height z (odd step, so none lie on a box edge)."""
    xs = np.arange(rect[0] + inset, rect[2] - inset, step)
    ys = np.arange(rect[1] + inset, rect[3] - inset, step)
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1)


def _solid_fraction(triangles: np.ndarray, rect, z: float) -> float:
    points = _samples(rect, z)
    return float(np.mean(_winding(_near(triangles, rect), points) > 0))


def _overlap_area(a, b) -> float:
    return max(0.0, min(a[2], b[2]) - max(a[0], b[0])) * max(0.0, min(a[3], b[3]) - max(a[1], b[1]))


# --------------------------------------------------------------------------------------------


def test_splits_are_the_fixed_45_houses():
    assert [len(SPLITS[s]) for s in ("train", "val", "test")] == [33, 3, 9]
    assert house_names("train") == [f"train_{i:02d}" for i in range(33)]
    assert house_names("val") == ["val_00", "val_01", "val_02"]
    assert house_names("test") == [f"test_{i:02d}" for i in range(9)]
    everything = house_names("all")
    assert len(everything) == len(set(everything)) == 45
    seeds = [house_seed(name) for name in everything]
    assert len(set(seeds)) == 45
    assert house_seed("train_05") == 1005 and house_seed("val_02") == 2002
    assert house_seed("test_08") == 3008


def test_unknown_split_or_house_is_a_user_error():
    with pytest.raises(CmnError):
        house_names("holdout")
    with pytest.raises(CmnError):
        house_seed("train_33")


def test_same_seed_gives_identical_files(tmp_path):
    first = write_house(generate_house(1003, "a"), tmp_path / "one")
    second = write_house(generate_house(1003, "a"), tmp_path / "two")
    for path_one, path_two in zip(first, second, strict=True):
        assert path_one.read_bytes() == path_two.read_bytes()


def test_same_seed_gives_identical_files_in_another_process(tmp_path):
    here = write_house(generate_house(1019, "b"), tmp_path / "here")
    script = (
        "import sys; from pathlib import Path;"
        "from cmn_taichi.scene.houses import generate_house, write_house;"
        "write_house(generate_house(1019, 'b'), Path(sys.argv[1]))"
    )
    env = dict(os.environ, PYTHONHASHSEED="12345")
    subprocess.run(
        [sys.executable, "-c", script, str(tmp_path / "there")], cwd=tmp_path, env=env, check=True
    )
    for path in here:
        assert path.read_bytes() == (tmp_path / "there" / path.name).read_bytes()


def _wall_colours(house) -> np.ndarray:
    """Mean colour of each room's wall texture, in room order."""
    colours = []
    for room in house.info["rooms"]:
        material = house.scene.geometry[f"wall_{room['name']}"].visual.material
        colours.append(np.asarray(material.baseColorTexture, dtype=np.float64).mean(axis=(0, 1)))
    return np.array(colours)


def test_different_seeds_give_different_layouts_and_palettes(houses):
    names = house_names("train")[:12]
    for a, b in itertools.combinations(names, 2):
        rooms_a = [r["bounds"] for r in houses[a].info["rooms"]]
        rooms_b = [r["bounds"] for r in houses[b].info["rooms"]]
        assert rooms_a != rooms_b
        mean_a, mean_b = _wall_colours(houses[a]).mean(0), _wall_colours(houses[b]).mean(0)
        assert np.abs(mean_a - mean_b).sum() > 3.0, (a, b)


def test_rooms_and_sizes_are_plausible_for_every_house(houses):
    for name, house in houses.items():
        info = house.info
        assert 3 <= len(info["rooms"]) <= 7, name
        vertices = np.concatenate([g.vertices for g in house.scene.geometry.values()])
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        np.testing.assert_allclose(lo[:2], info["bounds"][:2], atol=1e-3)
        np.testing.assert_allclose(hi[:2], info["bounds"][2:], atol=1e-3)
        assert np.all((hi[:2] - lo[:2] >= 5.0) & (hi[:2] - lo[:2] <= 20.0)), name
        assert lo[2] == pytest.approx(0.0) and hi[2] == pytest.approx(info["wall_height"])
        assert 2.4 <= info["wall_height"] <= 2.8
        assert info["num_triangles"] == sum(len(g.faces) for g in house.scene.geometry.values())
        for room in info["rooms"]:
            x0, y0, x1, y1 = room["bounds"]
            assert min(x1 - x0, y1 - y0) >= 1.0, (name, room)


def test_every_room_kind_appears_across_the_set(houses):
    kinds = {room["kind"] for house in houses.values() for room in house.info["rooms"]}
    assert kinds == set(ROOM_KINDS)
    assert all(
        any(room["kind"] == "living_room" for room in house.info["rooms"])
        for house in houses.values()
    )


def test_boxes_have_four_vertices_per_side_and_floors_face_up(houses):
    house = houses["train_02"]
    for name, geometry in house.scene.geometry.items():
        assert len(geometry.vertices) == 2 * len(geometry.faces), name
        normals = geometry.face_normals
        if name.startswith("floor_"):
            np.testing.assert_allclose(normals, [[0, 0, 1]] * len(normals), atol=1e-9)
        if name == "ceiling":
            np.testing.assert_allclose(normals, [[0, 0, -1]] * len(normals), atol=1e-9)


def _door_zones(info, clearance: float = 0.8):
    """Floor in front of each door, on both sides, from the door's centre, width and normal."""
    rooms = info["rooms"]
    for door in info["doors"]:
        (cx, cy), half = door["center"], door["width"] / 2
        across = 0 if door["normal"][0] else 1
        for index, side in zip(door["rooms"], (-1, 1), strict=True):
            bounds = rooms[index]["bounds"]
            face = bounds[across + 2] if side < 0 else bounds[across]
            near, far = sorted((face, face + side * clearance))
            if across == 0:
                yield index, (near, cy - half, far, cy + half)
            else:
                yield index, (cx - half, near, cx + half, far)


def test_furniture_stays_in_its_room_off_doorways_and_off_each_other(houses):
    for name, house in houses.items():
        info = house.info
        solid = [f for f in info["furniture"] if f["kind"] != "rug"]
        for item in info["furniture"]:
            x0, y0, x1, y1 = info["rooms"][item["room"]]["bounds"]
            bx0, by0, bx1, by1 = item["bounds"]
            assert bx0 >= x0 - 1e-3 and by0 >= y0 - 1e-3, (name, item)
            assert bx1 <= x1 + 1e-3 and by1 <= y1 + 1e-3, (name, item)
        for a, b in itertools.combinations(solid, 2):
            if a["z_min"] < b["height"] and b["z_min"] < a["height"]:
                assert _overlap_area(a["bounds"], b["bounds"]) < 1e-6, (name, a, b)
        for room, zone in _door_zones(info):
            for item in solid:
                assert _overlap_area(zone, item["bounds"]) < 1e-6, (name, room, item)


def test_a_walkway_of_0_6_m_joins_every_door_of_a_room(houses):
    """Furniture footprints (of pieces at robot height) rasterised at 1 cm in each room with two
    or more doors: the floor a 0.6 m wide person can stand on links a spot 0.3 m in front of
    each door to all the others."""
    cell, half = 0.01, 0.3
    for name, house in houses.items():
        info = house.info
        zones = list(_door_zones(info))
        for index, room in enumerate(info["rooms"]):
            mine = [zone for room_index, zone in zones if room_index == index]
            if len(mine) < 2:
                continue
            x0, y0, x1, y1 = room["bounds"]
            xs = x0 + cell * (np.arange(round((x1 - x0) / cell)) + 0.5)
            ys = y0 + cell * (np.arange(round((y1 - y0) / cell)) + 0.5)
            gx, gy = np.meshgrid(xs, ys)
            free = np.ones(gx.shape, bool)
            for item in info["furniture"]:
                if item["room"] == index and item["z_min"] < 1.5 and item["height"] > 0.1:
                    bx0, by0, bx1, by1 = item["bounds"]
                    free &= ~((gx > bx0) & (gx < bx1) & (gy > by0) & (gy < by1))
            # a person's centre keeps 0.3 m from furniture and walls (to a cell's rounding);
            # the doors' clear zones join the walkway wherever it reaches them
            reach = ndimage.distance_transform_edt(np.pad(free, 1, constant_values=False))
            walkable = reach[1:-1, 1:-1] * cell >= half - cell
            labels, _ = ndimage.label(walkable | _in_zones(gx, gy, mine))
            pieces = {int(np.bincount(labels[_in_zones(gx, gy, [zone])]).argmax()) for zone in mine}
            assert len(pieces) == 1, (name, room["name"])


def _in_zones(gx, gy, zones) -> np.ndarray:
    inside = np.zeros(gx.shape, bool)
    for zx0, zy0, zx1, zy1 in zones:
        inside |= (gx > zx0) & (gx < zx1) & (gy > zy0) & (gy < zy1)
    return inside


def test_furniture_does_not_intersect_walls(houses):
    for name in SAMPLE:
        house = houses[name]
        walls = _triangles(house, _is_wall)
        # The oracle does see walls: points just outside each room's corners lie in a wall.
        corners = np.array(
            [
                [x + dx, y + dy, 1.0]
                for x0, y0, x1, y1 in (room["bounds"] for room in house.info["rooms"])
                for x, dx in ((x0, -0.03), (x1, 0.03))
                for y, dy in ((y0, -0.03), (y1, 0.03))
            ]
        )
        assert np.all(_winding(walls, corners) > 0), name
        for item in house.info["furniture"]:
            z = min(1.0, (item["z_min"] + item["height"]) / 2)
            assert _solid_fraction(walls, item["bounds"], z) == 0.0, (name, item)


def test_doors_are_openings_under_a_lintel(houses):
    for name in SAMPLE:
        house = houses[name]
        walls = _triangles(house, _is_wall)
        wall_height = house.info["wall_height"]
        for door in house.info["doors"]:
            # Off the exact centre, which lies on the diagonals of the lintel's faces.
            (cx, cy), height = np.add(door["center"], [0.013, 0.017]), door["height"]
            assert 2.0 <= height < wall_height
            column = np.array([[cx, cy, 0.5], [cx, cy, height - 0.05], [cx, cy, height + 0.05]])
            np.testing.assert_array_equal(_winding(walls, column) > 0, [False, False, True])


def test_tables_are_open_underneath_and_cabinets_are_not(houses):
    open_kinds = {"dining_table", "desk", "coffee_table", "console_table"}
    closed_kinds = {"wardrobe", "dresser", "sideboard", "bed", "sofa"}
    seen = set()
    for name in SAMPLE:
        house = houses[name]
        furniture = _triangles(house, lambda n: n.startswith("furniture_"))
        for item in house.info["furniture"]:
            kind, top = item["kind"], item["height"]
            if kind in open_kinds:
                assert _solid_fraction(furniture, item["bounds"], top / 2 - 0.02) < 0.1, item
                assert _solid_fraction(furniture, item["bounds"], top - 0.01) > 0.9, item
                seen.add("open")
            elif kind in closed_kinds:
                assert _solid_fraction(furniture, item["bounds"], 0.2) > 0.85, item
                seen.add("closed")
    assert seen == {"open", "closed"}


def _obstacle_raster(house, cell: float = 0.05):
    """Cells under any triangle that reaches into the robot's height band, dilated by its
    radius: what a robot centre cannot occupy. Returns (blocked, x0, y0)."""
    x0, y0, x1, y1 = house.info["bounds"]
    shape = (int(np.ceil((y1 - y0) / cell)) + 1, int(np.ceil((x1 - x0) / cell)) + 1)
    blocked = np.zeros(shape, dtype=bool)
    triangles = _triangles(house, lambda n: True)
    z_lo, z_hi = triangles[:, :, 2].min(axis=1), triangles[:, :, 2].max(axis=1)
    for tri in triangles[(z_lo < OBSTACLE_BAND[1]) & (z_hi > OBSTACLE_BAND[0])]:
        (cx0, cy0), (cx1, cy1) = tri[:, :2].min(axis=0), tri[:, :2].max(axis=0)
        rows = slice(int((cy0 - y0) / cell), int((cy1 - y0) / cell) + 1)
        cols = slice(int((cx0 - x0) / cell), int((cx1 - x0) / cell) + 1)
        blocked[rows, cols] = True
    r = int(round(ROBOT_RADIUS / cell))
    disk = np.add.outer(np.arange(-r, r + 1) ** 2, np.arange(-r, r + 1) ** 2) <= r * r
    return ndimage.binary_dilation(blocked, structure=disk), x0, y0


def test_every_room_is_reachable_through_its_doors(houses):
    cell = 0.05
    for name in SAMPLE:
        house = houses[name]
        blocked, x0, y0 = _obstacle_raster(house, cell)
        labels, _ = ndimage.label(~blocked)
        door_labels = {
            labels[int((cy - y0) / cell), int((cx - x0) / cell)]
            for cx, cy in (door["center"] for door in house.info["doors"])
        }
        assert len(door_labels) == 1 and 0 not in door_labels, name
        (main,) = door_labels
        for room in house.info["rooms"]:
            bx0, by0, bx1, by1 = room["bounds"]
            rows = slice(int((by0 - y0) / cell) + 1, int((by1 - y0) / cell))
            cols = slice(int((bx0 - x0) / cell) + 1, int((bx1 - x0) / cell))
            free = labels[rows, cols][~blocked[rows, cols]]
            assert np.mean(free == main) > 0.5, (name, room["name"])


def test_written_glb_is_y_up_and_keeps_its_textures(houses, tmp_path):
    house = houses["val_00"]
    glb, sidecar = write_house(house, tmp_path)
    assert (glb.name, sidecar.name) == ("val_00.glb", "val_00.json")
    assert glb.stat().st_size < 1_000_000
    written = json.loads(sidecar.read_text())
    assert written.pop("glb_sha256") == hashlib.sha256(glb.read_bytes()).hexdigest()
    assert written == house.info
    loaded = trimesh.load(glb, force="scene")
    assert set(loaded.geometry) == set(house.scene.geometry)
    for name, geometry in loaded.geometry.items():
        original = house.scene.geometry[name]
        # (x, y, z) z-up is stored as (x, z, -y).
        expected = original.vertices[:, [0, 2, 1]] * [1.0, 1.0, -1.0]
        np.testing.assert_allclose(geometry.vertices, expected, atol=1e-5)
        image = original.visual.material.baseColorTexture
        if image is not None:
            assert isinstance(geometry.visual, trimesh.visual.TextureVisuals), name
            texture = geometry.visual.material.baseColorTexture
            assert isinstance(texture, Image.Image), name
            np.testing.assert_array_equal(np.asarray(texture.convert("RGB")), np.asarray(image))
    textured = [n for n, g in loaded.geometry.items() if g.visual.material.baseColorTexture]
    assert all(f"floor_{room['name']}" in textured for room in house.info["rooms"])


def test_dimensions_are_those_of_real_homes(houses):
    """Walls, doors and corridors within the ranges HouseStyle documents, measured on the mesh:
    each door's opening between its jambs, each corridor's clear width between its walls."""
    for name, house in houses.items():
        info = house.info
        inner, outer = info["wall_thickness"]["inner"], info["wall_thickness"]["outer"]
        assert 0.115 <= inner <= 0.13 and 0.16 <= outer <= 0.30, name
        for door in info["doors"]:
            assert 0.70 - 1e-9 <= door["width"] <= 0.86 + 1e-9, (name, door)
        for room in info["rooms"]:
            if room["kind"] == "corridor":
                x0, y0, x1, y1 = room["bounds"]
                assert min(x1 - x0, y1 - y0) >= 0.95 - 1e-6, (name, room)
        floor = sum(
            (r["bounds"][2] - r["bounds"][0]) * (r["bounds"][3] - r["bounds"][1])
            for r in info["rooms"]
        )
        assert 30.0 <= floor <= 130.0, name
    floors = [
        sum(
            (r["bounds"][2] - r["bounds"][0]) * (r["bounds"][3] - r["bounds"][1])
            for r in h.info["rooms"]
        )
        for h in houses.values()
    ]
    # the single-floor Gibson homes of the navigation benchmarks: median 66 m^2, 5 rooms
    assert 50.0 <= float(np.median(floors)) <= 80.0
    assert 4 <= np.median([len(h.info["rooms"]) for h in houses.values()]) <= 6


def test_each_door_is_as_wide_as_its_info_says_on_the_mesh(houses):
    """Open3D rays from each door's centre along its wall, 0.5 m above the floor: the opening
    between the jambs is the door's width."""
    from cmn_taichi.open3d_loader import import_open3d

    o3d = import_open3d()
    for name, house in houses.items():
        triangles = _triangles(house, lambda _: True).astype(np.float32)
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(
            o3d.core.Tensor(triangles.reshape(-1, 3)),
            o3d.core.Tensor(np.arange(len(triangles) * 3, dtype=np.uint32).reshape(-1, 3)),
        )
        rays = []
        for door in house.info["doors"]:
            cx, cy = door["center"]
            dx, dy = (0.0, 1.0) if door["normal"][0] == 1.0 else (1.0, 0.0)
            rays += [[cx, cy, 0.5, dx, dy, 0.0], [cx, cy, 0.5, -dx, -dy, 0.0]]
        hits = scene.cast_rays(o3d.core.Tensor(np.array(rays, dtype=np.float32)))
        openings = hits["t_hit"].numpy().reshape(-1, 2).sum(axis=1)
        widths = [door["width"] for door in house.info["doors"]]
        np.testing.assert_allclose(openings, widths, atol=2e-3, err_msg=name)


def test_a_style_rebuilds_the_same_layout_to_other_dimensions():
    from cmn_taichi.scene.layout import HouseStyle

    # equal ends fix a dimension; the corridors keep their centre lines when the clear width
    # is shifted by the change of the thickest interior wall
    base = generate_house(3004, "base", HouseStyle(inner_wall=(0.1, 0.1), outer_wall=(0.2, 0.2)))
    thick = generate_house(
        3004,
        "thick",
        HouseStyle(inner_wall=(0.16, 0.16), outer_wall=(0.3, 0.3), hallway_width=(0.89, 1.19)),
    )
    narrow = generate_house(3004, "narrow", HouseStyle(door_width=(0.7, 0.75))).info
    base, thick = base.info, thick.info
    assert thick["wall_thickness"] == {"inner": 0.16, "outer": 0.3}
    assert len(base["rooms"]) == len(thick["rooms"])
    for a, b in zip(base["rooms"], thick["rooms"], strict=True):
        x0, y0, x1, y1 = a["bounds"]
        u0, v0, u1, v1 = b["bounds"]
        # each side moves in by half the extra thickness: 0.03 m inside, 0.05 m outside
        for shrink in (u0 - x0, v0 - y0, x1 - u1, y1 - v1):
            assert shrink == pytest.approx(0.03, abs=1e-6) or shrink == pytest.approx(
                0.05, abs=1e-6
            )
    outer = np.array(thick["bounds"]) - np.array(base["bounds"])
    np.testing.assert_allclose(outer, [-0.05, -0.05, 0.05, 0.05], atol=1e-6)
    assert all(0.7 - 1e-9 <= d["width"] <= 0.75 + 1e-9 for d in narrow["doors"])


def test_the_bundled_houses_are_what_the_generator_makes_today():
    """A change to the generator must regenerate meshes/ (and its figure), or this fails."""
    from cmn_taichi.scene.catalog import BUNDLED_DIR
    from cmn_taichi.scene.houses import glb_bytes

    for name in ("test_00", "test_01", "train_00"):
        house = generate_house(house_seed(name), name)
        assert (BUNDLED_DIR / f"{name}.glb").read_bytes() == glb_bytes(house), name
        stored = json.loads((BUNDLED_DIR / f"{name}.json").read_text())
        assert stored == json.loads(json.dumps(house.info)), name

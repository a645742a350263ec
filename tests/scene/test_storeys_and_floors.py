"""Houses of several storeys and rooms without a floor: the bundled house test_01 stacked 2.8 m
above itself is read upright in every up axis, refused without a floor height (its storeys
listed) and, given one, cut on that storey as the house alone is; a room of walls and a table
has no floor (the table top is not one: the walls go on below it)."""

import json

import numpy as np
import pytest
import trimesh
from helpers import box, flatten, room_scene, rotate_to_up

from cmn_taichi.config import NavigableConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.scene.catalog import BUNDLED_DIR
from cmn_taichi.scene.loading import load_mesh, mesh_from_scene
from cmn_taichi.scene.navigable import compute_navigable_space, walls_go_on_below

STOREY_HEIGHT = 2.8  # [m] floor to floor


@pytest.fixture(scope="module")
def house():
    """test_01 as a z-up trimesh (its file is y up) and its navigable space alone."""
    mesh = load_mesh(BUNDLED_DIR / "test_01.glb")
    space = compute_navigable_space(mesh)
    return trimesh.Trimesh(mesh.vertices, mesh.faces, process=False), space


def _stacked(mesh: trimesh.Trimesh, storeys: int = 2) -> trimesh.Trimesh:
    copies = []
    for k in range(storeys):
        copy = mesh.copy()
        copy.vertices = mesh.vertices + [0.0, 0.0, k * STOREY_HEIGHT]
        copies.append(copy)
    return trimesh.util.concatenate(copies)


@pytest.mark.parametrize("up", ["x", "y", "z"])
def test_a_two_storey_house_is_read_upright_in_every_up_axis(tmp_path, house, up):
    """The stacked house spans no storey along any axis (5.24 m up): it was read on its side,
    the axis with the most flat area (its walls, both faces of each) taken for up."""
    z_up, _ = house
    two = _stacked(z_up)
    rotate_to_up(two, up).export(tmp_path / "two.ply")
    mesh = load_mesh(tmp_path / "two.ply")
    assert mesh.up_axis == up, mesh.up_reason
    assert "stack of storeys (2 in 5.24 m)" in mesh.up_reason
    np.testing.assert_allclose(mesh.bounds, two.bounds, atol=1e-4)


def test_without_a_floor_height_the_storeys_are_listed_and_with_one_each_is_cut(tmp_path, house):
    z_up, alone = house
    two = load_mesh(_written(tmp_path, _stacked(z_up)), up="z")
    with pytest.raises(CmnError) as refused:
        compute_navigable_space(two)
    words = "2 storeys, their floors at 0.00 and 2.80 m; choose one with --floor-height"
    assert words in str(refused.value)
    # each storey is the house alone: the same navigable cells, on its own floor
    for storey in range(2):
        height = alone.floor_height + storey * STOREY_HEIGHT
        space = compute_navigable_space(two, NavigableConfig(floor_height=height))
        assert space.spec == alone.spec
        np.testing.assert_array_equal(space.navigable, alone.navigable)


def _written(folder, mesh: trimesh.Trimesh):
    path = folder / "two.ply"
    mesh.export(path)
    return path


def test_maps_refuses_a_two_storey_house_in_one_line_and_cuts_the_storey_asked_for(
    tmp_path, house, capsys
):
    from cmn_taichi.cli import main

    z_up, alone = house
    path = _written(tmp_path, _stacked(z_up))
    assert main(["maps", str(path), "--up", "z", "--out", str(tmp_path / "m")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "2 storeys, their floors at 0.00 and 2.80 m" in err
    args = ["maps", str(path), "--up", "z", "--floor-height", "2.8", "--mpp", "0.5", "--json"]
    assert main([*args, "--out", str(tmp_path / "m")]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["floor_height"] == pytest.approx(2.8)
    free = 1.0 - alone.metric_map.mean()  # the house alone's free share of its metric map
    assert report["metric"]["free_fraction"] == pytest.approx(free, abs=1e-9)


@pytest.mark.parametrize("command", ["evaluate", "navigate"])
def test_evaluate_and_navigate_take_the_storey_asked_for(
    tmp_path, house, capsys, command, taichi_cpu
):
    """The upper storey, run as the bundled house alone is run: the same episodes' outcomes
    (its storey is the same house, 2.8 m up)."""
    from cmn_taichi.cli import main

    z_up, _ = house
    path = tmp_path / "stacked" / "test_01.ply"  # its name seeds the episodes
    path.parent.mkdir()
    _stacked(z_up).export(path)
    args = ["--task", "CG", "--method" if command == "evaluate" else "--method", "cmn"]
    args += ["--mpp", "0.5", "--episodes", "2", "--json"]
    if command == "navigate":
        args.append("--no-figures")
    runs = {}
    for name, mesh in (("alone", BUNDLED_DIR / "test_01.glb"), ("upper", path)):
        extra = ["--up", "z", "--floor-height", "2.8"] if name == "upper" else []
        out = tmp_path / name
        assert main([command, str(mesh), *extra, *args, "--out", str(out)]) == 0
        runs[name] = json.loads(capsys.readouterr().out)
    key = "results" if command == "evaluate" else "episodes"
    assert runs["upper"][key] == runs["alone"][key]
    refused = [command, str(path), "--up", "z", *args, "--out", str(tmp_path / "r")]
    assert main(refused) == 2
    assert "choose one with --floor-height" in capsys.readouterr().err


def _without_floor(table: bool) -> trimesh.Scene:
    scene = trimesh.Scene()
    for name, geometry in room_scene(4.0, 3.0, table=table).geometry.items():
        if name != "floor":
            scene.add_geometry(geometry, geom_name=name)
    return scene


def test_a_room_of_walls_and_a_table_has_no_floor():
    """The table top (1 x 1 m at 0.775 m) is the only upward surface with headroom, and was
    taken for the floor; the walls go on 0.775 m below it, so it is not the one they stand on."""
    mesh = mesh_from_scene(_without_floor(table=True), up="z")
    with pytest.raises(CmnError, match="no floor: the walls go on below every large upward"):
        compute_navigable_space(mesh)
    with pytest.raises(CmnError, match=r"lowest at z = 0\.7[78] m: a table or a bed\?"):
        compute_navigable_space(mesh)
    # with its floor, the same room stands on it, the table top an obstacle on it
    space = compute_navigable_space(mesh_from_scene(room_scene(4.0, 3.0), up="z"))
    assert space.floor_height == pytest.approx(0.0, abs=1e-6)
    assert not space.is_navigable(2.0, 1.5) and space.is_navigable(0.5, 0.5)


def _walls(bottom: float, width: float = 4.0, depth: float = 3.0) -> np.ndarray:
    """The side triangles of a room's four 0.1 m walls, from ``bottom`` to 2.5 m."""
    scene = room_scene(width, depth, table=False)
    walls = flatten(trimesh.Scene([g for n, g in scene.geometry.items() if n.startswith("wall")]))
    walls.vertices[walls.vertices[:, 2] < 0.0, 2] = bottom
    return walls.triangles[np.abs(walls.face_normals[:, 2]) <= 0.7]


def _top(size_x: float, size_y: float, centre, height: float) -> np.ndarray:
    """The upward triangles of a flat top of ``size_x`` x ``size_y`` m at ``height``."""
    top = box([size_x, size_y, 0.02], [*centre, height - 0.01])
    return top.triangles[top.face_normals[:, 2] > 0.7]


def test_walls_go_on_below_a_table_top_and_not_below_the_floor():
    """Hand-worked, on a 4 x 3 m room's walls from 0 to 2.5 m; the bands are 0.4 m high, from
    0.1 m off the height. Below the floor (0) nothing lies; below a 1 x 1 m table top in the
    middle at 0.8 m, the walls around it as much as above it; below 0.4 m, 0.3 m of wall
    against 0.4 m above (a coffee table is no floor either). Walls that go on 0.5 m below the
    floor (modelled through its slab) stand under its edge, and so stand on it; beside a table
    top they are still the walls around it."""
    floor = _top(4.0, 3.0, (2.0, 1.5), 0.0)
    sides = _walls(0.0)
    assert not walls_go_on_below(sides, floor, 0.0)
    assert walls_go_on_below(sides, _top(1.0, 1.0, (2.0, 1.5), 0.8), 0.8)
    assert walls_go_on_below(sides, _top(1.0, 1.0, (2.0, 1.5), 0.4), 0.4)
    through = _walls(-0.5)
    assert not walls_go_on_below(through, floor, 0.0)
    assert walls_go_on_below(through, _top(1.0, 1.0, (2.0, 1.5), 0.4), 0.4)


@pytest.mark.parametrize("slab", [0.02, 0.2, 0.3])
@pytest.mark.parametrize("through", [0.0, 0.21, 0.5])
def test_a_floor_on_a_slab_that_the_walls_pass_through_is_the_floor(slab, through):
    """As habitat-sim's test room (simple_room.glb) is modelled: an 11 x 11 m floor whose top
    is at 0.15 m, on a slab ``slab`` m thick, its walls reaching ``through`` m below the
    floor's top (0.21 m there). The walls and the slab's sides go on below the floor, under
    its edge: it is the floor they stand on, with the room's inside free."""
    top = 0.15
    scene = trimesh.Scene()
    scene.add_geometry(box([11.0, 11.0, slab], [5.5, 5.5, top - slab / 2]), geom_name="floor")
    for i, (extents, centre) in enumerate(
        [
            ([11.2, 0.1], [5.5, -0.05]),
            ([11.2, 0.1], [5.5, 11.05]),
            ([0.1, 11.0], [-0.05, 5.5]),
            ([0.1, 11.0], [11.05, 5.5]),
        ]
    ):
        height = 2.0 + through
        scene.add_geometry(
            box([*extents, height], [*centre, top - through + height / 2]), geom_name=f"w{i}"
        )
    space = compute_navigable_space(mesh_from_scene(scene, up="z"))
    assert space.floor_height == pytest.approx(top, abs=1e-6)
    assert space.is_navigable(5.5, 5.5) and space.is_navigable(1.0, 10.0)
    x_min, x_max, y_min, y_max = space.navigable_bounds()
    assert x_min == pytest.approx(0.1, abs=0.06) and x_max == pytest.approx(10.9, abs=0.06)


def test_a_fine_grid_of_more_cells_than_a_grid_may_hold_is_refused_before_it_is_made():
    mesh = mesh_from_scene(room_scene(4.0, 3.0), up="z")
    with pytest.raises(CmnError, match="more than the 100,000,000 a grid may hold"):
        compute_navigable_space(mesh, NavigableConfig(cell_size=1e-4))


def test_a_roof_wider_than_the_house_is_not_its_floor():
    """A flat roof slab overhanging the room three times over (its top 3 x the floor's area, at
    2.6 m): the fullest upward height, but with no house above it, so the floor stays the
    floor; without the headroom rule the roof would be the fullest candidate and the floor,
    under a third of it, none."""
    scene = room_scene(4.0, 3.0, table=False)
    scene.add_geometry(box([12.0, 9.0, 0.1], [2.0, 1.5, 2.55]), geom_name="roof")
    space = compute_navigable_space(mesh_from_scene(scene, up="z"))
    assert abs(space.floor_height) < 0.05
    assert space.navigable.mean() > 0.05  # the room's floor, not the roof's top

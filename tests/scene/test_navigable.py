"""Navigable space on hand-made scenes, and slab rasterisation against a sampling oracle."""

import numpy as np
import pytest
from helpers import box, room_scene
from scipy import ndimage

from cmn_taichi.config import NavigableConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.scene.loading import mesh_from_scene
from cmn_taichi.scene.navigable import compute_navigable_space, dilate_disk, rasterize_slab

CELL = 0.05


def _sampled_footprint(triangles, z_low, z_high, spec, sub=8):
    """Oracle: sample each triangle densely, keep points inside the slab, and mark the
    sub-cells (``sub`` per cell side) that the kept points fall in."""
    fine = np.zeros((spec.rows * sub, spec.cols * sub), dtype=bool)
    steps = np.linspace(0.0, 1.0, 200)
    u, v = np.meshgrid(steps, steps)
    inside = u + v <= 1.0
    u, v = u[inside], v[inside]
    for tri in triangles:
        points = (1 - u - v)[:, None] * tri[0] + u[:, None] * tri[1] + v[:, None] * tri[2]
        points = points[(points[:, 2] >= z_low) & (points[:, 2] <= z_high)]
        r = np.floor((spec.origin_y - points[:, 1]) / spec.cell_size * sub).astype(int)
        c = np.floor((points[:, 0] - spec.origin_x) / spec.cell_size * sub).astype(int)
        ok = (r >= 0) & (r < fine.shape[0]) & (c >= 0) & (c < fine.shape[1])
        fine[r[ok], c[ok]] = True
    return fine


def test_slab_rasterisation_matches_a_sampling_oracle_within_one_cell():
    rng = np.random.default_rng(3)
    spec = GridSpec(0.0, 2.0, 0.1, 20, 20)
    triangles = np.concatenate(
        [
            rng.uniform([0.2, 0.2, -0.5], [1.8, 1.8, 2.0], size=(12, 3, 3)),
            # vertical faces (zero-area footprints), like walls
            np.array([[[0.3, 1.0, 0.0], [1.5, 1.0, 0.0], [1.5, 1.0, 2.0]]]),
            np.array([[[0.5, 0.3, -1.0], [0.5, 1.7, 3.0], [0.5, 0.3, 3.0]]]),
        ]
    )
    z_low, z_high = 0.1, 1.5
    ours = rasterize_slab(triangles, z_low, z_high, spec)
    fine = _sampled_footprint(triangles, z_low, z_high, spec)
    sub_counts = fine.reshape(20, 8, 20, 8).sum(axis=(1, 3))
    solidly_covered = sub_counts >= 32  # half of a cell's 64 sub-cells
    near = ndimage.binary_dilation(sub_counts > 0, structure=np.ones((3, 3), bool))
    assert np.all(ours[solidly_covered]), "a half-covered cell was missed"
    assert not np.any(ours & ~near), "a cell more than a cell away from any footprint was marked"
    # the vertical faces leave lines of cells: the first whole, the second where z is in the
    # slab, i.e. y in [0.3, 1.175] (rows 9 to 17)
    assert ours[10, 3:15].all() and ours[9:17, 5].all()


def test_room_with_a_table_on_legs():
    mesh = mesh_from_scene(room_scene(4.0, 3.0, table=True), up="z")
    space = compute_navigable_space(mesh)
    assert space.floor_height == pytest.approx(0.0, abs=1e-6)
    # free floor: the room inside the walls, shrunk by the robot radius, minus the table top
    # grown by the radius: 3.8 x 2.8 - 1.2 x 1.2 = 9.2 m^2, within a cell of rounding per edge
    area = space.navigable.sum() * CELL**2
    assert area == pytest.approx(3.8 * 2.8 - 1.2 * 1.2, rel=0.06)
    assert space.largest_component_fraction == 1.0
    assert not space.is_navigable(2.0, 1.5)  # under the table top
    assert space.is_navigable(0.5, 0.5)
    assert not space.is_navigable(0.03, 1.5)  # within the radius of the west wall
    assert not space.is_navigable(-1.0, 1.0)  # outside the house
    metric = space.metric_map
    assert metric.dtype == np.uint8 and set(np.unique(metric)) == {0, 1}


def test_things_above_the_robot_or_flat_on_the_floor_are_not_obstacles():
    scene = room_scene(4.0, 3.0, table=False)
    scene.add_geometry(box([1.0, 0.4, 0.05], [2.0, 1.5, 1.7]), geom_name="high_shelf")
    scene.add_geometry(box([1.5, 1.0, 0.01], [2.0, 1.0, 0.005]), geom_name="rug")
    space = compute_navigable_space(mesh_from_scene(scene, up="z"))
    assert space.is_navigable(2.0, 1.5) and space.is_navigable(2.0, 1.0)
    assert not space.obstacles[space.spec.world_to_cell(2.0, 1.5)]


def test_floor_height_is_found_when_the_house_is_raised():
    scene = room_scene(4.0, 3.0)
    mesh = mesh_from_scene(scene, up="z")
    mesh.vertices[:, 2] += 3.0
    space = compute_navigable_space(mesh)
    assert space.floor_height == pytest.approx(3.0, abs=1e-5)
    assert not space.is_navigable(2.0, 1.5)  # the table still blocks


def test_a_door_joins_two_rooms_and_a_closed_wall_splits_them():
    def two_rooms(door: bool):
        scene = room_scene(6.0, 3.0, table=False)
        if door:  # partition at x = 3 with a 0.9 m opening at y in [1.0, 1.9]
            scene.add_geometry(box([0.1, 1.0, 2.5], [3.0, 0.5, 1.25]), geom_name="p1")
            scene.add_geometry(box([0.1, 1.1, 2.5], [3.0, 2.45, 1.25]), geom_name="p2")
        else:
            scene.add_geometry(box([0.1, 3.0, 2.5], [3.0, 1.5, 1.25]), geom_name="p")
        return compute_navigable_space(mesh_from_scene(scene, up="z"))

    open_space = two_rooms(door=True)
    assert open_space.is_navigable(1.0, 1.5) and open_space.is_navigable(5.0, 1.5)
    assert open_space.largest_component_fraction == 1.0
    closed = two_rooms(door=False)
    assert closed.largest_component_fraction == pytest.approx(0.5, abs=0.02)
    assert closed.is_navigable(1.0, 1.5) != closed.is_navigable(5.0, 1.5)


def test_disk_dilation_matches_distance_oracle():
    mask = np.zeros((15, 15), bool)
    mask[7, 7] = mask[2, 12] = True
    grown = dilate_disk(mask, 2.5)
    rows, cols = np.indices(mask.shape)
    dist = np.minimum(np.hypot(rows - 7, cols - 7), np.hypot(rows - 2, cols - 12))
    np.testing.assert_array_equal(grown, dist <= 2.5)


def test_a_mesh_without_free_floor_is_a_clear_error():
    scene = room_scene(2.0, 2.0, table=False)
    scene.add_geometry(box([2.0, 2.0, 1.0], [1.0, 1.0, 0.5]), geom_name="filling_cabinet")
    with pytest.raises(CmnError, match="no free floor"):
        compute_navigable_space(mesh_from_scene(scene, up="z"), NavigableConfig())

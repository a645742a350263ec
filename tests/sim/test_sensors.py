"""Sensors: the Task CG crop worked by hand for all four headings, off the map, fresh arrays;
the panorama sensor against the renderer."""

import numpy as np
import pytest

from cmn_taichi.actions import EAST, NORTH, SOUTH, WEST
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.sim.sensors import GridSensor

# Around the centre cell (2, 2) the map reads, north at the top:
#   1 1 0
#   0 0 0
#   0 0 1
# which no rotation or mirror maps onto itself.
MAP = np.array(
    [
        [1, 1, 1, 1, 1],
        [1, 1, 1, 0, 1],
        [1, 0, 0, 0, 1],
        [1, 0, 0, 1, 1],
        [1, 1, 1, 1, 1],
    ],
    dtype=np.uint8,
)
SPEC = GridSpec(0.0, 1.5, 0.3, 5, 5)
CENTRE = (0.75, 0.75)  # the world point at the centre of cell (2, 2)

# Egocentric: the top row lies ahead of the robot, read from its left to its right.
EXPECTED = {
    NORTH: [[1, 1, 0], [0, 0, 0], [0, 0, 1]],
    EAST: [[0, 0, 1], [1, 0, 0], [1, 0, 0]],  # ahead: column 3 from north to south
    SOUTH: [[1, 0, 0], [0, 0, 0], [0, 1, 1]],  # ahead: row 3 from east to west
    WEST: [[0, 0, 1], [0, 0, 1], [1, 0, 0]],  # ahead: column 1 from south to north
}


@pytest.mark.parametrize("heading", [EAST, NORTH, WEST, SOUTH])
def test_grid_crop_is_worked_out_for_every_heading(heading):
    sensor = GridSensor(OccupancyMap(MAP, SPEC))
    grid = sensor.observe(np.array([CENTRE]), np.array([heading]))["grid"]
    np.testing.assert_array_equal(grid[0], EXPECTED[heading])


def test_a_batch_of_crops_in_one_call():
    sensor = GridSensor(OccupancyMap(MAP, SPEC))
    headings = np.array([EAST, NORTH, WEST, SOUTH, EAST])
    grid = sensor.observe(np.repeat([CENTRE], 5, axis=0), headings)["grid"]
    assert grid.shape == (5, 3, 3) and grid.dtype == np.uint8
    for crop, heading in zip(grid, headings, strict=True):
        np.testing.assert_array_equal(crop, EXPECTED[heading])


def test_off_the_map_counts_as_occupied():
    # a map without a border: at its north-west corner the crop reaches past two edges
    free = OccupancyMap(np.zeros((3, 3), np.uint8), GridSpec(0.0, 0.9, 0.3, 3, 3))
    grid = GridSensor(free).observe(np.array([[0.15, 0.75]]), np.array([NORTH]))["grid"][0]
    np.testing.assert_array_equal(grid, [[1, 1, 1], [1, 0, 0], [1, 0, 0]])
    grid = GridSensor(free).observe(np.array([[0.15, 0.75]]), np.array([SOUTH]))["grid"][0]
    np.testing.assert_array_equal(grid, [[0, 0, 1], [0, 0, 1], [1, 1, 1]])


def test_observations_are_fresh_arrays():
    occupancy = OccupancyMap(MAP.copy(), SPEC)
    sensor = GridSensor(occupancy)
    first = sensor.observe(np.array([CENTRE]), np.array([NORTH]))["grid"]
    first[:] = 7
    again = sensor.observe(np.array([CENTRE]), np.array([NORTH]))["grid"]
    np.testing.assert_array_equal(again[0], EXPECTED[NORTH])
    np.testing.assert_array_equal(occupancy.grid, MAP)


def test_even_sizes_are_refused():
    with pytest.raises(ValueError, match="odd"):
        GridSensor(OccupancyMap(MAP, SPEC), size=4)


def test_the_authors_cell_is_half_a_cell_south_east():
    """--cell-offset authors: the authors' code's c = floor((x - min_x) / MPP) + 2 and
    r = floor((z - min_z) / MPP) + 2 (Habitat's z runs south), with min the first sample point,
    the centre of cell (1, 1) of a map with its one-cell border."""
    from cmn_taichi.maps.coarse import robot_cells

    spec = GridSpec(0.0, 3.0, 0.3, 10, 10)
    min_x, max_y = 0.45, 2.55  # the first sample point: cell (1, 1)'s centre
    rng = np.random.default_rng(3)
    xy = np.column_stack([rng.uniform(0.5, 2.5, 200), rng.uniform(0.5, 2.5, 200)])
    authors = robot_cells(spec, xy, "authors")
    np.testing.assert_array_equal(authors[:, 1], np.floor((xy[:, 0] - min_x) / 0.3) + 2)
    np.testing.assert_array_equal(authors[:, 0], np.floor((max_y - xy[:, 1]) / 0.3) + 2)
    np.testing.assert_array_equal(robot_cells(spec, xy), np.column_stack(spec.world_to_cell(*xy.T)))


def test_the_crop_at_the_nearest_free_cell():
    """--crop-at nearest-free: a robot whose cell is occupied sees the crop of the free cell
    nearest to it; on a free cell, its own."""
    sensor = GridSensor(OccupancyMap(MAP, SPEC), 3, crop_at="nearest-free")
    free = (1.05, 1.05)  # x 1.05: column 3, y 1.05: row 1, a free cell
    own = GridSensor(OccupancyMap(MAP, SPEC), 3)
    at = np.array([CENTRE, free])
    np.testing.assert_array_equal(
        sensor.observe(at, np.array([NORTH] * 2))["grid"],
        own.observe(at, np.array([NORTH] * 2))["grid"],
    )
    wall = np.array([[0.45, 1.05]])  # cell (1, 1): occupied; its nearest free cell is (2, 1)
    below = np.array([[0.45, 0.75]])  # cell (2, 1)
    np.testing.assert_array_equal(
        sensor.observe(wall, np.array([NORTH]))["grid"],
        own.observe(below, np.array([NORTH]))["grid"],
    )

"""Geodesic distance against Euclidean distance in open space and a worked detour."""

import numpy as np
import pytest

from cmn_taichi.grid import GridSpec
from cmn_taichi.scene.geodesic import GeodesicDistance

CELL = 0.05


def test_open_space_distance_is_within_three_percent_of_euclidean():
    spec = GridSpec(0.0, 5.0, CELL, 100, 100)
    geodesic = GeodesicDistance(np.ones(spec.shape, bool), spec)
    goal = spec.cell_to_world(50, 50)
    field = geodesic.distance_field(*goal)
    x, y = spec.cell_to_world(*np.indices(spec.shape))
    euclid = np.hypot(x - goal[0], y - goal[1])
    far = euclid > 0.5
    ratio = field[far] / euclid[far]
    assert ratio.min() >= 1.0 - 1e-9
    assert ratio.max() <= 1.03


def test_detour_around_a_wall_matches_the_taut_string_path():
    # a 4 x 4 m room with a wall along x = 2 from the south edge up to y = 3
    spec = GridSpec(0.0, 4.0, CELL, 80, 80)
    navigable = np.ones(spec.shape, bool)
    wall_col = 40
    wall_rows = slice(20, 80)  # rows 20..79 are y in [0, 3]
    navigable[wall_rows, wall_col] = False
    geodesic = GeodesicDistance(navigable, spec)
    start, goal = spec.cell_to_world(60, 20), spec.cell_to_world(60, 60)
    # the taut string through cell centres bends at the first free cell above the wall's end
    corner = spec.cell_to_world(19, wall_col)
    expected = np.hypot(start[0] - corner[0], start[1] - corner[1]) + np.hypot(
        goal[0] - corner[0], goal[1] - corner[1]
    )
    assert geodesic.distance(start, goal) == pytest.approx(expected, rel=0.03)


def test_unreachable_and_off_grid_points():
    spec = GridSpec(0.0, 1.0, CELL, 20, 20)
    navigable = np.ones(spec.shape, bool)
    navigable[:, 10] = False  # splits the grid in two
    geodesic = GeodesicDistance(navigable, spec)
    assert geodesic.distance((0.225, 0.525), (0.825, 0.525)) == np.inf
    assert geodesic.distance((0.225, 0.525), (0.325, 0.525)) == pytest.approx(0.1, abs=1e-9)
    with pytest.raises(ValueError, match="not navigable"):
        geodesic.distance_field(0.52, 0.5)
    with pytest.raises(ValueError, match="not navigable"):
        geodesic.distance_field(5.0, 5.0)


def test_no_corner_cutting_between_diagonal_obstacles():
    spec = GridSpec(0.0, 0.1, CELL, 2, 2)
    navigable = np.array([[True, False], [False, True]])
    geodesic = GeodesicDistance(navigable, spec)
    assert geodesic.distance(spec.cell_to_world(0, 0), spec.cell_to_world(1, 1)) == np.inf

"""A user's drawing laid over the house it shows: its free space stretched over the navigable
bounds. The oracle is the house's own coarse map as the drawing: laid over the house, it must
land where the coarse map lies."""

import numpy as np
import pytest

from cmn_taichi.errors import CmnError
from cmn_taichi.sim.drawings import drawing_cells, use_drawing
from cmn_taichi.sim.world import load_world


def test_the_coarse_map_as_a_drawing_lands_where_the_coarse_map_lies():
    world = load_world("test_01")
    coarse = world.coarse_map(0.3)
    placed = use_drawing(world, coarse.grid)
    assert world.drawing is placed  # the robot is handed the drawing,
    assert world.coarse_map(0.3) is coarse  # and the coarse map of the same MPP stays
    cells = world.navigable_cells
    x, y = world.space.spec.cell_to_world(cells[:, 0], cells[:, 1])
    # a point-sampled map's free cells overhang the navigable bounds by up to half a cell, which
    # the drawing's free space is stretched to: every point lands within a cell of where the
    # coarse map has it (a flipped or swapped axis would be tens of cells off)
    true_rows, true_cols = coarse.spec.world_to_grid(x, y)
    rows, cols = placed.spec.world_to_grid(x, y)
    assert np.abs(rows - true_rows).max() <= 1.0 and np.abs(cols - true_cols).max() <= 1.0
    assert np.abs(rows - true_rows).mean() <= 0.6 and np.abs(cols - true_cols).mean() <= 0.6
    assert placed.spec.cell_size == pytest.approx(0.3, rel=0.05)


def test_a_drawing_with_no_free_space_is_refused():
    world = load_world("test_01")
    with pytest.raises(CmnError, match="no hand-drawn map"):
        world.drawing  # noqa: B018 (none handed yet)
    with pytest.raises(CmnError, match="no free space"):
        use_drawing(world, np.ones((10, 12), np.uint8))


def test_drawing_cells_make_cells_of_0_3_m_on_average():
    assert drawing_cells(12.0, 7.5) == 40
    assert drawing_cells(3.0, 9.0) == 30

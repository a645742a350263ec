"""Coarse-grid downsampling against a plain NumPy block-mean oracle on hand-made grids."""

import numpy as np
import pytest

from cmn_taichi.config import CoarseMapConfig
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap, coarse_grid_map, occupied_fraction


def _block_mean(grid: np.ndarray, k: int) -> np.ndarray:
    rows, cols = grid.shape
    return grid.reshape(rows // k, k, cols // k, k).mean(axis=(1, 3))


def test_integer_ratio_equals_block_mean():
    rng = np.random.default_rng(0)
    fine = (rng.random((120, 240)) < 0.3).astype(np.uint8)
    fine_spec = GridSpec(2.0, 7.0, 0.05, 120, 240)
    for k in (6, 8, 10):  # MPP 0.3, 0.4, 0.5 over 0.05 m cells
        coarse_spec = GridSpec(2.0, 7.0, 0.05 * k, 120 // k, 240 // k)
        ours = occupied_fraction(fine, fine_spec, coarse_spec)
        np.testing.assert_allclose(ours, _block_mean(fine.astype(float), k), atol=1e-9)


def test_non_integer_ratio_and_offset_equal_a_supersampled_block_mean():
    """Coarse cells of 0.12 m shifted by 0.03 m over 0.05 m cells: supersampled to 0.01 m, both
    grids become whole numbers of sub-cells, and the oracle is a plain block mean again."""
    rng = np.random.default_rng(1)
    fine = (rng.random((24, 30)) < 0.4).astype(np.uint8)
    fine_spec = GridSpec(0.0, 1.2, 0.05, 24, 30)
    coarse_spec = GridSpec(0.03, 1.17, 0.12, 9, 12)  # reaches past the fine grid's east edge
    sub = np.kron(fine, np.ones((5, 5), np.uint8)).astype(float)  # 0.01 m sub-cells
    padded = np.ones((200, 200))  # outside the fine grid counts as occupied
    padded[:120, :150] = sub
    window = padded[3 : 3 + 9 * 12, 3 : 3 + 12 * 12]  # 0.03 m offset = 3 sub-cells each way
    expected = _block_mean(window, 12)
    ours = occupied_fraction(fine, fine_spec, coarse_spec)
    np.testing.assert_allclose(ours, expected, atol=1e-9)


def test_threshold_is_strictly_above_and_the_border_is_occupied():
    # one 0.3 m coarse cell covers 6 x 6 fine cells: 18 occupied is exactly half
    fine = np.zeros((18, 18), np.uint8)
    fine[0:6, 6:12].flat[:18] = 1  # cell (1, 2) of the bordered map: fraction 0.5
    fine[6:12, 0:6].flat[:19] = 1  # cell (2, 1): 19 / 36 > 0.5
    metric = OccupancyMap(fine, GridSpec(0.0, 0.9, 0.05, 18, 18))
    majority = CoarseMapConfig(occupancy_threshold=0.5)
    coarse = coarse_grid_map(metric, 0.3, bounds=(0.0, 0.9, 0.0, 0.9), config=majority)
    assert coarse.grid.shape == (5, 5)
    assert (coarse.spec.origin_x, coarse.spec.origin_y) == pytest.approx((-0.3, 1.2))
    assert coarse.grid[1, 2] == 0 and coarse.grid[2, 1] == 1
    assert coarse.grid[0].all() and coarse.grid[-1].all()
    assert coarse.grid[:, 0].all() and coarse.grid[:, -1].all()
    assert coarse.grid[1:-1, 1:-1].sum() == 1
    loose = coarse_grid_map(
        metric, 0.3, (0.0, 0.9, 0.0, 0.9), CoarseMapConfig(occupancy_threshold=0.4)
    )
    assert loose.grid[1, 2] == 1


@pytest.mark.parametrize("mpp", [0.3, 0.4, 0.5])
@pytest.mark.parametrize("offset_cells", range(10))
def test_default_threshold_keeps_every_wall_and_door(mpp, offset_cells):
    """A 0.3 m wall band (0.1 m wall + 0.1 m robot radius each side) across a 6 m room, with a
    0.7 m navigable door opening, at every placement relative to the coarse cells: the wall
    stays closed on the coarse map except at the door, which stays open."""
    from scipy import ndimage

    fine = np.zeros((120, 120), np.uint8)  # 6 m x 6 m at 0.05 m
    top = 50 + offset_cells  # the band's first row moves through a whole coarse cell
    fine[top : top + 6, :] = 1
    fine[top : top + 6, 60 + offset_cells : 74 + offset_cells] = 0  # the door: 14 cells = 0.7 m
    metric = OccupancyMap(fine, GridSpec(0.0, 6.0, 0.05, 120, 120))
    coarse = coarse_grid_map(metric, mpp, bounds=(0.0, 6.0, 0.0, 6.0)).grid
    free = coarse == 0
    labels, count = ndimage.label(free)
    assert count == 1, "the door must join the two halves"
    # without the door the wall must split the room
    fine[top : top + 6, :] = 1
    closed = coarse_grid_map(metric, mpp, bounds=(0.0, 6.0, 0.0, 6.0)).grid
    assert ndimage.label(closed == 0)[1] == 2, "a wall vanished from the coarse map"

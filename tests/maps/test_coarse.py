"""Coarse-grid maps: point sampling against the fine grid read at each sample point, the area
rule against a plain NumPy block-mean oracle, on hand-made grids."""

import numpy as np
import pytest

from cmn_taichi.config import CoarseMapConfig
from cmn_taichi.errors import CmnError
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
    majority = CoarseMapConfig(method="area", occupancy_threshold=0.5)
    coarse = coarse_grid_map(metric, 0.3, bounds=(0.0, 0.9, 0.0, 0.9), config=majority)
    assert coarse.grid.shape == (5, 5)
    assert (coarse.spec.origin_x, coarse.spec.origin_y) == pytest.approx((-0.3, 1.2))
    assert coarse.grid[1, 2] == 0 and coarse.grid[2, 1] == 1
    assert coarse.grid[0].all() and coarse.grid[-1].all()
    assert coarse.grid[:, 0].all() and coarse.grid[:, -1].all()
    assert coarse.grid[1:-1, 1:-1].sum() == 1
    loose = coarse_grid_map(
        metric, 0.3, (0.0, 0.9, 0.0, 0.9), CoarseMapConfig(method="area", occupancy_threshold=0.4)
    )
    assert loose.grid[1, 2] == 1


@pytest.mark.parametrize("mpp", [0.3, 0.4, 0.5])
@pytest.mark.parametrize("offset_cells", range(10))
def test_area_threshold_keeps_every_wall_and_door(mpp, offset_cells):
    """A 0.3 m wall band (0.1 m wall + 0.1 m robot radius each side) across a 6 m room, with a
    0.7 m navigable door opening, at every placement relative to the coarse cells: the wall
    stays closed on the coarse map except at the door, which stays open."""
    from scipy import ndimage

    fine = np.zeros((120, 120), np.uint8)  # 6 m x 6 m at 0.05 m
    top = 50 + offset_cells  # the band's first row moves through a whole coarse cell
    fine[top : top + 6, :] = 1
    fine[top : top + 6, 60 + offset_cells : 74 + offset_cells] = 0  # the door: 14 cells = 0.7 m
    metric = OccupancyMap(fine, GridSpec(0.0, 6.0, 0.05, 120, 120))
    area = CoarseMapConfig(method="area")
    coarse = coarse_grid_map(metric, mpp, bounds=(0.0, 6.0, 0.0, 6.0), config=area).grid
    free = coarse == 0
    labels, count = ndimage.label(free)
    assert count == 1, "the door must join the two halves"
    # without the door the wall must split the room
    fine[top : top + 6, :] = 1
    closed = coarse_grid_map(metric, mpp, bounds=(0.0, 6.0, 0.0, 6.0), config=area).grid
    assert ndimage.label(closed == 0)[1] == 2, "a wall vanished from the coarse map"


def _read_at(fine: np.ndarray, spec: GridSpec, x: float, y: float) -> int:
    """Oracle: the fine grid at a world point, in whole fine cells (a point on an edge between
    cells reads the one to its south-east); outside the grid is occupied."""
    col = int(np.floor(round((x - spec.origin_x) / spec.cell_size, 6)))
    row = int(np.floor(round((spec.origin_y - y) / spec.cell_size, 6)))
    inside = 0 <= row < spec.rows and 0 <= col < spec.cols
    return int(fine[row, col]) if inside else 1


@pytest.mark.parametrize("mpp", [0.3, 0.4, 0.5])
@pytest.mark.parametrize("anchor", [None, (0.513, 5.821)])
def test_point_sampling_reads_the_fine_grid_at_each_sample_point(mpp, anchor):
    rng = np.random.default_rng(int(mpp * 10))
    fine = (rng.random((100, 140)) < 0.3).astype(np.uint8)
    spec = GridSpec(0.3, 5.3, 0.05, 100, 140)  # x from 0.3 to 7.3, y from 0.3 to 5.3
    metric = OccupancyMap(fine, spec)
    bounds = (0.55, 7.0, 0.5, 5.05)  # navigable bounds: fine-cell edges
    config = CoarseMapConfig(anchor=anchor)
    coarse = coarse_grid_map(metric, mpp, bounds, config)
    x0, y0 = anchor or (bounds[0], bounds[3])
    rows, cols = coarse.grid.shape
    for r in range(rows):
        for c in range(cols):
            x, y = x0 + (c - 1) * mpp, y0 - (r - 1) * mpp  # the first sample is cell (1, 1)
            border = r in (0, rows - 1) or c in (0, cols - 1)
            assert coarse.grid[r, c] == (1 if border else _read_at(fine, spec, x, y)), (r, c)
            assert coarse.spec.cell_to_world(r, c) == pytest.approx((x, y))
    # the interior covers the bounds: their far corner lies in the last interior cell
    assert coarse.spec.world_to_cell(bounds[1] - 1e-9, bounds[2] + 1e-9) == (rows - 2, cols - 2)


def test_point_sampling_loses_a_thin_wall_between_samples():
    # a wall's 0.3 m band in the metric map (0.1 m wall, robot radius both sides) between two
    # rows of sample points 0.5 m apart
    fine = np.zeros((60, 60), np.uint8)
    fine[13:19, :] = 1  # y from 2.05 to 2.35; samples at y = 2.5 and 2.0
    metric = OccupancyMap(fine, GridSpec(0.0, 3.0, 0.05, 60, 60))
    bounds = (0.0, 3.0, 0.0, 3.0)
    point = coarse_grid_map(metric, 0.5, bounds).grid
    area = coarse_grid_map(metric, 0.5, bounds, CoarseMapConfig(method="area")).grid
    # (the last samples lie on the bounds' south and east edges, and read what lies beyond)
    assert point[1:-2, 1:-2].sum() == 0, "no sample point lies on the wall"
    assert area[1:-1, 1:-1].any(axis=1).sum() == 1, "the area rule keeps it as one row"


def test_an_anchor_inside_navigable_space_is_refused():
    metric = OccupancyMap(np.zeros((20, 20), np.uint8), GridSpec(0.0, 1.0, 0.05, 20, 20))
    with pytest.raises(CmnError, match="north-west"):
        coarse_grid_map(metric, 0.3, (0.0, 1.0, 0.0, 1.0), CoarseMapConfig(anchor=(0.5, 1.0)))
    with pytest.raises(CmnError, match="unknown coarse-map method"):
        CoarseMapConfig(method="majority")


@pytest.mark.parametrize("method", ["point", "area"])
def test_a_map_with_no_free_cell_or_finer_than_its_metric_map_is_refused(method):
    fine = np.zeros((60, 60), np.uint8)  # 3 x 3 m, free but for its north-west corner
    fine[:20, :20] = 1
    metric = OccupancyMap(fine, GridSpec(0.0, 3.0, 0.05, 60, 60))
    bounds = (0.0, 3.0, 0.0, 3.0)
    config = CoarseMapConfig(method=method)
    assert coarse_grid_map(metric, 0.5, bounds, config).grid.min() == 0
    with pytest.raises(CmnError, match="no free cell"):  # one cell, inside its border
        coarse_grid_map(metric, 100.0, bounds, config)
    walled_in = OccupancyMap(np.ones_like(fine), metric.spec)  # 6 x 6 cells, none of them free
    with pytest.raises(CmnError, match="has no free cell"):
        coarse_grid_map(walled_in, 0.5, bounds, config)
    with pytest.raises(CmnError, match="finer than its metric map"):
        coarse_grid_map(metric, 0.02, bounds, config)
    for bad in (0.0, -0.3, float("nan"), float("inf")):
        with pytest.raises(CmnError, match="positive number"):
            coarse_grid_map(metric, bad, bounds, config)

import numpy as np

from cmn_taichi.grid import GridSpec


def test_row_zero_is_north_and_column_zero_is_west():
    spec = GridSpec(origin_x=10.0, origin_y=5.0, cell_size=0.5, rows=4, cols=6)
    assert spec.world_to_cell(10.1, 4.9) == (0, 0)
    assert spec.world_to_cell(12.9, 3.1) == (3, 5)
    assert spec.extent == (10.0, 13.0, 3.0, 5.0)
    x, y = spec.cell_to_world(3, 5)
    assert (x, y) == (12.75, 3.25)


def test_cell_centres_map_back_to_their_cells():
    spec = GridSpec(origin_x=-1.3, origin_y=2.2, cell_size=0.3, rows=7, cols=9)
    rows, cols = np.indices(spec.shape)
    back = spec.world_to_cell(*spec.cell_to_world(rows, cols))
    np.testing.assert_array_equal(back[0], rows)
    np.testing.assert_array_equal(back[1], cols)
    assert not spec.contains(-1, 0) and not spec.contains(0, 9) and spec.contains(6, 8)


def test_covering_grid_starts_at_the_north_west_corner_with_its_border():
    spec = GridSpec.covering(1.0, 2.95, -1.0, 0.5, cell_size=0.5, border=1)
    assert (spec.origin_x, spec.origin_y) == (0.5, 1.0)
    assert spec.shape == (3 + 2, 4 + 2)
    assert GridSpec.from_dict(spec.to_dict()) == spec


def _piecewise(x: float, xp, fp) -> float:
    """The warp at one point, by walking to its stretch (the end stretches go on)."""
    i = 0
    while i < len(xp) - 2 and x > xp[i + 1]:
        i += 1
    return fp[i] + (x - xp[i]) * (fp[i + 1] - fp[i]) / (xp[i + 1] - xp[i])


def test_a_warped_grid_maps_the_world_stretch_by_stretch():
    from cmn_taichi.grid import WarpedGridSpec

    x_knots = ((0.0, 2.0, 3.0, 7.0), (0.0, 5.0, 9.0, 20.0))  # three stretches, three scales
    y_knots = ((0.0, 4.0, 5.0), (12.0, 3.0, 0.0))  # rows grow southwards
    spec = WarpedGridSpec(0.0, 5.0, 0.35, 12, 20, x_knots=x_knots, y_knots=y_knots)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-1.0, 8.0, 500), rng.uniform(-1.0, 6.0, 500)
    row, col = spec.world_to_cell(x, y)
    expected_col = [np.floor(_piecewise(v, *x_knots)) for v in x]
    expected_row = [np.floor(_piecewise(v, *y_knots)) for v in y]
    np.testing.assert_array_equal(col, expected_col)
    np.testing.assert_array_equal(row, expected_row)
    rows, cols = np.meshgrid(np.arange(12), np.arange(20), indexing="ij")
    back = spec.world_to_cell(*spec.cell_to_world(rows, cols))
    np.testing.assert_array_equal(back[0], rows)
    np.testing.assert_array_equal(back[1], cols)


def test_a_moved_grid_maps_moved_points_to_the_same_cells():
    from cmn_taichi.grid import GridSpec, WarpedGridSpec

    plain = GridSpec(1.0, 6.0, 0.5, 10, 12)
    warped = WarpedGridSpec(
        0.0, 5.0, 0.35, 12, 20, x_knots=((0.0, 2.0, 7.0), (0.0, 5.0, 20.0)),
        y_knots=((0.0, 5.0), (12.0, 0.0)),
    )  # fmt: skip
    rng = np.random.default_rng(1)
    x, y = rng.uniform(-1.0, 8.0, 200), rng.uniform(-1.0, 6.0, 200)
    for spec in (plain, warped):
        moved = spec.moved(3.5, -2.25)
        assert type(moved) is type(spec)
        for a, b in zip(
            spec.world_to_cell(x, y), moved.world_to_cell(x + 3.5, y - 2.25), strict=True
        ):
            np.testing.assert_array_equal(a, b)
        row, col = spec.world_to_grid(x, y)  # the continuous coordinates floor to the cells
        np.testing.assert_array_equal(np.floor(row), spec.world_to_cell(x, y)[0])
        np.testing.assert_array_equal(np.floor(col), spec.world_to_cell(x, y)[1])


def test_points_beyond_any_grid_fall_outside_it_without_a_warning():
    """1e308 m away, or not a number: outside the grid (a plain cast to int64 wrapped such a
    point to a cell, and NumPy warned on stderr)."""
    import warnings

    spec = GridSpec(0.0, 10.0, 0.05, 200, 200)
    x = np.array([1.0, 1e308, -1e308, np.nan, np.inf])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        row, col = spec.world_to_cell(x, np.full(5, 5.0))
        assert spec.contains(row, col).tolist() == [True, False, False, False, False]
        assert spec.value_at(np.ones((200, 200), bool), x, np.full(5, 5.0), False).tolist() == [
            True, False, False, False, False
        ]  # fmt: skip

"""Maps written and read back as .npy/.png, maps made elsewhere, and bad map files."""

import numpy as np
import pytest
from PIL import Image

from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.maps.io import load_map, save_map


def _example() -> OccupancyMap:
    grid = np.ones((5, 7), np.uint8)
    grid[1:4, 1:6] = 0
    grid[2, 3] = 1
    return OccupancyMap(grid, GridSpec(-1.5, 2.0, 0.4, 5, 7))


@pytest.mark.parametrize("suffix", [".npy", ".png"])
def test_round_trip_keeps_grid_and_placement(tmp_path, suffix):
    original = _example()
    save_map(original, tmp_path / "coarse_0.4")
    loaded = load_map(tmp_path / f"coarse_0.4{suffix}")
    np.testing.assert_array_equal(loaded.grid, original.grid)
    assert loaded.spec == original.spec


def test_png_is_black_for_occupied(tmp_path):
    save_map(_example(), tmp_path / "m")
    pixels = np.asarray(Image.open(tmp_path / "m.png"))
    np.testing.assert_array_equal(pixels == 0, _example().grid == 1)


def test_a_float_npy_made_elsewhere_needs_its_cell_size(tmp_path):
    grid = np.zeros((20, 25))
    grid[0, :] = 1.0
    np.save(tmp_path / "theirs.npy", grid)
    with pytest.raises(CmnError, match="--mpp"):
        load_map(tmp_path / "theirs.npy")
    loaded = load_map(tmp_path / "theirs.npy", meters_per_cell=0.3, origin=(1.0, 9.0))
    assert loaded.grid.dtype == np.uint8 and loaded.grid[0].all() and not loaded.grid[1:].any()
    assert loaded.spec == GridSpec(1.0, 9.0, 0.3, 20, 25)


def test_a_grey_drawing_is_thresholded(tmp_path):
    drawing = np.full((10, 10), 230, np.uint8)  # off-white paper
    drawing[4, :] = 40  # a pencil line
    Image.fromarray(drawing).save(tmp_path / "drawn.png")
    loaded = load_map(tmp_path / "drawn.png", meters_per_cell=0.5)
    assert loaded.grid[4].all() and loaded.grid.sum() == 10


def test_bad_maps_are_clear_errors(tmp_path):
    with pytest.raises(CmnError, match="not found"):
        load_map(tmp_path / "none.npy", meters_per_cell=0.3)
    np.save(tmp_path / "full.npy", np.ones((4, 4)))
    with pytest.raises(CmnError, match="no free cell"):
        load_map(tmp_path / "full.npy", meters_per_cell=0.3)
    np.save(tmp_path / "empty.npy", np.zeros((0, 4)))
    with pytest.raises(CmnError, match="empty"):
        load_map(tmp_path / "empty.npy", meters_per_cell=0.3)
    np.save(tmp_path / "range.npy", np.full((3, 3), 7.0))
    with pytest.raises(CmnError, match=r"\[0, 1\]"):
        load_map(tmp_path / "range.npy", meters_per_cell=0.3)
    np.save(tmp_path / "cube.npy", np.zeros((2, 2, 2)))
    with pytest.raises(CmnError, match="2-D"):
        load_map(tmp_path / "cube.npy", meters_per_cell=0.3)
    (tmp_path / "junk.npy").write_bytes(b"junk")
    with pytest.raises(CmnError, match="cannot read"):
        load_map(tmp_path / "junk.npy", meters_per_cell=0.3)
    (tmp_path / "junk.png").write_bytes(b"junk")
    with pytest.raises(CmnError, match="cannot read"):
        load_map(tmp_path / "junk.png", meters_per_cell=0.3)
    (tmp_path / "map.bmp").write_bytes(b"x")
    with pytest.raises(CmnError, match="unsupported"):
        load_map(tmp_path / "map.bmp", meters_per_cell=0.3)
    np.save(tmp_path / "ok.npy", np.zeros((3, 3)))
    with pytest.raises(CmnError, match="positive"):
        load_map(tmp_path / "ok.npy", meters_per_cell=-1.0)

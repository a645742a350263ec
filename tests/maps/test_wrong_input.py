"""Map files that must be refused, or read as map_server reads them: ROS maps in each of
map_server's modes against hand-worked grids, and values map_server would not take; .npy and
image files whose headers claim more cells than a map may hold, or than the file holds, refused
before anything is allocated; noise and blank paper imported as drawings; and coarse maps of
cells larger than the house."""

import io
import struct
import warnings
import zlib

import cv2
import numpy as np
import pytest
from PIL import Image

from cmn_taichi.cli import main
from cmn_taichi.config import MAX_GRID_CELLS, CoarseMapConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap, coarse_grid_map
from cmn_taichi.maps.hand_drawn import import_drawing
from cmn_taichi.maps.io import load_map
from cmn_taichi.maps.ros import read_ros_map


def _ros(folder, image: str = "map.png", **meta) -> str:
    fields = {"image": image, "resolution": 0.05, "origin": "[0.0, 0.0, 0.0]", **meta}
    (folder / "map.yaml").write_text("".join(f"{k}: {v}\n" for k, v in fields.items()))
    return folder / "map.yaml"


# one row of pixel values and, worked by hand from map_server's rules with the default
# thresholds (occupied above 0.65, free below 0.196), the free ones: in trinary and scale
# p = (255 - value) / 255 (254 -> 0.004 free, 210 -> 0.18 free, 200 -> 0.22 between, 0 -> 1
# occupied); raw serves the value itself (0 free, 100 occupied, 255 unknown, 50 a 50 % cell)
VALUES = [254, 210, 200, 0, 100, 50, 255]
FREE = {
    "trinary": [0, 0, 1, 1, 1, 1, 0],
    "scale": [0, 0, 1, 1, 1, 1, 0],
    "raw": [1, 1, 1, 0, 1, 1, 1],
}


@pytest.mark.parametrize("mode", ["trinary", "scale", "raw"])
def test_each_map_server_mode_reads_as_worked_by_hand(tmp_path, mode):
    Image.fromarray(np.array([VALUES], np.uint8), mode="L").save(tmp_path / "map.png")
    grid = read_ros_map(_ros(tmp_path, mode=mode)).grid
    np.testing.assert_array_equal(grid[0], FREE[mode])
    # negate: 1 reads 255 - value, in raw mode too (as map_server negates before it)
    negated = np.array([[255 - v for v in VALUES]], np.uint8)
    Image.fromarray(negated, mode="L").save(tmp_path / "map.png")
    np.testing.assert_array_equal(read_ros_map(_ros(tmp_path, mode=mode, negate=1)).grid[0],
                                  FREE[mode])  # fmt: skip


def test_scale_mode_takes_a_transparent_pixel_as_unknown(tmp_path):
    rgba = np.zeros((1, 3, 4), np.uint8)
    rgba[0, 0] = [254, 254, 254, 255]  # white, opaque: free
    rgba[0, 1] = [254, 254, 254, 128]  # white, half transparent: unknown in scale mode
    rgba[0, 2] = [254, 0, 254, 255]  # magenta: the channels' mean 169.3, p = 0.34, unknown
    Image.fromarray(rgba, mode="RGBA").save(tmp_path / "map.png")
    assert read_ros_map(_ros(tmp_path, mode="scale")).grid[0].tolist() == [0, 1, 1]
    assert read_ros_map(_ros(tmp_path, mode="trinary")).grid[0].tolist() == [0, 0, 1]


@pytest.mark.parametrize(
    ("meta", "words"),
    [
        ({"mode": "banana"}, "unknown mode 'banana'; use trinary, scale, raw"),
        ({"negate": 0.7}, "negate must be 0 or 1, got 0.7"),
        ({"negate": "maybe"}, "negate must be 0 or 1"),
        ({"free_thresh": ".nan"}, "free_thresh must lie in [0, 1], got nan"),
        ({"occupied_thresh": 1.5}, "occupied_thresh must lie in [0, 1], got 1.5"),
        ({"occupied_thresh": -0.1}, "occupied_thresh must lie in [0, 1]"),
        ({"free_thresh": 0.7}, "free_thresh (0.7) must be below occupied_thresh (0.65)"),
        ({"free_thresh": 0.65}, "must be below occupied_thresh"),
        ({"resolution": 1e-9}, "resolution must be at least 0.001 m, got 1e-09"),
        ({"origin": "[0.0, 0.0, .nan]"}, "its origin must be finite, got [0.0, 0.0, nan]"),
    ],
)
def test_values_map_server_would_not_take_are_refused_in_one_line(tmp_path, meta, words, capsys):
    Image.fromarray(np.array([[254, 0]], np.uint8), mode="L").save(tmp_path / "map.png")
    path = _ros(tmp_path, **meta)
    with pytest.raises(CmnError) as refused:
        read_ros_map(path)
    assert words in str(refused.value)
    assert main(["maps", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err


def _pgm_header_only(path, width: int, height: int) -> None:
    """A PGM that claims ``width`` x ``height`` pixels and holds a hundred bytes of them."""
    path.write_bytes(f"P5\n{width} {height}\n255\n".encode() + bytes(100))


def _png_header_only(path, width: int, height: int) -> None:
    """A PNG whose header (with a valid checksum) claims ``width`` x ``height`` grey pixels."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IEND", b""))


@pytest.mark.parametrize(
    ("width", "height", "words"),
    [
        # twice Pillow's own bound: Pillow refuses to open it (DecompressionBombError)
        (20_000, 12_000, "has more than the 100,000,000 cells a map may hold (240,000,000"),
        # under that, Pillow opens it with a warning only: ours refuses it, from its header
        (11_000, 10_000, "is 11,000 x 10,000 pixels, more than the 100,000,000 cells"),
    ],
)
def test_a_ros_image_of_more_pixels_than_a_map_may_hold_is_refused_from_its_header(
    tmp_path, width, height, words
):
    assert width * height > MAX_GRID_CELLS
    _pgm_header_only(tmp_path / "huge.pgm", width, height)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nor does Pillow's DecompressionBombWarning get out
        with pytest.raises(CmnError, match="ROS map image") as refused:
            read_ros_map(_ros(tmp_path, "huge.pgm"))
    assert words in str(refused.value)


def test_a_png_map_of_more_pixels_than_a_map_may_hold_is_refused_from_its_header(tmp_path):
    _png_header_only(tmp_path / "huge.png", 20_000, 6_000)
    with pytest.raises(CmnError, match="is 20,000 x 6,000 pixels, more than the 100,000,000"):
        load_map(tmp_path / "huge.png", meters_per_cell=0.05)


def _npy_header(shape, descr: str = "|u1") -> bytes:
    buffer = io.BytesIO()
    header = {"descr": descr, "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(buffer, header)
    return buffer.getvalue()


def test_a_npy_whose_header_claims_more_than_it_holds_is_refused_before_it_is_read(tmp_path):
    claim = _npy_header((200_000, 200_000))
    (tmp_path / "bomb.npy").write_bytes(claim.ljust(128, b"\0"))
    assert (tmp_path / "bomb.npy").stat().st_size == 128
    with pytest.raises(CmnError, match="is 200,000 x 200,000 cells, more than the 100,000,000"):
        load_map(tmp_path / "bomb.npy", meters_per_cell=0.05)
    (tmp_path / "short.npy").write_bytes(_npy_header((1_000, 1_000), "<f8") + bytes(50))
    with pytest.raises(CmnError) as refused:
        load_map(tmp_path / "short.npy", meters_per_cell=0.05)
    assert "claims 1,000 x 1,000 cells of float64 (8,000,000 bytes) but holds 50 bytes" in str(
        refused.value
    )
    (tmp_path / "cube.npy").write_bytes(_npy_header((2, 2, 2)) + bytes(8))
    with pytest.raises(CmnError, match="must be a 2-D numeric array"):
        load_map(tmp_path / "cube.npy", meters_per_cell=0.05)
    np.save(tmp_path / "fine.npy", np.zeros((3, 4)))  # a whole file is read as before
    assert load_map(tmp_path / "fine.npy", meters_per_cell=0.05).grid.shape == (3, 4)


def test_cells_finer_than_a_millimetre_are_refused_from_the_option_and_the_sidecar(tmp_path):
    np.save(tmp_path / "map.npy", np.zeros((3, 4)))
    with pytest.raises(CmnError, match="meters per cell must be at least 0.001, got 1e-09"):
        load_map(tmp_path / "map.npy", meters_per_cell=1e-9)
    (tmp_path / "map.json").write_text(
        '{"grid": {"origin_x": 0, "origin_y": 0, "cell_size": 1e-9, "rows": 3, "cols": 4}}'
    )
    with pytest.raises(CmnError, match="cells of 1e-09 m are finer than the 0.001 m"):
        load_map(tmp_path / "map.npy")


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("size", [(480, 640), (1000, 800)])
def test_random_noise_is_no_drawing(seed, size):
    """Uniform noise, in colour and grey, and grey noise about a paper's brightness (which was
    imported as a map), are no drawing: their ink is specks."""
    rng = np.random.default_rng(seed)
    colour = rng.integers(0, 256, (*size, 3), np.uint8)
    grey = np.repeat(rng.integers(0, 256, (*size, 1), np.uint8), 3, axis=2)
    paper = np.clip(rng.normal(200, 40, (*size, 3)), 0, 255).astype(np.uint8)
    for noise in (colour, grey, paper):
        with pytest.raises(CmnError, match="no drawing found"):
            import_drawing(noise)


def test_a_blank_page_and_a_speck_are_no_drawing():
    page = np.full((400, 600, 3), 235, np.uint8)
    with pytest.raises(CmnError, match="no drawing found on the sheet: no dark strokes"):
        import_drawing(page)
    cv2.circle(page, (300, 200), 5, (20, 20, 20), 2)  # a ring 12 px across, 2 px strokes
    with pytest.raises(CmnError, match="its longest stroke spans 1[0-3] px, under 12 stroke"):
        import_drawing(page)


def test_a_sheet_whose_corners_lie_off_the_photo_is_read_not_an_opencv_error():
    """Dark corners (a vignetted photo) cut the sheet into an octagon, whose bounding box
    reaches past the photo's edge, where OpenCV cannot refine a corner: it raised its own
    error, a traceback, where the room drawn on the sheet imports as drawn."""
    photo = np.full((400, 600, 3), 235, np.uint8)
    for x, y, dx, dy in [(0, 0, 1, 1), (599, 0, -1, 1), (0, 399, 1, -1), (599, 399, -1, -1)]:
        corner = np.array([(x, y), (x + 100 * dx, y), (x, y + 100 * dy)])
        cv2.fillPoly(photo, [corner], (60, 60, 60))
    cv2.rectangle(photo, (200, 120), (400, 280), (20, 20, 20), 6)  # a room, 206 x 166 px
    imported = import_drawing(photo, cells=10)
    expected = np.ones((8, 10), np.uint8)  # 20.6 px cells: walls all round, the room free
    expected[1:-1, 1:-1] = 0
    assert imported.sheet_found
    np.testing.assert_array_equal(imported.grid, expected)


def _metric(width: float, depth: float, cell: float = 0.05) -> tuple[OccupancyMap, tuple]:
    """A free ``width`` x ``depth`` m floor in a one-cell occupied frame, and its bounds."""
    rows, cols = int(round(depth / cell)) + 2, int(round(width / cell)) + 2
    grid = np.zeros((rows, cols), np.uint8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 1
    spec = GridSpec(-cell, depth + cell, cell, rows, cols)
    return OccupancyMap(grid, spec), (0.0, width, 0.0, depth)


@pytest.mark.parametrize("method", ["point", "area"])
def test_a_coarse_map_of_cells_larger_than_the_house_is_refused(method):
    metric, bounds = _metric(10.0, 6.0)
    config = CoarseMapConfig(method=method)
    with pytest.raises(CmnError) as refused:
        coarse_grid_map(metric, 100.0, bounds, config)
    message = str(refused.value)
    assert "has 1 x 1 cells" in message and "navigable space of 10.00 x 6.00 m" in message
    assert "at least 3 x 3 across it (an MPP of 2.00 or less)" in message
    # the MPP it suggests gives three cells or more across the house's 6 m
    coarse = coarse_grid_map(metric, 2.0, bounds, config)
    assert min(coarse.grid.shape) - 2 * config.border_cells >= 3

"""The hand-drawn map importer against drawings whose grid is known by construction, photographed
in software (a pinhole camera at a slant, paper colour, uneven light, a shadow, noise, a table
around the sheet); and the drawings of generated houses, photographed and imported, against the
same drawings scanned clean."""

import json

import numpy as np
import pytest

from cmn_taichi.errors import CmnError
from cmn_taichi.maps.hand_drawn import import_drawing, read_image, sheet_aspect
from cmn_taichi.maps.paper import sheet_image
from cmn_taichi.maps.photo import photograph
from cmn_taichi.maps.sketch import sketch_house
from cmn_taichi.scene.catalog import BUNDLED_DIR

CELL_PX = 40  # each cell of the known grid drawn as a 40 px square


def _flat() -> np.ndarray:
    """An L-shaped flat of two rooms, 14 x 20 cells: its walls, a filled wardrobe, a door
    between the rooms and an entrance in the outer wall; the expected grid, outside occupied."""
    g = np.zeros((14, 20), np.uint8)
    g[0, :] = g[-1, :12] = g[:, 0] = g[:7, -1] = 1  # outer walls, the L's notch at the bottom right
    g[6, 11:] = g[6:, 11] = 1
    g[:, 7] = 1  # the wall between the rooms ...
    g[4:6, 7] = 0  # ... and its door
    g[9:11, 2:4] = 1  # a wardrobe, filled
    g[3, 0] = 0  # an entrance in the outer wall: the paper outside must not leak in
    expected = g.copy()
    expected[7:, 12:] = 1  # the notch is outside the house
    expected[3, 0] = 0
    return g, expected


def _drawn(ink_cells: np.ndarray, margin: int = 3) -> np.ndarray:
    """The cells' ink on a sheet with ``margin`` blank cells around."""
    ink = np.kron(ink_cells, np.ones((CELL_PX, CELL_PX), np.uint8)).astype(bool)
    return np.pad(ink, margin * CELL_PX)


def test_a_drawing_scanned_clean_comes_back_cell_for_cell():
    ink, expected = _flat()
    sheet = sheet_image(_drawn(ink), np.random.default_rng(0))
    imported = import_drawing(sheet, cells=ink.shape[1])
    assert not imported.sheet_found  # a scan: the paper is the whole image
    np.testing.assert_array_equal(imported.grid, expected)


@pytest.mark.parametrize("seed", range(4))
def test_a_photographed_drawing_comes_back_to_within_two_percent_of_cells(seed):
    ink, expected = _flat()
    rng = np.random.default_rng(seed)
    photo = photograph(sheet_image(_drawn(ink), rng), rng)
    imported = import_drawing(photo, cells=ink.shape[1])
    assert imported.sheet_found
    assert imported.grid.shape == expected.shape
    assert (imported.grid == expected).mean() >= 0.98


def test_marks_give_the_goal_and_the_start_cells():
    ink, _ = _flat()
    margin = 3
    marks = {  # (x, y) px of the centres of cells (2, 4) and (10, 15)
        "goal": ((margin + 4.5) * CELL_PX, (margin + 2.5) * CELL_PX),
        "start": ((margin + 15.5) * CELL_PX, (margin + 4.5) * CELL_PX),
    }
    rng = np.random.default_rng(5)
    photo = photograph(sheet_image(_drawn(ink, margin), rng, marks), rng)
    imported = import_drawing(photo, cells=ink.shape[1])
    assert imported.marks == {"goal": (2, 4), "start": (4, 15)}
    assert imported.grid[2, 4] == 0 and imported.grid[4, 15] == 0  # marks are not walls


def test_the_sheets_proportions_are_recovered_from_a_slanted_view():
    """Zhang and He's rectification against the camera that took the photo: a sheet twice as
    wide as high, seen at a slant, is rectified twice as wide as high."""
    from cmn_taichi.maps.hand_drawn import find_sheet

    sheet = np.full((300, 600, 3), 240, np.uint8)
    sheet[100:200, 100:500] = 30
    for seed in range(5):
        photo = photograph(sheet, np.random.default_rng(seed))
        corners, found = find_sheet(photo)
        assert found
        assert sheet_aspect(corners, (photo.shape[1], photo.shape[0])) == pytest.approx(
            2.0, rel=0.04
        )


def _record(name: str) -> dict:
    return json.loads((BUNDLED_DIR / f"{name}.json").read_text())


@pytest.mark.parametrize(("house", "seed"), [("test_00", 0), ("test_00", 1), ("test_01", 2)])
def test_a_house_drawing_photographed_imports_as_it_does_scanned(house, seed):
    """A generated house drawn with a person's errors and photographed comes back as the same
    grid as the drawing scanned clean (to 3 % of cells; 97.2-100 % over the 27 drawings of the
    test houses, seeds 0-2), with its goal mark in the same cell; and the drawing's doors join
    its rooms."""
    record = _record(house)
    rng = np.random.default_rng(seed)
    sketch = sketch_house(record, rng)
    room = record["rooms"][0]["bounds"]
    goal = sketch.to_sheet((room[0] + room[2]) / 2, (room[1] + room[3]) / 2)
    sheet = sheet_image(sketch.ink, rng, {"goal": goal})
    clean = import_drawing(sheet, cells=40)
    photographed = import_drawing(photograph(sheet, rng), cells=40)
    assert photographed.grid.shape == clean.grid.shape
    assert (photographed.grid == clean.grid).mean() >= 0.97
    assert photographed.marks == clean.marks
    from scipy import ndimage

    pieces, count = ndimage.label(clean.grid == 0)
    sizes = np.bincount(pieces.ravel())[1:]
    assert sizes.max() >= 0.9 * sizes.sum()  # the doors join the rooms into one free space
    row, col = clean.marks["goal"]
    assert clean.grid[row, col] == 0


def test_the_sketch_warps_each_stretch_by_its_own_scale():
    record = _record("test_00")
    sketch = sketch_house(record, np.random.default_rng(0))
    xs, px = sketch.x_knots
    assert np.all(np.diff(px) > 0)  # the drawing keeps the order of the walls
    ratios = np.diff(px) / np.diff(xs)
    assert ratios.std() / ratios.mean() > 0.03  # not one scale for the whole house


def test_bad_drawings_are_clear_errors(tmp_path):
    blank = np.full((400, 600, 3), 235, np.uint8)
    with pytest.raises(CmnError, match="no drawing found"):
        import_drawing(blank)
    black = np.full((400, 600, 3), 20, np.uint8)
    with pytest.raises(CmnError):
        import_drawing(black)
    with pytest.raises(CmnError, match="cells must be"):
        import_drawing(blank, cells=2)
    walls = np.zeros((12, 16), np.uint8)
    walls[0, :] = walls[:, 0] = walls[:, -1] = 1  # a room with no bottom wall
    with pytest.raises(CmnError, match="outer boundary is open"):
        import_drawing(sheet_image(_drawn(walls), np.random.default_rng(0)), cells=16)
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\n broken")
    with pytest.raises(CmnError, match="cannot read image"):
        read_image(tmp_path / "broken.png")
    (tmp_path / "drawing.gifx").write_bytes(b"GIF89a")
    with pytest.raises(CmnError, match="unsupported image format"):
        read_image(tmp_path / "drawing.gifx")
    with pytest.raises(CmnError, match="not found"):
        read_image(tmp_path / "missing.png")


def test_maps_import_writes_the_grid_and_its_preview(tmp_path, capsys):
    import cv2

    from cmn_taichi.cli import main

    ink, expected = _flat()
    rng = np.random.default_rng(7)
    goal = {"goal": ((3 + 4.5) * CELL_PX, (3 + 2.5) * CELL_PX)}
    photo = photograph(sheet_image(_drawn(ink), rng, goal), rng)
    cv2.imwrite(str(tmp_path / "photo.jpg"), cv2.cvtColor(photo, cv2.COLOR_RGB2BGR))
    args = ["maps", "import", str(tmp_path / "photo.jpg"), "--out", str(tmp_path / "grid.npy")]
    args += ["--preview", str(tmp_path / "preview.png"), "--cells", "20", "--json"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    grid = np.load(tmp_path / "grid.npy")
    assert report["shape"] == list(grid.shape) == list(expected.shape)
    assert (grid == expected).mean() >= 0.98
    assert report["marks"] == {"goal": [2, 4]} and report["sheet_found"]
    assert read_image(tmp_path / "preview.png").shape[1] > 1000
    # the grid is a map the other commands read, given its cell size
    assert main(["maps", str(tmp_path / "grid.npy"), "--mpp", "0.3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["shape"] == list(expected.shape)


def test_houses_sketch_writes_the_drawing_its_photo_and_the_grid(tmp_path, capsys):
    from cmn_taichi.cli import main

    args = ["houses", "sketch", "test_01", "--seed", "3", "--out", str(tmp_path), "--json"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    grid = np.load(tmp_path / "test_01_drawn.npy")
    assert report["shape"] == list(grid.shape) and max(grid.shape) == 40
    again = import_drawing(read_image(tmp_path / "test_01_photo.jpg"), cells=40)
    assert (again.grid == grid).mean() >= 0.97  # the JPEG, read back, imports alike
    assert main(args) == 2  # its files are not overwritten without --force
    assert "--force" in capsys.readouterr().err


def test_a_house_drawing_is_laid_over_the_house_it_shows():
    """The evaluator's placement of a drawing (the sketch's warp, then the sheet to the grid):
    the house's navigable floor falls on the drawing's free cells, and the middles of the
    rooms' walls on its occupied ones, but for where a door was drawn or a box overlaps."""
    from cmn_taichi.maps.sketch import hand_drawn_map
    from cmn_taichi.sim.world import load_world

    record = _record("test_00")
    drawn = hand_drawn_map(record, seed=0, cells=37).occupancy
    world = load_world("test_00")
    cells = world.navigable_cells
    x, y = world.space.spec.cell_to_world(cells[:, 0], cells[:, 1])
    rows, cols = drawn.spec.world_to_cell(x, y)
    assert drawn.spec.contains(rows, cols).all()
    assert (drawn.grid[rows, cols] == 0).mean() >= 0.85  # measured 0.89
    walls = []
    for room in record["rooms"]:
        x0, y0, x1, y1 = room["bounds"]
        half = record["wall_thickness"]["inner"] / 2
        walls += [((x0 + x1) / 2, y0 - half), ((x0 + x1) / 2, y1 + half)]
        walls += [(x0 - half, (y0 + y1) / 2), (x1 + half, (y0 + y1) / 2)]
    rows, cols = drawn.spec.world_to_cell(*np.array(walls).T)
    assert drawn.grid[rows, cols].mean() >= 0.8

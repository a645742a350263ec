"""The pad style (a broad marker on a squared pad sheet, as a real drawing made for a robot was)
and the importer's reading of what such drawings bring: the known grid against a worked
example; the generator's thick streaked bands, chairs and paper; the importer against the known
grids of pad photos; and each thing on its own, on a sheet whose answer is known by
construction (a broad marker's pinholes, a squared paper's grid dark enough to pass for ink, a
filled shape of the drawing's own colour reddened by a warm light, walls that are many separate
strokes), with the corrections a user can give and the warnings the importer says."""

import json

import cv2
import numpy as np
import pytest
from helpers import DRAWING_PX, drawing_sheet, two_room_drawing

from cmn_taichi.errors import CmnError
from cmn_taichi.maps.hand_drawn import Corrections, import_drawing
from cmn_taichi.maps.paper import pad_paper, punched_holes
from cmn_taichi.maps.sketch import HouseSketch, known_grid, photographed_drawing
from cmn_taichi.maps.sketch_pad import _coloured_in, sketch_house_pad
from cmn_taichi.maps.sketch_styles import PadStyle
from cmn_taichi.scene.catalog import BUNDLED_DIR

PX = DRAWING_PX  # pixels per cell of the known grids


def _record(name: str) -> dict:
    return json.loads((BUNDLED_DIR / f"{name}.json").read_text())


# --- the known grid, against a worked example ----------------------------------------------


def test_the_known_grid_of_a_drawing_worked_by_hand():
    """An L-shaped house of 20 x 30 cells of 20 px: walls a cell thick (solid), a doorway of
    two cells in the top wall (cut from the ink, marked as a doorway), a box of 3 x 5 cells
    drawn as diagonal strokes (ink) but solid; at 30 cells: the walls and the box occupied,
    the doorway free, the notch (rows 12-19, columns 20-29) outside and occupied, the rest
    free."""
    cell = 20
    expected = np.zeros((20, 30), np.uint8)
    expected[0, :] = expected[:, 0] = expected[-1, :21] = expected[:13, -1] = 1
    expected[12, 20:] = expected[12:, 20] = 1  # the notch's walls
    expected[0, 10:12] = 0  # the doorway
    solid_cells = expected.copy()
    expected[5:8, 5:10] = 1  # the box
    expected[13:, 21:] = 1  # the notch, outside
    solid = np.kron(solid_cells, np.ones((cell, cell), np.uint8)).astype(bool)
    box = np.zeros_like(solid)
    box[5 * cell : 8 * cell, 5 * cell : 10 * cell] = True
    strokes = np.zeros(solid.shape, np.uint8)
    for k in range(-400, 600, 12):
        cv2.line(strokes, (k, 0), (k + 400, 400), 1, 5)
    ink = solid | (box & (strokes > 0))
    doorways = np.zeros_like(solid)
    doorways[:cell, 10 * cell : 12 * cell] = True
    sketch = HouseSketch(
        ink, (np.zeros(2), np.zeros(2)), (np.zeros(2), np.zeros(2)), solid | box, doorways, cell
    )
    np.testing.assert_array_equal(known_grid(sketch, 30), expected)


# --- the generator ----------------------------------------------------------------------------


@pytest.mark.parametrize(("house", "seed"), [("test_00", 0), ("test_01", 1)])
def test_the_outer_walls_are_thick_streaked_bands(house, seed):
    """Down the middle of the drawing, the top and bottom outer bands are 8-12 % of the
    sheet's short side thick (and the walls' half thickness), solid; the marker's strokes
    leave streaks of paper in them: 75-99 % of the band is ink, and its paper is in pieces."""
    sketch = sketch_house_pad(_record(house), np.random.default_rng(seed))
    short = min(sketch.ink.shape)
    ys, xs = np.nonzero(sketch.solid)
    bands = []
    for column in np.linspace(xs.min(), xs.max(), 9)[2:-2].astype(int):
        runs = np.flatnonzero(np.diff(np.concatenate([[0], sketch.solid[:, column], [0]])))
        starts, ends = runs[0::2], runs[1::2]
        bands += [(ends[0] - starts[0]) / short, (ends[-1] - starts[-1]) / short]
    assert 0.07 <= np.median(bands) <= 0.14
    top = sketch.solid.copy()
    top[int(ys.min() + 0.07 * short) :] = False
    covered = (sketch.ink & top).sum() / top.sum()
    assert 0.75 <= covered <= 0.99
    pieces, _ = cv2.connectedComponents((top & ~sketch.ink).astype(np.uint8))
    assert pieces - 1 >= 3


def test_desks_and_tables_have_chairs_as_bumps():
    """test_00's desks and dining table are drawn with round bumps along their long sides:
    their shapes (solid) cover more than their boxes; and the drawing's known grid is that of
    its solid shapes."""
    from cmn_taichi.maps.sketch_pad import CHAIRED, _with_chairs

    record = _record("test_00")
    sketch = sketch_house_pad(record, np.random.default_rng(0))
    rng = np.random.default_rng(1)
    for piece in record["furniture"]:
        if piece["kind"] not in CHAIRED:
            continue
        x0, y0, x1, y1 = piece["bounds"]
        box = np.array([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], float)
        shape = _with_chairs(sketch, piece["kind"], box, rng, PadStyle())
        plain = np.zeros_like(shape)
        px = np.column_stack(sketch.to_sheet(box[:, 0], box[:, 1]))
        cv2.fillPoly(plain, [np.round(px).astype(np.int32)], 1)
        assert shape.sum() > 1.15 * plain.sum() and (shape >= plain).all()


def test_a_pad_sheet_has_its_grid_its_header_and_holes_along_the_top():
    """The pad paper: a squared grid (a period of 5.08 or 5 mm along both axes), and the three
    holes along the top edge, 108 mm apart."""
    style = PadStyle(bleed_alpha=(0.0, 0.0))
    shape = (1082, 1400)
    mm = 1400 / style.page_mm[0]
    paper = pad_paper(shape, np.random.default_rng(3), style)
    grey = paper.mean(axis=2)
    for axis in (0, 1):
        profile = grey[200:, 200:].mean(axis=axis)
        lines = np.flatnonzero(np.diff((profile < np.median(profile) - 1.5).astype(int)) == 1)
        assert len(lines) >= 30
        assert 4.9 <= np.median(np.diff(lines)) / mm <= 5.2
    holes = punched_holes(shape, style)
    count, _, stats, centroids = cv2.connectedComponentsWithStats((holes > 0.5).astype(np.uint8))
    assert count - 1 == 3
    assert np.allclose(centroids[1:, 1], 9.5 * mm, atol=1.5)
    assert np.allclose(np.diff(np.sort(centroids[1:, 0])), 108 * mm, atol=2)


# --- the importer against the known grids of pad photos -------------------------------------

# drawings whose photo comes back at the known grid's shape (the agreement's table has all)
PAD_DRAWINGS = [("test_00", 0, 38), ("test_01", 1, 34)]


@pytest.mark.parametrize(("house", "seed", "cells"), PAD_DRAWINGS)
def test_a_pad_drawing_photographed_comes_back_as_its_known_grid(house, seed, cells):
    drawing = photographed_drawing(_record(house), seed, PadStyle())
    known = known_grid(drawing.sketch, cells)
    imported = import_drawing(drawing.photo, cells)
    assert imported.grid.shape == known.shape
    assert (imported.grid == known).mean() >= 0.96
    assert imported.marks == {} and imported.warnings == []


# --- what such a drawing brings, each on its own ----------------------------------------------


PURPLE = (70, 45, 80)  # a dark purple marker


def _sheet(cells: np.ndarray, ink=PURPLE) -> np.ndarray:
    return drawing_sheet(cells, ink=ink)


def test_a_broad_markers_pinholes_do_not_make_its_strokes_thin():
    """Walls a cell (30 px) wide whose fill is speckled with light 2 px spots (a broad
    marker's texture, 4 % of its pixels): the strokes read 25-35 px wide, and the grid is the
    house's."""
    sheet = _sheet(two_room_drawing())
    rng = np.random.default_rng(0)
    ink = np.all(sheet == PURPLE, axis=2)
    spots = (rng.random(ink.shape) < 0.04) & ink
    spots = cv2.dilate(spots.astype(np.uint8), np.ones((2, 2), np.uint8)).astype(bool) & ink
    sheet[spots] = (225, 220, 220)
    imported = import_drawing(sheet, cells=16)
    assert 25 <= imported.stroke_width <= 35
    np.testing.assert_array_equal(imported.grid, two_room_drawing())


@pytest.mark.parametrize("dashed", [False, True], ids=["whole", "broken"])
def test_a_squared_papers_grid_dark_enough_for_ink_is_left_out(dashed):
    """A 5 mm grid both ways (every 20 px), its lines 2 px wide and dark enough to pass for ink
    (whole, or broken where a photo made it faint): the grid is the plain sheet's, and the
    strokes' width is the walls'."""
    plain = _sheet(two_room_drawing(), ink=(25, 25, 30))
    page = plain.copy()
    lines = np.zeros(page.shape[:2], bool)
    lines[7::20, :] = lines[8::20, :] = lines[:, 7::20] = lines[:, 8::20] = True
    if dashed:
        lines &= np.random.default_rng(1).random(lines.shape) < 0.5
    walls = np.all(plain == (25, 25, 30), axis=2)
    page[lines & ~walls] = (90, 105, 125)
    imported = import_drawing(page, cells=16)
    expected = import_drawing(plain, cells=16)
    assert imported.crop == expected.crop
    np.testing.assert_array_equal(imported.grid, two_room_drawing())
    assert abs(imported.stroke_width - expected.stroke_width) <= 2


def test_a_filled_shape_of_the_drawings_own_colour_is_no_mark():
    """A drawing in a reddish purple (a purple marker under warm light: hue 340 degrees,
    saturated, bright enough), with a block of furniture filled in the same marker: no goal
    mark, one shape refused and said; a red dot on the same drawing in a blue-purple pen
    (hue 270) is the goal."""
    house = two_room_drawing()
    house[2:4, 2:4] = 1  # a block of furniture, filled: the size of a mark
    reddish = (165, 35, 60)  # hue 348 degrees, saturation 0.79, value 0.65
    imported = import_drawing(_sheet(house, ink=reddish), cells=16)
    assert imported.marks == {} and imported.refused_marks == 1
    assert any("drawing's own colour" in w for w in imported.warnings)
    np.testing.assert_array_equal(imported.grid, house)
    sheet = _sheet(two_room_drawing(), ink=(80, 40, 130))
    centre = (4 * PX + 3 * PX + PX // 2, 4 * PX + 4 * PX + PX // 2)  # cell (4, 3)
    cv2.circle(sheet, centre, 10, (210, 30, 30), -1)
    assert import_drawing(sheet, cells=16).marks == {"goal": (4, 3)}


def test_walls_coloured_in_with_separate_strokes_are_the_drawing_and_its_crop():
    """The outer wall coloured in with diagonal strokes a third of a cell wide that leave
    streaks of paper between some of them (each stroke its own piece of ink), around a large
    filled desk: the crop is the walls', and the grid the house's with the desk."""
    house = two_room_drawing()
    walls = np.pad(np.kron(house, np.ones((PX, PX), np.uint8)), 4 * PX)
    desk = np.zeros_like(walls)
    desk[4 * PX + 3 * PX : 4 * PX + 7 * PX, 4 * PX + 2 * PX : 4 * PX + 6 * PX] = 1
    ink = np.zeros_like(walls)
    _coloured_in(ink, walls, 45.0, 10.0, (0.4, 2.0, 4.0), np.random.default_rng(2))
    pieces, _ = cv2.connectedComponents(ink)
    assert pieces - 1 >= 5  # the streaks cut the walls into pieces
    ink |= desk
    sheet = np.full((*ink.shape, 3), 240, np.uint8)
    sheet[ink > 0] = PURPLE
    imported = import_drawing(sheet, cells=16)
    ys, xs = np.nonzero(walls)
    assert imported.crop == (xs.min(), ys.min(), xs.max() + 1, ys.max() + 1)
    expected = house.copy()
    expected[3:7, 2:6] = 1
    assert (imported.grid == expected).mean() >= 0.98


def test_a_plan_mostly_occupied_inside_its_walls_is_said():
    """Walls and blocks of furniture two cells deep that fill the rooms but for three
    corridors a cell wide (the strokes' width given: the walls'): 78 % of the cells inside the
    outer wall occupied, which a plan's rooms never are: said."""
    house = two_room_drawing()
    house[1:11, 1:15] = 1
    house[[3, 6, 9], 1:15] = 0
    imported = import_drawing(_sheet(house), 16, Corrections(stroke_width=PX))
    assert imported.inside_occupied > 0.75
    assert any("inside its outer walls" in w for w in imported.warnings)
    assert not any(
        "inside" in w for w in import_drawing(_sheet(two_room_drawing()), cells=16).warnings
    )


# --- corrections ------------------------------------------------------------------------------


def test_corrections_replace_what_the_importer_reads():
    """On a scan of the house with a red dot: the sheet given as the image's corners, the
    crop given as the one read, and the stroke width given as the one read change nothing;
    no marks takes no mark; a start and a goal given in the photo's pixels are reported in
    their cells; a threshold below the ink's darkness finds no drawing."""
    sheet = _sheet(two_room_drawing())
    cv2.circle(sheet, (4 * PX + 3 * PX + 15, 4 * PX + 4 * PX + 15), 10, (210, 30, 30), -1)
    read = import_drawing(sheet, cells=16)
    assert read.marks == {"goal": (4, 3)}
    h, w = sheet.shape[:2]
    corners = ((w - 1, 0), (0, 0), (0, h - 1), (w - 1, h - 1))  # any order
    for corrections in (
        Corrections(crop=read.crop),
        Corrections(stroke_width=read.stroke_width),
        Corrections(ink_threshold=read.ink_threshold),
    ):
        again = import_drawing(sheet, cells=16, corrections=corrections)
        np.testing.assert_array_equal(again.grid, read.grid)
        assert again.crop == read.crop and again.marks == read.marks
    given = import_drawing(sheet, cells=16, corrections=Corrections(sheet=corners))
    assert given.sheet_found and given.grid.shape == read.grid.shape
    assert (given.grid == read.grid).mean() >= 0.97
    assert import_drawing(sheet, 16, Corrections(marks=False)).marks == {}
    placed = Corrections(marks=False, start=(16.5 * PX, 6.5 * PX), goal=(175, 205))
    assert import_drawing(sheet, 16, placed).marks == {"start": (2, 12), "goal": (2, 1)}
    with pytest.raises(CmnError, match="outside the drawing"):
        import_drawing(sheet, 16, Corrections(goal=(5, 5)))
    with pytest.raises(CmnError, match="no drawing found"):
        import_drawing(sheet, 16, Corrections(ink_threshold=0.02))
    with pytest.raises(CmnError, match="does not lie on the rectified sheet"):
        import_drawing(sheet, 16, Corrections(crop=(0, 0, w + 10, h)))
    with pytest.raises(CmnError, match="outside the photo"):
        import_drawing(sheet, 16, Corrections(sheet=((0, 0), (w + 50, 0), (w, h), (0, h))))

"""What a real drawing brings that the importer must read or ignore, each on a sheet whose
answer is known by construction: marks only where a colour is saturated, clearly red or green
and compact; a dark marker of any hue as ink; a notebook's holes and printed header beside the
drawing left out of it; doorways in the outer wall closed before the outside's fill, and
counted; an implausible result said."""

import cv2
import numpy as np
import pytest
from helpers import DRAWING_PX, drawing_sheet, two_room_drawing

from cmn_taichi.maps.hand_drawn import import_drawing

PX = DRAWING_PX  # pixels per cell of the known grids
_house, _sheet = two_room_drawing, drawing_sheet


def test_a_dark_purple_marker_is_ink_and_no_mark():
    """A marker of hue 300 degrees, low saturation (as real drawings are made): the same grid
    as black ink, and no goal mark."""
    house = _house()
    black = import_drawing(_sheet(house), cells=16)
    purple = import_drawing(_sheet(house, ink=(78, 52, 84)), cells=16)
    np.testing.assert_array_equal(purple.grid, house)
    np.testing.assert_array_equal(black.grid, house)
    assert purple.marks == {}


def test_a_long_red_line_is_no_mark_and_a_red_dot_is():
    """A notebook's red margin line down the sheet is neither a mark nor the drawing; a red dot
    in the west room is the goal, in its cell."""
    sheet = _sheet(_house())
    cv2.line(sheet, (40, 0), (40, sheet.shape[0] - 1), (210, 40, 40), 3)
    assert import_drawing(sheet, cells=16).marks == {}
    centre = (4 * PX + 3 * PX + PX // 2, 4 * PX + 4 * PX + PX // 2)  # cell (4, 3) of the house
    cv2.circle(sheet, centre, 10, (210, 30, 30), -1)
    imported = import_drawing(sheet, cells=16)
    assert imported.marks == {"goal": (4, 3)}
    np.testing.assert_array_equal(imported.grid, _house())


def _pen_drawing(holes: bool, header: bool) -> np.ndarray:
    """An A4 page at 4 px per mm, a two-room house drawn in 1 mm pen lines, with ISO 838's
    three 6 mm holes 12 mm from the left edge and a printed header where asked."""
    page = np.full((840, 1188, 3), 240, np.uint8)
    ink = (25, 25, 30)
    cv2.rectangle(page, (300, 200), (900, 640), ink, 4)
    cv2.line(page, (600, 200), (600, 380), ink, 4)
    cv2.line(page, (600, 460), (600, 640), ink, 4)  # the door between the rooms
    if holes:
        for y in (100, 420, 740):
            cv2.circle(page, (48, y), 12, (110, 75, 45), -1)  # the table shows through
    if header:
        cv2.putText(page, "Date ______  No. ____", (700, 60), cv2.FONT_HERSHEY_SIMPLEX, 0.9,
                    (60, 60, 60), 2)  # fmt: skip
    return page


def test_holes_and_a_printed_header_beside_the_drawing_are_left_out():
    """The page's punched holes and its printed header: the grid spans the drawing alone, as
    it does on a plain page."""
    plain = import_drawing(_pen_drawing(False, False), cells=30)
    for holes, header in ((True, False), (False, True), (True, True)):
        imported = import_drawing(_pen_drawing(holes, header), cells=30)
        assert imported.crop == plain.crop, (holes, header)
        np.testing.assert_array_equal(imported.grid, plain.grid)


@pytest.mark.parametrize("doorways", [1, 3])
def test_doorways_in_the_outer_wall_are_closed_for_the_fill_and_counted(doorways):
    """Doorways of two cells (a door's width, 1/8 of the drawing) in the outer wall: the rooms
    stay free, the outside stays outside (the L's notch), and the importer says how many it
    closed."""
    house = np.zeros((12, 16), np.uint8)
    house[0, :] = house[:, 0] = house[11, :11] = house[:8, 15] = 1  # the L's outer walls ...
    house[7, 10:] = house[7:, 10] = 1  # ... round its notch, rows 8-11 by columns 11-15
    house[:, 6] = 1
    house[3:5, 6] = 0  # the inner wall and its door
    expected = house.copy()
    expected[8:, 11:] = 1  # the notch is outside the house
    for row, col in [(0, 2), (11, 3), (0, 11)][:doorways]:
        house[row, col : col + 2] = 0
        expected[row, col : col + 2] = 0
    imported = import_drawing(_sheet(house), cells=16)
    np.testing.assert_array_equal(imported.grid, expected)
    assert imported.openings == doorways


def test_the_closings_by_distance_are_opencvs_closings_by_the_same_disc():
    """The closings of the outside's fill, by distance transforms, against OpenCV's
    morphological closing with the disc as its structuring element (the pixels within
    (size - 1) / 2 of its centre), on sparse strokes, blots and ink on the image's edge."""
    from cmn_taichi.maps.hand_drawn import _closings

    rng = np.random.default_rng(4)
    mask = rng.random((160, 230)) < 0.004
    mask = cv2.dilate(mask.astype(np.uint8), np.ones((3, 7), np.uint8)) > 0
    mask[:, :2] |= rng.random((160, 2)) < 0.3  # ink on the edge: beyond it is not ink
    sizes = [3, 4, 9, 16, 31, 47]
    for size, closed in zip(sizes, _closings(mask, sizes), strict=True):
        radius = (size - 1) / 2
        reach = int(radius)  # the disc on the pixels' lattice, centred on one
        rows, cols = np.mgrid[-reach : reach + 1, -reach : reach + 1]
        disc = (np.hypot(rows, cols) <= radius).astype(np.uint8)
        expected = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, disc) > 0
        np.testing.assert_array_equal(closed, expected, err_msg=f"disc of {size} px")


def test_a_house_plan_that_is_nearly_all_free_is_said_to_be_implausible():
    """One thin-walled room is 95 % free: more than a house plan's 15-90 %."""
    room = np.zeros((40, 40), np.uint8)
    room[0, :] = room[-1, :] = room[:, 0] = room[:, -1] = 1
    imported = import_drawing(_sheet(np.kron(room, np.ones((1, 1), np.uint8))), cells=40)
    assert imported.warnings and "free" in imported.warnings[0]
    assert import_drawing(_sheet(_house()), cells=16).warnings == []


@pytest.mark.parametrize("colour", [(200, 210, 235), (100, 110, 160)], ids=["light", "dark"])
def test_ruled_lines_and_a_margin_line_are_no_ink(colour):
    """A notebook's ruled lines every 30 px across the page and its margin line down it, light
    as printed or dark enough to pass for ink (as in a dim photo): the grid is the plain
    page's. The dark ones are told from strokes by being thin, straight, long and evenly
    spaced."""
    plain = import_drawing(_pen_drawing(False, False), cells=30)
    page = _pen_drawing(False, False)
    for y in range(90, 840, 30):
        cv2.line(page, (0, y), (1187, y), colour, 2)
    cv2.line(page, (120, 0), (120, 839), (200, 60, 60), 2)
    imported = import_drawing(page, cells=30)
    assert imported.crop == plain.crop
    np.testing.assert_array_equal(imported.grid, plain.grid)

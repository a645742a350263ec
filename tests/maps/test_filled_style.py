"""The filled drawing style, as people draw with a marker on a notebook page: walls as thick
filled bands, furniture hatched, doorways to the outside left open in the outer wall, a dark
purple marker, a lined notebook page (ruled lines, a printed header, a margin line, punched
holes) photographed on a table with a painted rim.

The importer against a drawing whose grid is known by construction (the flat of
``test_hand_drawn.py``, drawn in this style), and against the same house drawings on plain paper
scanned clean; the generator on its own (bands, hatches, doorways, colours, the page); and the
thin style's drawings, unchanged draw for draw."""

import dataclasses
import hashlib
import json

import cv2
import numpy as np
import pytest

from cmn_taichi.maps.hand_drawn import import_drawing, read_image
from cmn_taichi.maps.paper import (
    HOLE_RGB,
    marker_colour,
    marker_sheet,
    notebook_sheet,
    punched_holes,
)
from cmn_taichi.maps.photo import photograph
from cmn_taichi.maps.sketch import (
    hand_drawn_map,
    imported_map,
    photographed_drawing,
    sketch_house_filled,
)
from cmn_taichi.maps.sketch_styles import FilledStyle, SketchStyle
from cmn_taichi.scene.catalog import BUNDLED_DIR

CELL_PX = 32  # each cell of the known grid a 32 px square: 7.9 mm on the page
PAGE = (848, 1200)  # an A4 page, landscape, 1200 px on its long side (FilledStyle's)
MM = PAGE[1] / 297.0  # px per mm of that page
TOP, LEFT = 5, 7  # cells of paper above and left of the drawing: clear of header and margin line


def _filled_flat():
    """The L-shaped flat of ``test_hand_drawn._flat`` (14 x 20 cells: two rooms, a door between
    them, a wardrobe, the L's notch at the bottom right), drawn with a marker: its walls are
    straight runs of cells, each drawn as a filled band along the run's cells; the outer wall
    has three doorways (row 3 of the left wall; columns 3-4 and 15 of the top wall), cells of
    no wall; the wardrobe is hatched.

    Returns the walls (row0, col0, row1, col1, inclusive), the wardrobe's cells (row0, col0,
    row1, col1), the doorways' cells, and the expected grid: the walls and the wardrobe
    occupied, the notch outside (occupied), the doorways' cells free (the paper beyond them is
    outside the grid, which spans the ink)."""
    walls = [
        (0, 0, 0, 2),  # the top wall, doorways at columns 3-4 and 15
        (0, 5, 0, 14),
        (0, 16, 0, 19),
        (13, 0, 13, 11),  # the bottom wall, to the notch
        (0, 0, 2, 0),  # the left wall, a doorway at row 3
        (4, 0, 13, 0),
        (0, 19, 6, 19),  # the right wall, to the notch
        (6, 11, 6, 19),  # the notch's walls
        (6, 11, 13, 11),
        (0, 7, 3, 7),  # the wall between the rooms, a door at rows 4-5
        (6, 7, 13, 7),
    ]
    wardrobe = (9, 2, 10, 3)
    doorways = [(3, 0), (0, 3), (0, 4), (0, 15)]
    expected = np.zeros((14, 20), np.uint8)
    for r0, c0, r1, c1 in [*walls, wardrobe]:
        expected[r0 : r1 + 1, c0 : c1 + 1] = 1
    expected[7:, 12:] = 1  # the notch is outside the house
    return walls, wardrobe, doorways, expected


def _band(canvas: np.ndarray, run, rng: np.random.Generator) -> None:
    """A marker's band along a run of cells: 0.8-0.95 of a cell wide, centred on the cells,
    from the run's first cell's edge to its last's, its edges a little ragged (a px or so)."""
    r0, c0, r1, c1 = run
    width = rng.uniform(0.8, 0.95) * CELL_PX
    horizontal = r0 == r1
    start, end = (c0, c1 + 1) if horizontal else (r0, r1 + 1)
    along = np.linspace(start * CELL_PX, end * CELL_PX, 4 * (end - start) + 1)
    middle = ((r0 if horizontal else c0) + 0.5) * CELL_PX
    ragged = [np.clip(rng.normal(0, 0.7, len(along)), -1.5, 1.5) for _ in range(2)]
    sides = [middle - width / 2 + ragged[0], middle + width / 2 + ragged[1]]
    edge = np.concatenate([along, along[::-1]])
    across = np.concatenate([sides[0], sides[1][::-1]])
    points = np.column_stack([edge, across] if horizontal else [across, edge])
    points = points + [LEFT * CELL_PX, TOP * CELL_PX]
    cv2.fillPoly(canvas, [np.round(points).astype(np.int32)], 1)


def _hatched(canvas: np.ndarray, cells) -> None:
    """A box over ``cells`` (row0, col0, row1, col1), hatched: its outline and 45-degree
    strokes 5 px (1.2 mm) wide, 11 px (2.8 mm) apart: 6 px of paper between them."""
    r0, c0, r1, c1 = cells
    x0, y0 = (LEFT + c0) * CELL_PX + 3, (TOP + r0) * CELL_PX + 3
    x1, y1 = (LEFT + c1 + 1) * CELL_PX - 4, (TOP + r1 + 1) * CELL_PX - 4
    inside = np.zeros_like(canvas)
    cv2.rectangle(inside, (x0, y0), (x1, y1), 1, -1)
    strokes = np.zeros_like(canvas)
    for k in range(x0 - (y1 - y0), x1, 16):  # 16 px along a row: 11 px across the strokes
        cv2.line(strokes, (k, y1), (k + (y1 - y0), y0), 1, 5)
    canvas |= strokes & inside
    cv2.rectangle(canvas, (x0, y0), (x1, y1), 1, 5)


def _filled_flat_ink(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The filled flat's ink on a page (:data:`PAGE`), and its expected grid."""
    walls, wardrobe, _, expected = _filled_flat()
    canvas = np.zeros(PAGE, np.uint8)
    for run in walls:
        _band(canvas, run, rng)
    _hatched(canvas, wardrobe)
    return canvas.astype(bool), expected


def _cell_cover(ink: np.ndarray) -> np.ndarray:
    """The share of each cell of the flat's grid that ``ink`` covers."""
    top, left = TOP * CELL_PX, LEFT * CELL_PX
    drawing = ink[top : top + 14 * CELL_PX, left : left + 20 * CELL_PX].astype(np.float32)
    return cv2.resize(drawing, (20, 14), interpolation=cv2.INTER_AREA)


def _notebook_photo(ink, rng, marks=None):
    """``ink`` on a notebook page, photographed on a table as the filled style's drawings
    are."""
    sheet = notebook_sheet(ink, rng, marks)
    return photograph(sheet, rng, holes=punched_holes(ink.shape), rim=True, drop_shadow=True)


def _record(name: str) -> dict:
    return json.loads((BUNDLED_DIR / f"{name}.json").read_text())


def _sha256(array: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()


# --- the oracle ---------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_the_filled_flat_covers_its_walls_cells_and_no_others(seed):
    """The known grid is right by construction: each wall cell mostly covered by its band, the
    wardrobe's cells hatched (paper between the strokes), the doorways and every other cell
    left (nearly) blank."""
    ink, expected = _filled_flat_ink(np.random.default_rng(seed))
    walls, wardrobe, doorways, _ = _filled_flat()
    cover = _cell_cover(ink)
    drawn = np.zeros_like(expected, bool)
    for r0, c0, r1, c1 in walls:
        drawn[r0 : r1 + 1, c0 : c1 + 1] = True
    assert cover[drawn].min() >= 0.75
    r0, c0, r1, c1 = wardrobe
    box = cover[r0 : r1 + 1, c0 : c1 + 1]
    assert 0.3 <= box.mean() <= 0.8 and box.min() >= 0.3
    box_cells = np.zeros_like(drawn)
    box_cells[r0 : r1 + 1, c0 : c1 + 1] = True
    assert cover[~drawn & ~box_cells].max() <= 0.1
    for row, col in doorways:
        assert expected[row, col] == 0 and cover[row, col] <= 0.1
    assert expected[7:, 12:].all() and expected[1:6, 1:7].sum() == 0


# --- the importer against the known grid (these need the importer for this style) ----------


def test_the_filled_flat_on_plain_paper_scanned_clean_comes_back():
    ink, expected = _filled_flat_ink(np.random.default_rng(0))
    imported = import_drawing(marker_sheet(ink, np.random.default_rng(0)), cells=20)
    assert imported.grid.shape == expected.shape
    assert (imported.grid == expected).mean() >= 0.99


def test_the_filled_flat_on_a_notebook_page_scanned_clean_comes_back():
    """The page's print (ruled lines, header, margin line) and its holes are not ink."""
    rng = np.random.default_rng(1)
    ink, expected = _filled_flat_ink(rng)
    imported = import_drawing(notebook_sheet(ink, rng), cells=20)
    assert imported.grid.shape == expected.shape
    assert (imported.grid == expected).mean() >= 0.97


@pytest.mark.parametrize("seed", range(4))
def test_the_filled_flat_photographed_on_a_notebook_page_comes_back(seed):
    rng = np.random.default_rng(seed)
    ink, expected = _filled_flat_ink(rng)
    imported = import_drawing(_notebook_photo(ink, rng), cells=20)
    assert imported.sheet_found
    assert imported.grid.shape == expected.shape
    assert (imported.grid == expected).mean() >= 0.97


def test_marks_on_a_notebook_page_are_found_and_nothing_else_is():
    """The red goal and green start dots are found in their cells; neither the purple marker
    nor the long red margin line is a mark."""
    rng = np.random.default_rng(5)
    ink, _ = _filled_flat_ink(rng)
    marks = {  # (x, y) px of the centres of cells (2, 4) and (4, 15)
        "goal": ((LEFT + 4.5) * CELL_PX, (TOP + 2.5) * CELL_PX),
        "start": ((LEFT + 15.5) * CELL_PX, (TOP + 4.5) * CELL_PX),
    }
    imported = import_drawing(_notebook_photo(ink, rng, marks), cells=20)
    assert imported.marks == {"goal": (2, 4), "start": (4, 15)}
    assert imported.grid[2, 4] == 0 and imported.grid[4, 15] == 0


# drawings whose grid's short side is 0.28-0.4 cells from a rounding's edge (26.22, 38.90,
# 25.15 and 25.89 cells on the plain sheet): the photo's small error in the sheet's proportions
# (up to 1 %) does not change the grid's shape
HOUSES_IMPORTED = [("test_00", 3), ("test_00", 6), ("test_01", 5), ("test_01", 6)]


@pytest.mark.parametrize(("house", "seed"), HOUSES_IMPORTED)
def test_a_filled_house_drawing_photographed_imports_as_it_does_on_plain_paper(house, seed):
    """A generated house drawn in the filled style, on a notebook page and photographed, comes
    back as the same grid as the same ink on plain paper scanned clean (to 3 % of cells): the
    notebook and the photo change nothing; and the drawing's doors join its rooms."""
    drawing = photographed_drawing(_record(house), seed, FilledStyle())
    clean = import_drawing(drawing.plain, cells=40)
    photographed = imported_map(drawing, cells=40).imported
    assert photographed.grid.shape == clean.grid.shape
    assert (photographed.grid == clean.grid).mean() >= 0.97
    from scipy import ndimage

    pieces, _ = ndimage.label(clean.grid == 0)
    sizes = np.bincount(pieces.ravel())[1:]
    assert sizes.max() >= 0.9 * sizes.sum()  # the doors join the rooms into one free space


def test_hand_drawn_map_draws_in_the_style_it_is_given():
    record = _record("test_00")
    drawn = hand_drawn_map(record, seed=0, cells=40, style=FilledStyle())
    assert drawn.sheet.shape == (*PAGE, 3)  # a notebook page, landscape for this house
    expected = photographed_drawing(record, 0, FilledStyle())
    np.testing.assert_array_equal(drawn.photo, expected.photo)
    assert max(drawn.imported.grid.shape) == 40


# --- the generator on its own ---------------------------------------------------------------

HOUSES = [("test_00", 0), ("test_00", 3), ("test_01", 1), ("test_01", 4)]


def _wall_edges(record: dict):
    """Each room's four walls, (a, b) on their middle [m], as the drawing draws them."""
    half = record["wall_thickness"]["inner"] / 2
    for room in record["rooms"]:
        x0, y0, x1, y1 = np.array(room["bounds"]) + np.array([-1, -1, 1, 1]) * half
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        yield from zip(corners[:-1], corners[1:], strict=True)


def _cut_zones(sketch) -> np.ndarray:
    """Where the drawing cut its doors and doorways, with a band's width to spare along them
    and two across (bool, the sheet's shape)."""
    zones = np.zeros(sketch.ink.shape, np.uint8)
    for cut in sketch.doors + sketch.openings:
        centre, axis = np.array(cut["center"], float), cut["axis"]
        along = np.zeros(2)
        along[axis] = cut["width"] / 2
        ends = np.array([centre - along, centre + along])
        xs, ys = sketch.to_sheet(ends[:, 0], ends[:, 1])
        spare = np.array([sketch.band, 2 * sketch.band])
        spare = spare if axis == 0 else spare[::-1]
        low = np.floor(np.minimum([xs[0], ys[0]], [xs[1], ys[1]]) - spare).astype(int)
        high = np.ceil(np.maximum([xs[0], ys[0]], [xs[1], ys[1]]) + spare).astype(int)
        cv2.rectangle(zones, tuple(int(v) for v in low), tuple(int(v) for v in high), 1, -1)
    return zones.astype(bool)


@pytest.mark.parametrize(("house", "seed"), HOUSES)
def test_the_walls_are_filled_bands_of_a_markers_width(house, seed):
    """Across each wall's middle, away from its doors and doorways and past its corners, the
    ink is a band of the drawing's width: 3-8 mm, as a marker draws it."""
    record = _record(house)
    sketch = sketch_house_filled(record, np.random.default_rng(seed))
    band = sketch.band
    assert 3.0 <= band / sketch.px_per_mm <= 8.0
    zones = _cut_zones(sketch)
    h, w = sketch.ink.shape
    widths = []
    for a, b in _wall_edges(record):
        (ax, bx), (ay, by) = sketch.to_sheet(np.array([a[0], b[0]]), np.array([a[1], b[1]]))
        length = np.hypot(bx - ax, by - ay)
        direction = np.array([bx - ax, by - ay]) / length
        normal = np.array([-direction[1], direction[0]])
        steps = np.arange(band, length - band, 4.0)
        points = np.array([ax, ay]) + steps[:, None] * direction
        inside = ~zones[np.round(points[:, 1]).astype(int), np.round(points[:, 0]).astype(int)]
        if not inside.any():
            continue
        across = np.arange(-1.5 * band, 1.5 * band + 1)
        profile = points[inside][:, None, :] + across[None, :, None] * normal
        xs = np.clip(np.round(profile[..., 0]).astype(int), 0, w - 1)
        ys = np.clip(np.round(profile[..., 1]).astype(int), 0, h - 1)
        inked = sketch.ink[ys, xs]
        assert inked[:, len(across) // 2].all(), "a wall's middle is not inked"
        counts = inked.sum(axis=1)
        assert counts.min() >= 0.75 * band, "a band is too thin or broken"
        widths.append(counts)
    widths = np.concatenate(widths)
    assert len(widths) > 200
    assert 0.9 * band <= np.median(widths) <= 1.25 * band


@pytest.mark.parametrize(("house", "seed"), HOUSES)
def test_furniture_is_hatched_with_paper_between_the_strokes(house, seed):
    """Inside each drawn box, away from the walls' bands and other boxes, the ink covers 30-80 %
    (an outline and strokes with paper between them, not a filled box), and the paper inside is
    in several strips."""
    record = _record(house)
    sketch = sketch_house_filled(record, np.random.default_rng(seed))
    walls = np.zeros(sketch.ink.shape, np.uint8)
    for a, b in _wall_edges(record):
        (ax, bx), (ay, by) = sketch.to_sheet(np.array([a[0], b[0]]), np.array([a[1], b[1]]))
        thickness = int(np.ceil(3 * sketch.band))
        cv2.line(walls, (int(ax), int(ay)), (int(bx), int(by)), 1, thickness)
    masks = []
    for box in sketch.boxes:
        mask = np.zeros(sketch.ink.shape, np.uint8)
        cv2.fillPoly(mask, [np.round(box).astype(np.int32)], 1)
        masks.append(mask.astype(bool))
    checked = 0
    for k, mask in enumerate(masks):
        others = np.any([m for j, m in enumerate(masks) if j != k], axis=0) if len(masks) > 1 else 0
        alone = mask & ~walls.astype(bool) & ~others
        if alone.sum() < 0.3 * mask.sum() or alone.sum() < 400:
            continue
        cover = sketch.ink[alone].mean()
        assert 0.3 <= cover <= 0.8, f"box {k}: {cover:.2f} of it inked"
        inner = cv2.erode(mask.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool)
        strips, _ = cv2.connectedComponents((inner & ~sketch.ink).astype(np.uint8))
        assert strips - 1 >= 2, f"box {k}: its paper is not in strips"
        checked += 1
    assert checked >= 2


@pytest.mark.parametrize(("house", "seed"), HOUSES)
def test_the_outer_wall_has_doorways_the_outside_comes_in_by(house, seed):
    """2-4 doorways, 0.8-1.0 m wide, two of them on one side of the house; across each the
    wall is not inked, and a flood fill from the page's edge through the paper (never crossing
    ink) enters the room behind it."""
    record = _record(house)
    sketch = sketch_house_filled(record, np.random.default_rng(seed))
    openings = sketch.openings
    assert 2 <= len(openings) <= 4
    sides = [tuple(o["normal"]) for o in openings]
    assert max(sides.count(side) for side in sides) >= 2
    padded = np.pad(~sketch.ink, 1, constant_values=True).astype(np.uint8)
    _, labels = cv2.connectedComponents(padded, connectivity=4)
    outside = (labels == labels[0, 0])[1:-1, 1:-1]
    for opening in openings:
        assert 0.8 <= opening["width"] <= 1.0
        centre, axis = np.array(opening["center"]), opening["axis"]
        along = np.zeros(2)
        along[axis] = 1.0
        span = centre + np.linspace(-0.8, 0.8, 9)[:, None] * along * opening["width"] / 2
        xs, ys = sketch.to_sheet(span[:, 0], span[:, 1])
        assert not sketch.ink[np.round(ys).astype(int), np.round(xs).astype(int)].any()
        assert outside[np.round(ys).astype(int), np.round(xs).astype(int)].all()
        room = np.array(record["rooms"][opening["room"]]["bounds"])
        (x0, x1), (y1, y0) = sketch.to_sheet(room[[0, 2]], room[[1, 3]])
        pad = int(np.ceil(sketch.band))
        interior = outside[int(y0) + pad : int(y1) - pad, int(x0) + pad : int(x1) - pad]
        assert interior.mean() > 0.2, "the outside does not come into the room"


@pytest.mark.parametrize(("house", "seed"), HOUSES)
def test_the_drawing_keeps_to_the_pages_writing_area(house, seed):
    """Right of the holes and the margin line, below the header, inside the page."""
    style = FilledStyle()
    sketch = sketch_house_filled(_record(house), np.random.default_rng(seed), style)
    h, w = sketch.ink.shape
    assert max(h, w) == style.sheet_px
    assert max(h, w) / min(h, w) == pytest.approx(297 / 210, rel=0.01)
    ys, xs = np.nonzero(sketch.ink)
    mm = sketch.px_per_mm
    assert xs.min() > style.margin_line[1] * mm and ys.min() > style.first_rule[1] * mm
    assert xs.max() < w - 5 * mm and ys.max() < h - 5 * mm
    assert not (sketch.ink & (punched_holes(sketch.ink.shape, style) > 0)).any()


@pytest.mark.parametrize("seed", range(3))
def test_the_marker_is_a_dark_greyish_purple_not_the_goals_red(seed):
    """The ink's pixels on the page: hue about 300 degrees, low saturation (under the
    importer's 110 for a mark), dark; each drawing's marker a little different."""
    rng = np.random.default_rng(seed)
    sketch = sketch_house_filled(_record("test_00"), rng)
    sheet = notebook_sheet(sketch.ink, rng)
    core = cv2.erode(sketch.ink.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    hsv = cv2.cvtColor(sheet, cv2.COLOR_RGB2HSV)[core].astype(float)  # hue 0-180
    hue, saturation, value = hsv[:, 0] * 2, hsv[:, 1], hsv[:, 2]
    assert 285 <= np.median(hue) <= 315
    assert np.mean(np.abs(hue - 300) <= 30) >= 0.99  # the ruled lines shift it, under the dye
    assert np.median(saturation) <= 0.45 * 255 and np.mean(saturation > 110) <= 0.01
    assert np.median(value) <= 100
    red = ((hue < 20) | (hue > 340)) & (saturation > 110) & (value > 110)
    assert red.mean() == 0


def test_marker_colours_vary_within_the_purple():
    rng = np.random.default_rng(0)
    colours = np.array([marker_colour(rng) for _ in range(50)])
    hsv = cv2.cvtColor(colours.astype(np.uint8)[None], cv2.COLOR_RGB2HSV)[0].astype(float)
    assert np.all(np.abs(hsv[:, 0] * 2 - 300) <= 12)
    assert np.all(hsv[:, 1] <= 0.45 * 255) and np.all(hsv[:, 2] <= 0.4 * 255)
    assert colours.std(axis=0).min() > 2  # not one colour for all drawings
    assert np.abs(colours - [75, 50, 80]).max(axis=1).min() < 12  # the users' marker among them


def test_the_notebook_page_is_ruled_headed_margined_and_punched():
    """A blank page: faint light blue-grey ruled lines 7-8.5 mm (about a thirtieth of the
    page's height) apart, much brighter than ink; a long faint red margin line 26-32 mm from
    the left edge; a small dark grey header above the first line; three holes 6 mm across,
    80 mm apart, 12 mm from the left edge, showing the table's brown."""
    style = FilledStyle()
    sheet = notebook_sheet(np.zeros(PAGE, bool), np.random.default_rng(0))
    grey = cv2.cvtColor(sheet, cv2.COLOR_RGB2GRAY).astype(float)
    h, w = PAGE
    paper = np.median(grey)
    body = slice(int(style.first_rule[1] * MM) - 4, h)
    rows = grey[body, w // 2 : int(0.95 * w)].mean(axis=1)
    dark = np.nonzero(rows < paper - 8)[0]
    starts = dark[np.concatenate([[True], np.diff(dark) > 1])]
    spacing = np.diff(starts)
    assert len(starts) >= 20
    assert spacing.min() >= 7.0 * MM - 1.5 and spacing.max() <= 8.5 * MM + 1.5
    assert h / 36 <= np.median(spacing) <= h / 24
    lines = np.zeros(PAGE, bool)
    lines[body.start + dark, w // 2 : int(0.95 * w)] = True
    line_grey = grey[lines & (grey < paper - 8)]
    assert line_grey.min() >= 150  # light: an ink pixel is under 110
    rgb = sheet[lines & (grey < paper - 8)].astype(float)
    assert np.all(rgb[:, 2] > rgb[:, 0])  # blue-grey
    redness = sheet[..., 0].astype(float) - sheet[..., 2]
    columns = np.nonzero((redness[h // 4 :] > 15).mean(axis=0) > 0.9)[0]
    assert len(columns) >= 1 and columns.max() - columns.min() <= 3  # one long thin line
    assert style.margin_line[0] * MM - 1 <= columns.mean() <= style.margin_line[1] * MM + 1
    header = grey[: int(style.first_rule[0] * MM) - 2, w // 2 :] < 160
    assert 50 <= header.sum() <= 0.05 * header.size  # small print
    top, left = int(style.first_rule[1] * MM) + 2, int(style.margin_line[1] * MM) + 3
    assert (grey[top:, left:] >= 150).all()  # nothing dark below the header but ink would be
    holes = punched_holes(PAGE) > 0.5
    count, _, stats, centres = cv2.connectedComponentsWithStats(holes.astype(np.uint8))
    assert count - 1 == 3
    assert np.all(np.abs(stats[1:, cv2.CC_STAT_WIDTH] - 6 * MM) <= 2)
    assert np.all(np.abs(centres[1:, 0] - 12 * MM) <= 1)
    assert np.all(np.abs(np.diff(np.sort(centres[1:, 1])) - 80 * MM) <= 1)
    assert np.abs(sheet[holes].astype(float) - HOLE_RGB).max() <= 2


def test_the_photo_shows_the_table_through_the_holes():
    """Photographed with its holes, the page shows three dark holes where it is punched, and
    nothing else changes (the holes draw nothing from the photo's generator)."""
    sheet = notebook_sheet(np.zeros(PAGE, bool), np.random.default_rng(0))
    holes = punched_holes(PAGE)
    white = np.full_like(sheet, 240)
    punched = photograph(white, np.random.default_rng(1), holes=holes)
    whole = photograph(white, np.random.default_rng(1))
    changed = np.abs(punched.astype(int) - whole.astype(int)).max(axis=2) > 40
    count, _, stats, _ = cv2.connectedComponentsWithStats(changed.astype(np.uint8))
    assert count - 1 == 3
    assert np.all(stats[1:, cv2.CC_STAT_AREA] > 0.3 * np.pi * (3 * MM) ** 2)


@pytest.mark.parametrize("seed", range(4))
def test_the_photo_has_a_painted_rim_along_one_side(seed):
    photo = _notebook_photo(np.zeros(PAGE, bool), np.random.default_rng(seed)).astype(float)
    edges = [photo[:8], photo[-8:], photo[:, :8], photo[:, -8:]]
    means = np.array([edge.reshape(-1, 3).mean(axis=0) for edge in edges])
    chroma = means / means.sum(axis=1, keepdims=True)  # the colour, whatever the light
    table = np.median(chroma, axis=0)  # three sides are table
    distances = np.linalg.norm(chroma - table, axis=1)
    assert np.sum(distances > 0.06) == 1, distances


# --- the thin style, unchanged --------------------------------------------------------------

# sha256 of the ink, the sheet and the photo of hand_drawn_map(record, seed) in the thin style,
# as the code before the filled style made them (git show HEAD:cmn_taichi/maps/sketch.py, run
# as a module of its own); with numpy 2.4.6 and OpenCV 5.1.0
THIN = {
    ("test_00", 0): (
        "ae7d4b414031340dcdf69a59f287e577ffb5af1ddaf48d3c7d4690196ba829c3",
        "84b082dc6671203417f724af24b4191f6cd9f387acb04858ccb69eb7a2c32ea8",
        "cb06d0bae5887090c0a847e3606e9a534e5820de8515270037f8c58f83af5f96",
    ),
    ("test_01", 2): (
        "3f8be4f4cf13c920abbf8ebe61a5cd009ed5569dbbcc08468c2c78c618ae639c",
        "e6b1d71757d96ffc4686d9646f7972e776cf023a91fd29554625570dff2780b6",
        "e0a12b82e6f1eddc0579023cc8eb84b1184128c265275fc1c51a809783df334b",
    ),
}


@pytest.mark.parametrize(("house", "seed"), list(THIN))
def test_the_thin_style_draws_as_it_always_has(house, seed):
    drawn = hand_drawn_map(_record(house), seed=seed)
    assert (_sha256(drawn.sketch.ink), _sha256(drawn.sheet), _sha256(drawn.photo)) == THIN[
        (house, seed)
    ]


def test_the_thin_styles_parameters_are_unchanged():
    """SketchStyle's fields are part of Task HD's run digest."""
    assert dataclasses.asdict(SketchStyle()) == {
        "scale_error": 0.15,
        "wobble": 0.002,
        "stroke": (0.004, 0.008),
        "door_shift": 0.15,
        "min_furniture_area": 0.6,
        "forget": 0.15,
        "box_jitter": 0.08,
        "sheet_px": 1200,
    }


# --- houses sketch --style ------------------------------------------------------------------


def test_houses_sketch_filled_writes_the_sheet_and_photo_before_importing(tmp_path):
    """The sheet and the photo are written before the photo is imported, whatever the
    importer makes of it: the notebook page drawn for the house and seed."""
    from cmn_taichi.cli import main

    main(["houses", "sketch", "test_00", "--style", "filled", "--out", str(tmp_path)])
    sheet = read_image(tmp_path / "test_00_sheet.png")
    expected = photographed_drawing(_record("test_00"), 0, FilledStyle())
    np.testing.assert_array_equal(sheet, expected.sheet)
    assert read_image(tmp_path / "test_00_photo.jpg").shape == expected.photo.shape


@pytest.mark.parametrize("style", ["filled", "pad"])
def test_houses_sketch_in_a_marker_style_imports_its_photo(tmp_path, capsys, style):
    from cmn_taichi.cli import main

    args = ["houses", "sketch", "test_00", "--style", style, "--out", str(tmp_path), "--json"]
    assert main(args) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["style"] == style
    grid = np.load(tmp_path / "test_00_drawn.npy")
    assert report["shape"] == list(grid.shape) and max(grid.shape) == 40
    assert (tmp_path / "test_00_preview.png").is_file()


def test_every_style_name_has_its_style():
    from cmn_taichi.maps.sketch_styles import STYLES, PadStyle, named_style

    assert [type(named_style(name)) for name in STYLES] == [SketchStyle, FilledStyle, PadStyle]


def test_houses_sketch_thin_writes_the_sheet_it_always_has(tmp_path):
    from cmn_taichi.cli import main

    assert main(["houses", "sketch", "test_00", "--style", "thin", "--out", str(tmp_path)]) == 0
    sheet = read_image(tmp_path / "test_00_sheet.png")
    assert _sha256(sheet) == THIN[("test_00", 0)][1]


@pytest.mark.parametrize(
    "argv",
    [
        [
            "evaluate",
            "--task",
            "CG",
            "--houses",
            "1",
            "--episodes",
            "1",
            "--sketch-style",
            "filled",
        ],
        ["navigate", "--task", "CI", "--sketch-style", "filled", "--no-figures"],
    ],
    ids=["evaluate", "navigate"],
)
def test_a_sketch_style_outside_task_hd_is_refused(tmp_path, capsys, argv):
    from cmn_taichi.cli import main

    out = tmp_path / "run"
    assert main([*argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("error:") == 1 and "--sketch-style" in err and "Traceback" not in err
    assert not out.exists()


def test_evaluate_records_the_filled_style_and_draws_with_it(tmp_path):
    """Task HD in the filled style on one house: run.json says so, and the episodes differ
    from the thin style's (another drawing, so other cells and goals)."""
    from cmn_taichi.cli import main

    base = ["evaluate", "--task", "HD", "--method", "cmn", "--houses", "1", "--episodes", "1"]
    filled, thin = tmp_path / "filled", tmp_path / "thin"
    assert main([*base, "--sketch-style", "filled", "--out", str(filled), "--json"]) == 0
    assert main([*base, "--out", str(thin), "--json"]) == 0
    assert json.loads((filled / "run.json").read_text())["sketch_style"] == "filled"
    assert "sketch_style" not in json.loads((thin / "run.json").read_text())
    assert (filled / "episodes.jsonl").read_bytes() != (thin / "episodes.jsonl").read_bytes()

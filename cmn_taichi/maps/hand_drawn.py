"""Hand-drawn maps: a photo or scan of a drawing (dark strokes or filled shapes on light paper)
turned into a binary occupancy grid, as CMN takes it for Task HD.

The stages, each robust to what a phone photo of a sheet on a table brings, each shown in the
preview (:mod:`cmn_taichi.maps.import_preview`) and each open to a user's correction where it
reads a drawing wrong (:class:`Corrections`):

1. **the sheet**: the largest bright, colourless four-sided region (Otsu's threshold on
   brightness less saturation, which the shade changes little) is the paper, rectified by a
   perspective warp; where none stands out (a scan, or a photo filled by the sheet), the whole
   image;
2. **ink**: what is much darker than the paper around it (the grey image over the paper's own
   brightness, estimated at low resolution by a closing wide enough to erase strokes and drawn
   furniture; Otsu's threshold on that ratio, kept within [0.5, 0.85]); a squared or ruled
   paper's printed lines (thin, on an evenly spaced
   lattice of rows or columns, broken or whole) and a notebook's margin line are not;
3. **marks** (a red goal, a green start): colours saturated, bright, clearly red or green and
   compact (a dot, a cross, a small circle), and unlike the drawing's own ink (a filled shape
   of the drawing's colour, reddened by a warm light, is no mark);
4. **the drawing**: the strokes' width from the ink's own distance transform (the median along
   the ridges of its pieces, specks and stray print left out and a broad marker's pinholes
   filled, so that they do not make it thin); hatching and
   streaks of paper inside filled shapes closed (gaps of up to 1.5 stroke widths, never more
   than 0.8 of a cell, which a door exceeds); specks and what lies beside the drawing (a
   notebook's punched holes and printed header) dropped, the drawing grown from its walls (the
   piece of ink that spans the widest box) and cropped to it;
5. **outside**: the paper reached from beyond the crop's edge without crossing the filled
   drawing is occupied (the authors flood-fill from the image corner); doorways in the outer
   wall, up to a door's width, are closed for that fill first, and counted;
6. **a drawing, not noise**: a map is a few strokes that enclose rooms. It is no drawing where
   its ink is many small pieces (the ten largest hold under half of it: noise, grain, texture),
   where its longest piece spans under twelve stroke widths (specks), or where it encloses rooms
   of under a fifth of its area (a house's rooms are most of its plan);
7. **cells**: the crop resampled to ``cells`` on its long side; a cell is occupied when ink or
   outside covers more than half of what a stroke crossing it would cover
   (:func:`occupancy_threshold`); a grid under 15 % or over 90 % free, or mostly occupied
   inside its outer walls, is said.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from cmn_taichi.errors import CmnError

IMPORTER_VERSION = 4
"""Raised whenever the importer reads a drawing otherwise, so that a Task HD run folder of an
older importer is not resumed (2: marks compact, the drawing alone, doorways closed to a door's
width, hatches filled, dark ruled lines left out; 3: the stroke width over the ink's area, a
paper's grid left out in both directions, hatches closed before the outside's fill, marks unlike
the ink, the drawing grown from its widest piece; 4: the closings by distance transforms, a
cell here and there)."""
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
MARK_COLOURS = ("goal", "start")  # red and green marks
MIN_CELLS, MAX_CELLS = 8, 400
STROKE_PIECES, MIN_STROKE_SHARE = 10, 0.5  # the largest pieces of ink, and their least share
MIN_STROKE_LENGTH = 12  # stroke widths the longest piece of ink spans at least (a wall)
MIN_ROOMS = 0.2  # the least share of the drawing's area that its strokes enclose as rooms
PHONE_FOCAL = 0.78  # focal length over the photo's long side: a phone's main camera, 65 degrees
MARK_HUE = 20  # a mark's hue lies within this many degrees of pure red or green
INK_HUE = 30  # ... and this many degrees or more from the drawing's own ink's hue
INK_THRESHOLD = (0.5, 0.85)  # the range of the ink's threshold on the grey over the paper's


@dataclass(frozen=True)
class Corrections:
    """What a user tells the importer where its own reading of a drawing is wrong; each left
    None (or True) is read from the photo.

    Attributes:
        stroke_width: the strokes' width [px of the rectified sheet].
        ink_threshold: the ink's threshold: what is darker than this share of the paper's
            brightness around it is ink (0-1; read: Otsu's, within :data:`INK_THRESHOLD`).
        marks: whether to look for coloured marks at all.
        sheet: the sheet's four corners (x, y) in the photo [px], in any order.
        crop: the drawing's box (x0, y0, x1, y1) on the rectified sheet [px] (the preview's
            axes).
        start, goal: the start's and the goal's place (x, y) in the photo [px]; they replace
            the marks.
    """

    stroke_width: float | None = None
    ink_threshold: float | None = None
    marks: bool = True
    sheet: tuple[tuple[float, float], ...] | None = None
    crop: tuple[int, int, int, int] | None = None
    start: tuple[float, float] | None = None
    goal: tuple[float, float] | None = None


@dataclass
class ImportedDrawing:
    """What the importer found.

    Attributes:
        grid: (rows, cols) uint8, 1 = occupied; ``cells`` on the long side.
        sheet: (4, 2) corners (x, y) of the sheet in the photo, clockwise from the top left.
        sheet_found: whether a sheet stood out from its background (else the whole image), or
            was given.
        rectified: the sheet, rectified, RGB (the image itself where no sheet stood out).
        ink: the drawing's ink on the rectified sheet (bool).
        crop: (x0, y0, x1, y1) of the drawing on ``rectified`` [px].
        marks: the cell (row, col) of each coloured mark found (``goal`` red, ``start`` green),
            or given.
        stroke_width: the strokes' median width [px of the rectified sheet].
        threshold: the covered fraction above which a cell is occupied.
        openings: the openings in the outer wall (doorways to the outside) closed to tell the
            outside from the rooms.
        warnings: what makes the result implausible, one line each.
        stages: each stage's mask on the rectified sheet, for the preview: ``dark`` (all that
            is darker than the threshold), ``rules`` (a paper's printed lines left out),
            ``marks`` (the marks' pixels), ``refused`` (mark-coloured shapes in the ink's own
            colour), ``filled`` (the drawing, hatches closed) and ``outside``.
        ink_threshold: the ink's threshold used (a share of the paper's brightness).
        refused_marks: how many mark-coloured shapes were refused as the drawing's own colour.
        inside_occupied: the occupied share of the grid's cells inside its outer walls.
    """

    grid: np.ndarray
    sheet: np.ndarray
    sheet_found: bool
    rectified: np.ndarray
    ink: np.ndarray
    crop: tuple[int, int, int, int]
    marks: dict[str, tuple[int, int]] = field(default_factory=dict)
    stroke_width: float = 0.0
    threshold: float = 0.5
    openings: int = 0
    warnings: list[str] = field(default_factory=list)
    stages: dict[str, np.ndarray] = field(default_factory=dict)
    ink_threshold: float = 0.0
    refused_marks: int = 0
    inside_occupied: float = 0.0


def read_image(path: str | Path) -> np.ndarray:
    """A photo or scan of a drawing as (H, W, 3) uint8 RGB.

    Raises:
        CmnError: missing, not an image, or of an unsupported format.
    """
    from cmn_taichi.files import read_rgb

    path = Path(path)
    if path.is_file() and path.suffix.lower() not in IMAGE_SUFFIXES:
        raise CmnError(f"unsupported image format {path.suffix!r}; use {', '.join(IMAGE_SUFFIXES)}")
    return read_rgb(path)


def import_drawing(
    image: np.ndarray, cells: int = 40, corrections: Corrections = Corrections()
) -> ImportedDrawing:
    """The occupancy grid of the drawing in ``image`` (H, W, 3) uint8 RGB, ``cells`` cells on
    its long side, read as the module describes, with the user's ``corrections``.

    Raises:
        CmnError: no drawing on the sheet (no ink, ink that is specks rather than strokes, or
            strokes that enclose almost no rooms), an outer boundary left open, no free cell,
            or a correction that does not fit the photo.
    """
    if not MIN_CELLS <= cells <= MAX_CELLS:
        raise CmnError(f"cells must be {MIN_CELLS} to {MAX_CELLS}, got {cells}")
    if corrections.sheet is not None:
        corners, found = _given_sheet(corrections.sheet, image.shape), True
    else:
        corners, found = find_sheet(image)
    sheet, warp = rectify(image, corners) if found else (image, np.eye(3))
    dark, level = _ink(sheet, corrections.ink_threshold)
    if corrections.marks:
        hsv = cv2.cvtColor(sheet, cv2.COLOR_RGB2HSV)
        marks_px, mark_pixels, refused = _marks(hsv, _ink_hue(hsv, dark))
    else:
        marks_px, mark_pixels, refused = {}, np.zeros(dark.shape, bool), np.zeros(dark.shape, bool)
    rims = cv2.dilate(mark_pixels.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    ink = _without_rules(dark & ~rims)
    width = corrections.stroke_width or _stroke_width(ink)
    (x0, y0, x1, y1), kept = _drawing_box(ink, width, cells, corrections.crop)
    drawing = (ink & kept)[y0:y1, x0:x1]  # the grid spans the drawing, edge to edge
    if not drawing.any():
        raise CmnError("no drawing found on the sheet: no dark strokes or shapes")
    cell = max(drawing.shape) / cells
    filled = _hatches_filled(drawing, width, cell)
    _check_strokes(filled, width)
    outside, openings = _outside(filled)
    rooms = _rooms_share(~filled & ~outside, cell)
    if rooms < MIN_ROOMS:
        raise CmnError(
            f"no drawing found on the sheet: its ink encloses rooms of {100 * rooms:.0f}% of its "
            f"area, where a house plan's cover at least {100 * MIN_ROOMS:.0f}% (blots or noise?)"
        )
    occupied = filled | outside
    shape = (
        max(int(round(drawing.shape[0] / cell)), 1),
        max(int(round(drawing.shape[1] / cell)), 1),
    )
    covered = cv2.resize(occupied.astype(np.float32), shape[::-1], interpolation=cv2.INTER_AREA)
    threshold = occupancy_threshold(width, cell)
    grid = (covered > threshold).astype(np.uint8)
    if not (grid == 0).any():
        raise CmnError(
            "the drawing has no free cell: is it a closed outline on light paper, with the "
            "rooms left blank?"
        )
    given = {
        name: _on_sheet(warp, point, name)
        for name, point in (("goal", corrections.goal), ("start", corrections.start))
        if point is not None
    }
    for name, (mx, my) in given.items():
        if not (x0 <= mx < x1 and y0 <= my < y1):
            raise CmnError(f"the {name} given lies outside the drawing: check the preview")
    marks = _in_cells({**marks_px, **given}, (x0, y0, x1, y1), shape)
    outside_share = cv2.resize(
        outside.astype(np.float32), shape[::-1], interpolation=cv2.INTER_AREA
    )
    outside_cells = outside_share > 0.5
    inside = float(grid[~outside_cells].mean()) if (~outside_cells).any() else 1.0
    refused_count = cv2.connectedComponents(refused.astype(np.uint8))[0] - 1
    stages = {
        "dark": dark,
        "rules": dark & ~rims & ~ink,
        "marks": mark_pixels,
        "refused": refused,
        "filled": _placed(filled, sheet.shape, x0, y0),
        "outside": _placed(outside, sheet.shape, x0, y0),
    }
    return ImportedDrawing(
        grid,
        corners,
        found,
        sheet,
        _placed(drawing, sheet.shape, x0, y0),
        (x0, y0, x1, y1),
        marks,
        width,
        threshold,
        openings,
        _implausible(grid, inside, refused_count),
        stages,
        level,
        refused_count,
        inside,
    )


def _in_cells(
    points: dict[str, tuple[float, float]], crop: tuple[int, int, int, int], shape: tuple[int, int]
) -> dict[str, tuple[int, int]]:
    """The cell (row, col) of each point (x, y) of the sheet, on a grid of ``shape`` over
    ``crop`` (x0, y0, x1, y1); a point beyond the crop in its nearest edge cell."""
    x0, y0, x1, y1 = crop
    cells = {}
    for name, (x, y) in points.items():
        row = int(np.clip((y - y0) * shape[0] / (y1 - y0), 0, shape[0] - 1))
        col = int(np.clip((x - x0) * shape[1] / (x1 - x0), 0, shape[1] - 1))
        cells[name] = (row, col)
    return cells


def _rooms_share(enclosed: np.ndarray, cell: float) -> float:
    """The share of the drawing that its ``enclosed`` paper covers in rooms: pieces of a cell
    of ``cell`` px or more (the pores of noise or texture thresholded are no rooms)."""
    count, _, stats, _ = cv2.connectedComponentsWithStats(enclosed.astype(np.uint8), connectivity=4)
    areas = stats[1:, cv2.CC_STAT_AREA]
    return float(areas[areas >= cell * cell].sum() / enclosed.size)


def _placed(mask: np.ndarray, shape: tuple[int, ...], x0: int, y0: int) -> np.ndarray:
    """``mask`` of the crop at (``x0``, ``y0``) on a sheet of ``shape``, the rest False."""
    out = np.zeros(shape[:2], bool)
    out[y0 : y0 + mask.shape[0], x0 : x0 + mask.shape[1]] = mask
    return out


def _given_sheet(points, shape: tuple[int, ...]) -> np.ndarray:
    """A user's four corners of the sheet (x, y) [px], clockwise from the top left.

    Raises:
        CmnError: not four points, a point outside the photo, or a sheet of no area.
    """
    corners = np.asarray(points, np.float32)
    h, w = shape[:2]
    if corners.shape != (4, 2):
        raise CmnError("the sheet is its four corners: X0,Y0,X1,Y1,X2,Y2,X3,Y3 in the photo's px")
    if (corners < 0).any() or (corners[:, 0] > w - 1).any() or (corners[:, 1] > h - 1).any():
        raise CmnError(f"a corner of the sheet given lies outside the photo ({w} x {h} px)")
    ordered = _clockwise(corners)
    if cv2.contourArea(ordered) < 0.01 * h * w:
        raise CmnError("the sheet given has (almost) no area: check its corners")
    return ordered


def _on_sheet(warp: np.ndarray, point: tuple[float, float], name: str) -> tuple[float, float]:
    """A point (x, y) of the photo [px] on the rectified sheet (through ``warp``)."""
    x, y, z = warp @ np.array([point[0], point[1], 1.0])
    if z <= 0:
        raise CmnError(f"the {name} given does not lie on the sheet")
    return float(x / z), float(y / z)


def _drawing_box(
    ink: np.ndarray, width: float, cells: int, crop: tuple[int, int, int, int] | None
) -> tuple[tuple[int, int, int, int], np.ndarray]:
    """The drawing's box (x0, y0, x1, y1) on the sheet, and what of the sheet is the drawing
    (bool): the user's ``crop`` and all in it; else the drawing's ink (:func:`_drawing_only`),
    its hatches closed at the scale of a cell of the whole sheet (the drawing's cells are no
    larger), and its box.

    Raises:
        CmnError: a crop outside the sheet or of no area, or no ink.
    """
    h, w = ink.shape
    if crop is not None:
        x0, y0, x1, y1 = (int(v) for v in crop)
        if not (0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h):
            raise CmnError(
                f"the crop {x0},{y0},{x1},{y1} does not lie on the rectified sheet ({w} x {h} "
                "px, as the preview shows it)"
            )
        return (x0, y0, x1, y1), np.ones(ink.shape, bool)
    joined = _hatches_filled(ink, width, max(h, w) / cells)
    drawing = _drawing_only(_without_specks(joined, width), width)
    if not (drawing & ink).any():
        raise CmnError("no drawing found on the sheet: no dark strokes or shapes")
    ys, xs = np.nonzero(drawing & ink)
    return (int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1), drawing


def occupancy_threshold(stroke: float, cell: float) -> float:
    """The covered share of a cell ``cell`` px wide above which it is occupied, for strokes
    ``stroke`` px wide: half of what a stroke crossing it covers, within [0.05, 0.5], so that
    thin pen lines keep every wall they draw while a door gap of a cell stays open."""
    return float(np.clip(0.5 * stroke / cell, 0.05, 0.5))


PLAUSIBLE_FREE = (0.15, 0.9)  # the free share of a house plan's bounding box


INSIDE_OCCUPIED = 0.75  # the most of a plan's cells inside its outer walls that are occupied


def _implausible(grid: np.ndarray, inside: float, refused: int) -> list[str]:
    """What is implausible about an imported grid: a house plan's rooms cover 15-90 % of its
    bounding box (walls and the outside of its notches the rest), and walls and furniture
    leave most of what lies inside its outer walls free (the generated drawings of every style
    at most 63 % occupied, thick outer bands included); and ``refused`` shapes coloured like a
    mark but in the drawing's own colour."""
    warnings = []
    free = float(np.mean(grid == 0))
    low, high = PLAUSIBLE_FREE
    if not low <= free <= high:
        what = "little" if free < low else "much"
        warnings.append(
            f"the grid is {100 * free:.0f}% free, {what} for a house plan ({100 * low:.0f}-"
            f"{100 * high:.0f}% of its box is usual): check the preview"
        )
    if inside > INSIDE_OCCUPIED:
        warnings.append(
            f"inside its outer walls the grid is {100 * inside:.0f}% occupied, where a plan's "
            f"walls and furniture leave most of it free: walls read too thick or rooms filled? "
            "check the preview (--stroke-width, --ink-threshold)"
        )
    if refused:
        warnings.append(
            f"{refused} red or green shape(s) in the drawing's own colour taken for ink, not "
            "marks: give --goal or --start where one was a mark"
        )
    return warnings


def find_sheet(image: np.ndarray) -> tuple[np.ndarray, bool]:
    """The corners (4, 2) (x, y) of the sheet of paper in ``image``, clockwise from the top left,
    and whether one stood out from its background (else the image's own corners)."""
    h, w = image.shape[:2]
    whole = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], np.float32)
    scale = 600.0 / max(h, w)
    small = cv2.resize(image, (max(int(w * scale), 1), max(int(h * scale), 1)))
    # paper is bright and colourless, and stays colourless in the shade, unlike a table
    hsv = cv2.cvtColor(small, cv2.COLOR_RGB2HSV).astype(np.int16)
    paper = np.clip(hsv[..., 2] - hsv[..., 1], 0, 255).astype(np.uint8)
    paper = cv2.GaussianBlur(paper, (5, 5), 0)
    _, bright = cv2.threshold(paper, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (15, 15))
    bright = cv2.morphologyEx(bright, cv2.MORPH_CLOSE, kernel)  # strokes do not cut the sheet
    bright = cv2.morphologyEx(bright, cv2.MORPH_OPEN, kernel)  # nor bright grain join it
    contours, _ = cv2.findContours(bright, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return whole, False
    largest = max(contours, key=cv2.contourArea)
    area = cv2.contourArea(largest) / (small.shape[0] * small.shape[1])
    if not 0.15 <= area <= 0.97:  # nothing stands out, or the sheet fills the photo
        return whole, False
    hull = cv2.convexHull(largest)
    quad = cv2.approxPolyDP(hull, 0.02 * cv2.arcLength(hull, True), True).reshape(-1, 2)
    if len(quad) != 4:
        quad = cv2.boxPoints(cv2.minAreaRect(hull))
    # a box around the sheet may reach past the photo's edge, where no corner can be refined
    corners = np.clip(
        _clockwise(quad.astype(np.float32) / scale), 0, np.array([w - 1, h - 1], np.float32)
    )
    # refined on the full photo: the proportions rest on where the corners are
    full = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
    window = max(int(round(3 / scale)), 5)
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.01)
    refined = cv2.cornerSubPix(
        full, corners.reshape(-1, 1, 2).copy(), (window, window), (-1, -1), criteria
    )
    return refined.reshape(4, 2), True


def _clockwise(points: np.ndarray) -> np.ndarray:
    """Four (x, y) points ordered top left, top right, bottom right, bottom left."""
    centre = points.mean(axis=0)
    angles = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
    ordered = points[np.argsort(angles)]  # clockwise on the image (y down), from the left
    start = int(np.argmin(ordered.sum(axis=1)))  # the top left has the least x + y
    return np.roll(ordered, -start, axis=0)


def sheet_aspect(
    corners: np.ndarray, image_size: tuple[int, int], focal: float = PHONE_FOCAL
) -> float:
    """Width over height of the rectangle seen as the quadrilateral ``corners`` (clockwise from
    the top left) by a pinhole camera with square pixels, centred in an image of ``image_size``
    (w, h), of ``focal`` image long sides of focal length (Zhang and He's whiteboard
    rectification, 2007, with the focal length known: their estimate of it is ill-conditioned
    wherever the sheet is seen nearly square-on along one axis, as photos of a sheet mostly
    are)."""
    tl, tr, br, bl = (np.append(c, 1.0) for c in np.asarray(corners, float))
    m1, m2, m3, m4 = tl, tr, bl, br
    k2 = np.dot(np.cross(m1, m4), m3) / np.dot(np.cross(m2, m4), m3)
    k3 = np.dot(np.cross(m1, m4), m2) / np.dot(np.cross(m3, m4), m2)
    n2, n3 = k2 * m2 - m1, k3 * m3 - m1
    f = focal * max(image_size)
    inverse = np.linalg.inv(
        np.array([[f, 0, image_size[0] / 2], [0, f, image_size[1] / 2], [0, 0, 1]])
    )
    b = inverse.T @ inverse
    return float(np.sqrt((n2 @ b @ n2) / (n3 @ b @ n3)))


def rectify(
    image: np.ndarray, corners: np.ndarray, inset: float = 0.015
) -> tuple[np.ndarray, np.ndarray]:
    """The sheet with ``corners`` warped to a rectangle of its own proportions (as a camera saw
    it, :func:`sheet_aspect`), its edges (``inset`` of each side, where the paper's rim and
    shadow lie) cut off; and the warp (3, 3) of the photo's pixels onto it."""
    tl, tr, br, bl = corners
    long_side = int(
        round(max(np.linalg.norm(c - d) for c, d in ((tr, tl), (br, bl), (bl, tl), (br, tr))))
    )
    aspect = sheet_aspect(corners, (image.shape[1], image.shape[0]))
    if aspect >= 1:
        width, height = long_side, max(int(round(long_side / aspect)), 1)
    else:
        width, height = max(int(round(long_side * aspect)), 1), long_side
    target = np.array([[0, 0], [width - 1, 0], [width - 1, height - 1], [0, height - 1]])
    warp = cv2.getPerspectiveTransform(corners.astype(np.float32), target.astype(np.float32))
    sheet = cv2.warpPerspective(image, warp, (width, height), flags=cv2.INTER_LINEAR)
    dx, dy = int(width * inset), int(height * inset)
    shift = np.array([[1, 0, -dx], [0, 1, -dy], [0, 0, 1]], float)
    return sheet[dy : height - dy, dx : width - dx], shift @ warp


def _marks(
    hsv: np.ndarray, ink_hue: float | None
) -> tuple[dict[str, tuple[float, float]], np.ndarray, np.ndarray]:
    """The centre (x, y) of the largest red (goal) and green (start) mark, where there is one;
    the pixels of every mark; and those of the shapes refused as marks for being of the
    drawing's own colour. A mark is a colour both saturated and clearly red or green (within
    :data:`MARK_HUE` degrees of either), bright, and compact: a dot, a cross or a small circle
    (:func:`_compact`), at least 1/5000 of the sheet; and unlike the drawing's ink, whose hue
    is ``ink_hue`` (degrees; None: a colourless pen): :data:`INK_HUE` degrees from it or more.
    A long coloured line (a notebook's margin, a table's rim) is no mark, nor is a dark marker
    of another hue (purple, brown), nor a shape filled with the drawing's own marker that a
    warm light turned red. ``hsv``: the rectified sheet in OpenCV's HSV."""
    hue, saturation, value = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    strong = (saturation > 110) & (value > 110)
    half = MARK_HUE // 2  # OpenCV's hue runs 0-180, two degrees a step
    masks = {
        "goal": strong & ((hue <= half) | (hue >= 180 - half)),
        "start": strong & (np.abs(hue.astype(np.int16) - 60) <= half),
    }
    long_side = max(hsv.shape[:2])
    marks, pixels = {}, np.zeros(hsv.shape[:2], bool)
    refused = np.zeros(hsv.shape[:2], bool)
    for name, mask in masks.items():
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
        compact = [k for k in range(1, count) if _compact(stats[k], long_side)]
        large = [k for k in compact if stats[k, cv2.CC_STAT_AREA] >= 2e-4 * mask.size]
        if ink_hue is not None:
            own = [k for k in large if _hue_gap(_mean_hue(hue[labels == k]), ink_hue) < INK_HUE]
            refused |= np.isin(labels, own)
            large = [k for k in large if k not in own]
            compact = [k for k in compact if k not in own]
        if not large:
            continue
        best = max(large, key=lambda k: stats[k, cv2.CC_STAT_AREA])
        marks[name] = (float(centroids[best][0]), float(centroids[best][1]))
        pixels |= np.isin(labels, compact)  # the mark, and specks of its colour
    return marks, pixels, refused


def _mean_hue(hue: np.ndarray, weights: np.ndarray | None = None) -> float:
    """The circular mean [degrees] of OpenCV hues (0-180, two degrees a step)."""
    angle = np.radians(hue.astype(np.float64) * 2)
    w = np.ones(angle.shape) if weights is None else weights
    return float(np.degrees(np.arctan2((w * np.sin(angle)).sum(), (w * np.cos(angle)).sum())) % 360)


def _hue_gap(a: float, b: float) -> float:
    """The angle between two hues [degrees]."""
    return float(abs((a - b + 180) % 360 - 180))


def _ink_hue(hsv: np.ndarray, dark: np.ndarray) -> float | None:
    """The hue [degrees] of the drawing's own ink: the mean hue of the ``dark`` pixels of
    ``hsv`` (the sheet in OpenCV's HSV), weighted by their saturation; None where the ink is
    colourless (a black or grey pen, of mean saturation under 0.15, whose hue is noise)."""
    if not dark.any():
        return None
    inked = hsv[dark]
    saturation = inked[:, 1].astype(np.float64) / 255.0
    if saturation.mean() < 0.15:
        return None
    return _mean_hue(inked[:, 0], saturation)


def _compact(stats: np.ndarray, long_side: int) -> bool:
    """Whether a component of ``stats`` (OpenCV's) is a mark's size and shape: within a tenth of
    the sheet's long side, at most three times as long as wide, and covering a tenth of its box
    or more (a cross or a ring covers less than a dot, a line along a diagonal less still)."""
    w, h, area = stats[cv2.CC_STAT_WIDTH], stats[cv2.CC_STAT_HEIGHT], stats[cv2.CC_STAT_AREA]
    return max(w, h) <= 0.1 * long_side and max(w, h) <= 3 * min(w, h) and area >= 0.1 * w * h


def _ink(sheet: np.ndarray, threshold: float | None = None) -> tuple[np.ndarray, float]:
    """Dark strokes and shapes on the rectified sheet, under uneven light: the grey image over
    the paper's brightness below ``threshold`` (None: Otsu's, within :data:`INK_THRESHOLD`);
    and the threshold."""
    grey = cv2.cvtColor(sheet, cv2.COLOR_RGB2GRAY).astype(np.float32)
    h, w = grey.shape
    scale = 128.0 / max(h, w)
    low = cv2.resize(
        grey, (max(int(w * scale), 1), max(int(h * scale), 1)), interpolation=cv2.INTER_AREA
    )
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (25, 25))
    paper = cv2.morphologyEx(low, cv2.MORPH_CLOSE, kernel)  # strokes erased: the paper's light
    paper = cv2.GaussianBlur(paper, (0, 0), 4)
    paper = cv2.resize(paper, (w, h), interpolation=cv2.INTER_CUBIC)
    ratio = np.clip(grey / np.maximum(paper, 1.0), 0.0, 1.0)
    if threshold is None:
        level, _ = cv2.threshold((ratio * 255).astype(np.uint8), 0, 255, cv2.THRESH_OTSU)
        threshold = float(np.clip(level / 255.0, *INK_THRESHOLD))
    return ratio < threshold, float(threshold)


SPECK = 0.01  # of the sheet's long side: ink spanning less is a speck, not a stroke


def _stroke_width(ink: np.ndarray) -> float:
    """The strokes' median width [px]: twice the distance to the paper along their ridges, over
    the pieces of ink that span :data:`SPECK` of the sheet or more (dust, noise and the
    leftovers of a paper's faint print, many and thin, are no strokes), with their pinholes
    filled: paper that the ink encloses in pieces smaller than a square of the strokes' width
    (where a broad marker's tip left the paper), found as the width settles."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(ink.astype(np.uint8), connectivity=8)
    span = np.maximum(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT])
    strokes = span >= SPECK * max(ink.shape)
    strokes[0] = False
    if not strokes[1:].any():
        strokes[1:] = True
    mask = strokes[labels] & ink
    if not mask.any():
        return 1.0
    count, holes, stats, _ = cv2.connectedComponentsWithStats(
        (~mask).astype(np.uint8), connectivity=4
    )
    areas = stats[:, cv2.CC_STAT_AREA].astype(float)
    areas[0] = np.inf  # the ink itself
    width = _ridge_width(mask)
    for _ in range(4):
        settled = _ridge_width(mask | (areas <= width * width)[holes])
        if abs(settled - width) < 0.5:
            break
        width = settled
    return width


def _ridge_width(mask: np.ndarray) -> float:
    """Twice the median distance to the paper along the ridges of ``mask``'s ink [px]."""
    distance = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)
    ridge = (distance >= cv2.dilate(distance, np.ones((3, 3), np.uint8))) & mask
    return float(max(2.0 * np.median(distance[ridge]), 1.0))


RULE_SHARE = 0.05  # a printed line's row (or column) holds thin ink along this share of it or more
RULES = 3  # ... and comes with at least two more, evenly spaced
MARGIN_LINE = 2 / 3  # a single line down the sheet at least this long is a margin line
RULE_WIDTH = 0.0025  # of the sheet's long side: the widest a printed line is across (0.75 mm
# of an A4 page's 297; ruled and grid lines are printed 0.1-0.4 mm wide, a pen's stroke wider)


def _without_rules(ink: np.ndarray) -> np.ndarray:
    """``ink`` without a paper's printed lines, where they were dark enough to be taken for
    ink: thin (:data:`RULE_WIDTH` of the sheet across at most), along rows or columns that
    hold such thin ink over :data:`RULE_SHARE` of their length or more (a line whole, or
    broken where it is faint), and regular: at least :data:`RULES` of them, evenly spaced (a
    notebook's rules across, a squared paper's grid both ways); or, down the sheet, a single
    margin line :data:`MARGIN_LINE` of it long. Strokes that cross them keep their pixels
    there."""
    h, w = ink.shape
    thin = max(int(round(RULE_WIDTH * max(h, w))), 2)
    rules = np.zeros(ink.shape, bool)
    ruled = []
    for axis in (0, 1):  # lines across (rows), lines down (columns)
        fine = ink & ~_opened(ink, (thin + 1, 1) if axis == 0 else (1, thin + 1))
        length = w if axis == 0 else h
        profile = fine.sum(axis=1 - axis)  # thin ink along each row (column)
        lines = _runs(profile >= RULE_SHARE * length)
        on = _on_a_lattice(lines, thin)
        if not on and axis == 1:  # a margin line alone
            on = [(a, b) for a, b in lines if profile[a:b].max() >= MARGIN_LINE * length]
        flags = np.zeros(h if axis == 0 else w, bool)
        for a, b in on:  # and a line's width either side, where a faint edge flickers
            flags[max(a - thin, 0) : b + thin] = True
        ruled.append(flags)
        rules |= fine & (flags[:, None] if axis == 0 else flags[None, :])
    # where lines cross, each is wide across: what no square of a line's width fits in there
    crossings = ruled[0][:, None] & ruled[1][None, :]
    rules |= crossings & ink & ~_opened(ink, (thin + 1, thin + 1))
    return ink & ~rules


def _opened(mask: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``mask`` opened by a rectangle ``size`` (rows, cols): what a rectangle of that size fits
    in. (OpenCV's opening shifts by a pixel where a size is even: its erosion and dilation
    share one anchor, where the dilation's must be the erosion's mirrored; and it takes the
    sheet to go on in ink beyond its edge.)"""
    kernel = np.ones(size, np.uint8)
    anchor = (size[1] // 2, size[0] // 2)
    border = cv2.BORDER_CONSTANT  # no ink beyond the sheet
    eroded = cv2.erode(
        mask.astype(np.uint8), kernel, anchor=anchor, borderType=border, borderValue=0
    )
    mirrored = (size[1] - 1 - anchor[0], size[0] - 1 - anchor[1])
    return cv2.dilate(eroded, kernel, anchor=mirrored, borderType=border, borderValue=0) > 0


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """The runs [start, end) of True in ``flags``."""
    edges = np.diff(np.concatenate([[0], flags.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1).tolist(), np.flatnonzero(edges == -1).tolist()
    return list(zip(starts, ends, strict=True))


def _on_a_lattice(lines: list[tuple[int, int]], thin: int) -> list[tuple[int, int]]:
    """Those of ``lines`` (runs of rows or columns) that lie on a lattice of the spacing most
    pairs of them keep (within a pixel; the least such, not a multiple of it), four line
    widths or more (a printed lattice, not a hatch), within a tenth of it or 2 px, its phase
    the one most of them share, where at least :data:`RULES` do; else none."""
    narrow = [(a, b) for a, b in lines if b - a <= thin + 2]
    if len(narrow) < RULES:
        return []
    starts = np.array([a for a, _ in narrow])
    gaps = (starts[None, :] - starts[:, None]).ravel()
    exact = np.bincount(gaps[gaps > 0])
    votes = np.convolve(exact, np.ones(3, int), "same")  # within a pixel
    low = 4 * thin
    if len(votes) <= low or votes[low:].max() < RULES - 1:
        return []
    strong = np.flatnonzero(votes[low:] >= 0.8 * votes[low:].max()) + low
    first = strong[: int(np.argmax(np.diff(np.append(strong, strong[-1] + 2)) > 1)) + 1]
    spacing = float(first[np.argmax(exact[first])])  # the peak of the least strong spacing
    tolerance = max(2.0, 0.1 * spacing)

    def on(reference: int) -> np.ndarray:
        phase = (starts - reference) % spacing
        return np.minimum(phase, spacing - phase) <= tolerance

    best = max(starts.tolist(), key=lambda reference: int(on(reference).sum()))
    ruled = [line for line, near in zip(narrow, on(best), strict=True) if near]
    return ruled if len(ruled) >= RULES else []


RIM = 0.03  # of the sheet's short side: the band along its edge where a rim or the table shows


def _without_specks(ink: np.ndarray, width: float) -> np.ndarray:
    """``ink`` without components smaller than three square stroke widths (dust, noise), nor
    those that touch the sheet's edge and lie mostly within :data:`RIM` of it (the table, or
    the sheet's rim or shadow, where the sheet found was a little too large); a drawing that
    runs off the photo's edge, most of it far from the edge, is kept."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(ink.astype(np.uint8), connectivity=8)
    keep = np.zeros(count, bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= max(3.0 * width * width, 12)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    edge = edge[edge > 0]
    if edge.size:
        h, w = ink.shape
        band = max(int(RIM * min(h, w)), 1)
        rim = np.ones(ink.shape, bool)
        rim[band : h - band, band : w - band] = False
        by_rim = np.bincount(labels[rim], minlength=count)
        keep[edge] &= by_rim[edge] <= 0.5 * stats[edge, cv2.CC_STAT_AREA]
    return keep[labels]


def _drawing_only(ink: np.ndarray, width: float) -> np.ndarray:
    """The ink of the drawing alone, without what lies beside it on the sheet: a notebook's
    punched holes (round, filled, by an edge: :func:`_is_hole`), its printed header, a note in
    the margin. The drawing grows from its largest piece of ink: a piece joins where its box
    comes within a door's width (a tenth of the drawing's long side) of the drawing's box, as
    the pieces of an outer wall broken by doorways do, and it is a stroke (at least two stroke
    widths long) or overlaps the box (furniture, labels)."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(ink.astype(np.uint8), connectivity=8)
    if count < 2:
        return ink
    pieces = [k for k in range(1, count) if not _is_hole(stats[k], ink.shape)]
    if not pieces:
        return np.zeros_like(ink)
    first = max(pieces, key=lambda k: stats[k, cv2.CC_STAT_AREA])
    x, y, w, h = (int(stats[first, i]) for i in range(4))
    box = [x, y, x + w, y + h]
    kept, grown = {first}, True
    while grown:
        grown = False
        reach = 0.1 * max(box[2] - box[0], box[3] - box[1])
        for k in pieces:
            if k in kept:
                continue
            x, y, w, h = (int(stats[k, i]) for i in range(4))
            overlaps = x < box[2] and x + w > box[0] and y < box[3] and y + h > box[1]
            near = (
                x <= box[2] + reach
                and x + w >= box[0] - reach
                and y <= box[3] + reach
                and y + h >= box[1] - reach
            )
            if overlaps or (near and max(w, h) >= 2 * width):
                kept.add(k)
                box = [min(box[0], x), min(box[1], y), max(box[2], x + w), max(box[3], y + h)]
                grown = True
    keep = np.zeros(count, bool)
    keep[list(kept)] = True
    return keep[labels]


def _is_hole(stats: np.ndarray, shape: tuple[int, ...]) -> bool:
    """Whether a piece of ink of ``stats`` (OpenCV's) is a notebook's punched hole: a round,
    filled disc of 2-8 % of the sheet's short side (ISO 838's 6 mm on A4 is 2.9 %), within a
    tenth of it from an edge."""
    x, y, w, h, area = (int(stats[i]) for i in range(5))
    short = min(shape[:2])
    round_ = max(w, h) <= 1.3 * min(w, h) and area >= 0.7 * np.pi / 4 * w * h
    sized = 0.02 * short <= max(w, h) <= 0.08 * short
    cx, cy = x + w / 2, y + h / 2
    by_edge = min(cx, cy, shape[1] - cx, shape[0] - cy) <= 0.1 * short
    return round_ and sized and by_edge


def _check_strokes(ink: np.ndarray, width: float) -> None:
    """Refuse ink that is not strokes of ``width`` [px]. A hand's lines run on and meet, and a
    wall is a line many times longer than wide: a drawing is a few pieces of ink (walls,
    furniture, a label), its longest spanning the house, while noise or a textured surface
    thresholded is thousands of specks, or the few of them left once specks are dropped.

    Raises:
        CmnError: the :data:`STROKE_PIECES` largest pieces hold under :data:`MIN_STROKE_SHARE`
            of the ink, or the longest piece spans under :data:`MIN_STROKE_LENGTH` widths.
    """
    count, _, stats, _ = cv2.connectedComponentsWithStats(ink.astype(np.uint8), connectivity=8)
    areas = np.sort(stats[1:, cv2.CC_STAT_AREA])[::-1]
    share = float(areas[:STROKE_PIECES].sum() / areas.sum())
    if share < MIN_STROKE_SHARE:
        raise CmnError(
            f"no drawing found on the sheet: its ink is {count - 1:,} specks, not strokes (the "
            f"{STROKE_PIECES} largest hold {100 * share:.0f}% of it; noise or texture?)"
        )
    longest = int(np.max(stats[1:, [cv2.CC_STAT_WIDTH, cv2.CC_STAT_HEIGHT]]))
    if longest < MIN_STROKE_LENGTH * width:
        raise CmnError(
            f"no drawing found on the sheet: its longest stroke spans {longest} px, under "
            f"{MIN_STROKE_LENGTH} stroke widths ({width:.0f} px): specks or blots, not lines"
        )


DOOR_SHARES = (24, 20, 16, 14, 12, 10, 9, 8, 7, 6)
"""The closings tried before the outside's fill, narrowest first, as parts of the drawing's long
side: a door (0.8-1 m) is a sixteenth to a sixth of a house of 5-15 m; steps this fine seal a
room behind its doorway before a closing is wide enough to fill the room itself."""
RING = np.ones((3, 3), np.uint8)  # a pixel's neighbours


HATCH_GAP = 1.5  # stroke widths: paper between strokes no wider than this is a hatch's ...
HATCH_CELLS = 0.8  # ... and no wider than this share of a cell, which a door far exceeds


def _hatches_filled(drawing: np.ndarray, width: float, cell: float) -> np.ndarray:
    """The drawing with its hatched shapes filled: furniture drawn as parallel marker strokes
    with paper between them (a few mm, about a stroke's width) is furniture throughout. A
    closing fills gaps of up to :data:`HATCH_GAP` stroke widths and :data:`HATCH_CELLS` of a
    cell of ``cell`` px: a door (a cell or more) stays open."""
    return _closing(drawing, max(int(round(min(HATCH_GAP * width, HATCH_CELLS * cell))), 1) | 1)


def _outside(drawing: np.ndarray) -> tuple[np.ndarray, int]:
    """The paper outside the drawn outer boundary: what is reached from beyond the drawing's
    edge without crossing ink; and how many openings in the outer wall were closed to find it.

    Doorways or gaps in the outer wall let the fill into the rooms. So gaps of up to a door's
    width are closed, for the fill only (the rooms keep their doors), narrowest first
    (:data:`DOOR_SHARES`; by a disc, and along the rows and columns: :func:`_bridged`). What a
    closing seals off from the outside is a room behind a doorway (or an inner door) where it
    holds paper the closing did not fill (a square of half the closing's width or more: no
    pocket between specks), and is kept inside from then on; what the closing fills whole (a
    recess of the outside, a notch narrower than the closing) stays outside. So a wider
    closing never takes a room that a narrower one found, nor fills it. The openings are
    counted where the outside then touches the rooms.

    Raises:
        CmnError: the outer boundary stays open even at a door's widest.
    """
    free = ~drawing
    outside = _reached_from_border(drawing) & free
    sizes = [max(int(max(drawing.shape) / part), 3) for part in DOOR_SHARES]
    for size, disc in zip(sizes, _closings(drawing, sizes), strict=True):
        closed = disc | _bridged(drawing, size)
        reached = _reached_from_border(closed) & free
        sealed = outside & ~reached
        if not sealed.any():
            continue
        count, labels = cv2.connectedComponents(sealed.astype(np.uint8), connectivity=8)
        unfilled = np.bincount(labels[sealed & ~closed], minlength=count)
        rooms = np.flatnonzero(unfilled[1:] >= size * size / 4) + 1  # a room, not a pocket
        outside &= ~np.isin(labels, rooms)
    if free.sum() - outside.sum() <= 0.05 * free.sum():
        raise CmnError(
            "the drawing's outer boundary is open: draw the outer walls as one closed line "
            "(gaps in it wider than a door let the outside in)"
        )
    return outside, _openings(outside, free & ~outside, max(int(max(drawing.shape) / 24), 3))


def _openings(outside: np.ndarray, inside: np.ndarray, merge: int) -> int:
    """How many openings join the ``outside`` paper to the ``inside``: the places where they
    touch (a doorway's pieces within ``merge`` px are one)."""
    beyond = np.pad(outside, 1, constant_values=True)  # beyond the drawing's edge is outside
    touching = cv2.dilate(beyond.astype(np.uint8), RING)[1:-1, 1:-1].astype(bool) & inside
    near = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (merge | 1, merge | 1))
    joined = cv2.dilate(touching.astype(np.uint8), near)
    return cv2.connectedComponents(joined, connectivity=8)[0] - 1


def _bridged(mask: np.ndarray, size: int) -> np.ndarray:
    """``mask`` with its gaps along the rows and along the columns narrower than ``size`` px
    filled: a doorway in a thin wall of a plan, whose walls run along the sheet's axes once
    it is rectified (a disc's closing narrows such a gap but leaves it open)."""
    rows = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((1, size), np.uint8))
    columns = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((size, 1), np.uint8))
    return (rows > 0) | (columns > 0)


def _closing(mask: np.ndarray, size: int) -> np.ndarray:
    """``mask`` closed by a disc ``size`` px across: gaps narrower than it filled."""
    return next(_closings(mask, [size]))


def _closings(mask: np.ndarray, sizes: list[int]) -> Iterator[np.ndarray]:
    """``mask`` closed by a disc of each of ``sizes`` px across (the pixels within half of it,
    less half a pixel, of a centre), in turn: grown by the disc, where the distance to ``mask``
    is within its radius, then shrunk by it, where the distance to what did not grow is beyond
    it (exact Euclidean distances; beyond the image is far from everything, as it is to
    OpenCV's closing). The distance to ``mask`` is taken once, and each closing costs the same
    whatever its disc: a door's closing on a photo takes a disc of 100-300 px."""
    empty = (np.asarray(mask) == 0).astype(np.uint8)
    far = cv2.distanceTransform(empty, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    for size in sizes:
        radius = (size - 1) / 2
        grown = (far <= radius).astype(np.uint8)
        yield cv2.distanceTransform(grown, cv2.DIST_L2, cv2.DIST_MASK_PRECISE) > radius


def _reached_from_border(walls: np.ndarray) -> np.ndarray:
    """The paper that a path from beyond the drawing's edge reaches without crossing
    ``walls``."""
    padded = np.pad(~walls, 1, constant_values=True).astype(np.uint8)
    _, labels = cv2.connectedComponents(padded, connectivity=4)
    return (labels == labels[0, 0])[1:-1, 1:-1]

"""Hand-drawn maps: a photo or scan of a drawing (dark strokes or filled shapes on light paper)
turned into a binary occupancy grid, as CMN takes it for Task HD.

The steps, each robust to what a phone photo of a sheet on a table brings:

1. **the sheet**: the largest bright, colourless four-sided region (Otsu's threshold on
   brightness less saturation, which the shade changes little) is the paper, rectified by a
   perspective warp; where none stands out (a scan, or a photo filled by
   the sheet), the whole image;
2. **uneven light**: the grey image is divided by the paper's own brightness, estimated at low
   resolution by a morphological closing wide enough to erase strokes and drawn furniture;
3. **ink**: what is much darker than the paper around it, strokes and fills in any dark colour
   (Otsu's threshold on that ratio, kept within [0.5, 0.85]); marks (a red goal, a green start)
   are colours saturated, clearly red or green and compact (a dot, a cross, a small circle),
   and are not ink, nor are a notebook's printed lines (thin, straight, long, evenly spaced)
   where they are dark enough to pass; specks (components of under three square stroke
   widths) are dropped, as is what lies beside the drawing (a notebook's punched holes and
   printed header), which grows from its largest piece of ink;
4. **outside**: the drawing is cropped to its ink, and the paper reached from beyond the
   crop's edge without crossing ink, outside the drawn outer boundary, is occupied (the authors
   flood-fill from the image corner); doorways in the outer wall, up to a door's width, are
   closed for that fill first, and counted;
5. **a drawing, not noise**: a map is a few strokes that enclose rooms. It is no drawing where
   its ink is many small pieces (the ten largest hold under half of it: noise, grain, texture),
   where its longest piece spans under twelve stroke widths (specks: those of the generated
   houses' drawings span 76-121, of the tests' hand-made ones 16 and more, the specks left of
   noise 4-8), or where it encloses rooms of under a fifth of its area (a house's rooms are
   most of its plan: the drawings of the 45 generated houses, scanned or photographed,
   enclose 47 % or more, noise that gets this far 15 % at most);
6. **cells**: hatched shapes are filled (gaps of a hatch closed), and the crop is resampled to
   ``cells`` on its long side; a cell is occupied when ink or outside covers more than half of
   what a stroke crossing it would cover (half the stroke width over the cell size, within
   [0.05, 0.5]), so that thin pen lines keep every wall they draw while a door gap of a cell
   stays open; a grid under 15 % or over 90 % free, which no house plan gives, is said.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from cmn_taichi.errors import CmnError

IMPORTER_VERSION = 2
"""Raised whenever the importer reads a drawing otherwise, so that a Task HD run folder of an
older importer is not resumed (2: marks compact, the drawing alone, doorways closed to a door's
width, hatches filled, dark ruled lines left out: the last reads none of the generated drawings
otherwise)."""
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")
MARK_COLOURS = ("goal", "start")  # red and green marks
MIN_CELLS, MAX_CELLS = 8, 400
STROKE_PIECES, MIN_STROKE_SHARE = 10, 0.5  # the largest pieces of ink, and their least share
MIN_STROKE_LENGTH = 12  # stroke widths the longest piece of ink spans at least (a wall)
MIN_ROOMS = 0.2  # the least share of the drawing's area that its strokes enclose as rooms
PHONE_FOCAL = 0.78  # focal length over the photo's long side: a phone's main camera, 65 degrees
MARK_HUE = 20  # a mark's hue lies within this many degrees of pure red or green


@dataclass
class ImportedDrawing:
    """What the importer found.

    Attributes:
        grid: (rows, cols) uint8, 1 = occupied; ``cells`` on the long side.
        sheet: (4, 2) corners (x, y) of the sheet in the photo, clockwise from the top left.
        sheet_found: whether a sheet stood out from its background (else the whole image).
        rectified: the sheet, rectified, RGB (the image itself where no sheet stood out).
        ink: the ink on the rectified sheet (bool).
        crop: (x0, y0, x1, y1) of the drawing on ``rectified`` [px].
        marks: the cell (row, col) of each coloured mark found (``goal`` red, ``start`` green).
        stroke_width: the strokes' median width [px of the rectified sheet].
        threshold: the covered fraction above which a cell is occupied.
        openings: the openings in the outer wall (doorways to the outside) closed to tell the
            outside from the rooms.
        warnings: what makes the result implausible, one line each.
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


def import_drawing(image: np.ndarray, cells: int = 40) -> ImportedDrawing:
    """The occupancy grid of the drawing in ``image`` (H, W, 3) uint8 RGB, ``cells`` cells on
    its long side.

    Raises:
        CmnError: no drawing on the sheet (no ink, ink that is specks rather than strokes, or
            strokes that enclose almost no rooms), an outer boundary left open, or no free cell.
    """
    if not MIN_CELLS <= cells <= MAX_CELLS:
        raise CmnError(f"cells must be {MIN_CELLS} to {MAX_CELLS}, got {cells}")
    corners, found = find_sheet(image)
    sheet = rectify(image, corners) if found else image  # a scan is the sheet itself
    marks_px, mark_pixels = _marks(sheet)
    ink = _without_rules(_ink(sheet, mark_pixels))
    width = _stroke_width(ink)
    ink = _drawing_only(_without_specks(ink, width), width)
    if not ink.any():
        raise CmnError("no drawing found on the sheet: no dark strokes or shapes")
    _check_strokes(ink, width)
    ys, xs = np.nonzero(ink)
    x0, x1, y0, y1 = int(xs.min()), int(xs.max()) + 1, int(ys.min()), int(ys.max()) + 1
    drawing = ink[y0:y1, x0:x1]  # the grid spans the drawing, edge to edge
    outside, openings = _outside(drawing)
    rooms = float(np.mean(~drawing & ~outside))
    if rooms < MIN_ROOMS:
        raise CmnError(
            f"no drawing found on the sheet: its ink encloses rooms of {100 * rooms:.0f}% of its "
            f"area, where a house plan's cover at least {100 * MIN_ROOMS:.0f}% (blots or noise?)"
        )
    cell = max(drawing.shape) / cells
    occupied = _hatches_filled(drawing, width, cell) | outside
    shape = (
        max(int(round(drawing.shape[0] / cell)), 1),
        max(int(round(drawing.shape[1] / cell)), 1),
    )
    covered = cv2.resize(occupied.astype(np.float32), shape[::-1], interpolation=cv2.INTER_AREA)
    threshold = float(np.clip(0.5 * width / cell, 0.05, 0.5))
    grid = (covered > threshold).astype(np.uint8)
    if not (grid == 0).any():
        raise CmnError(
            "the drawing has no free cell: is it a closed outline on light paper, with the "
            "rooms left blank?"
        )
    scale = (shape[0] / drawing.shape[0], shape[1] / drawing.shape[1])
    marks = {}
    for name, (mx, my) in marks_px.items():
        row = int(np.clip((my - y0) * scale[0], 0, shape[0] - 1))
        col = int(np.clip((mx - x0) * scale[1], 0, shape[1] - 1))
        marks[name] = (row, col)
    return ImportedDrawing(
        grid,
        corners,
        found,
        sheet,
        ink,
        (x0, y0, x1, y1),
        marks,
        width,
        threshold,
        openings,
        _implausible(grid),
    )


PLAUSIBLE_FREE = (0.15, 0.9)  # the free share of a house plan's bounding box


def _implausible(grid: np.ndarray) -> list[str]:
    """What is implausible about an imported grid: a house plan's rooms cover 15-90 % of its
    bounding box (walls and the outside of its notches the rest)."""
    free = float(np.mean(grid == 0))
    low, high = PLAUSIBLE_FREE
    if low <= free <= high:
        return []
    what = "little" if free < low else "much"
    return [
        f"the grid is {100 * free:.0f}% free, {what} for a house plan ({100 * low:.0f}-"
        f"{100 * high:.0f}% of its box is usual): check the preview"
    ]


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


def rectify(image: np.ndarray, corners: np.ndarray, inset: float = 0.015) -> np.ndarray:
    """The sheet with ``corners`` warped to a rectangle of its own proportions (as a camera saw
    it, :func:`sheet_aspect`), its edges (``inset`` of each side, where the paper's rim and
    shadow lie) cut off."""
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
    return sheet[dy : height - dy, dx : width - dx]


def _marks(sheet: np.ndarray) -> tuple[dict[str, tuple[float, float]], np.ndarray]:
    """The centre (x, y) of the largest red (goal) and green (start) mark, where there is one,
    and the pixels of every mark. A mark is a colour both saturated and clearly red or green
    (within :data:`MARK_HUE` degrees of either), bright, and compact: a dot, a cross or a small
    circle (:func:`_compact`), at least 1/5000 of the sheet. A long coloured line (a notebook's
    margin, a table's rim) is no mark, nor is a dark marker of another hue (purple, brown)."""
    hsv = cv2.cvtColor(sheet, cv2.COLOR_RGB2HSV)
    hue, saturation, value = hsv[..., 0], hsv[..., 1], hsv[..., 2]
    strong = (saturation > 110) & (value > 110)
    half = MARK_HUE // 2  # OpenCV's hue runs 0-180, two degrees a step
    masks = {
        "goal": strong & ((hue <= half) | (hue >= 180 - half)),
        "start": strong & (np.abs(hue.astype(np.int16) - 60) <= half),
    }
    long_side = max(sheet.shape[:2])
    marks, pixels = {}, np.zeros(sheet.shape[:2], bool)
    for name, mask in masks.items():
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
        compact = [k for k in range(1, count) if _compact(stats[k], long_side)]
        large = [k for k in compact if stats[k, cv2.CC_STAT_AREA] >= 2e-4 * mask.size]
        if not large:
            continue
        best = max(large, key=lambda k: stats[k, cv2.CC_STAT_AREA])
        marks[name] = (float(centroids[best][0]), float(centroids[best][1]))
        pixels |= np.isin(labels, compact)  # the mark, and specks of its colour
    return marks, pixels


def _compact(stats: np.ndarray, long_side: int) -> bool:
    """Whether a component of ``stats`` (OpenCV's) is a mark's size and shape: within a tenth of
    the sheet's long side, at most three times as long as wide, and covering a tenth of its box
    or more (a cross or a ring covers less than a dot, a line along a diagonal less still)."""
    w, h, area = stats[cv2.CC_STAT_WIDTH], stats[cv2.CC_STAT_HEIGHT], stats[cv2.CC_STAT_AREA]
    return max(w, h) <= 0.1 * long_side and max(w, h) <= 3 * min(w, h) and area >= 0.1 * w * h


def _ink(sheet: np.ndarray, marks: np.ndarray) -> np.ndarray:
    """Dark strokes and shapes on the rectified sheet, under uneven light: the grey image over
    the paper's brightness, thresholded; the ``marks`` pixels (and their rims) are not ink."""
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
    level, _ = cv2.threshold((ratio * 255).astype(np.uint8), 0, 255, cv2.THRESH_OTSU)
    ink = ratio < np.clip(level / 255.0, 0.5, 0.85)
    rims = cv2.dilate(marks.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    return ink & ~rims


def _stroke_width(ink: np.ndarray) -> float:
    """The strokes' median width [px]: twice the distance to the paper along their ridges."""
    if not ink.any():
        return 1.0
    distance = cv2.distanceTransform(ink.astype(np.uint8), cv2.DIST_L2, 5)
    ridge = (distance >= cv2.dilate(distance, np.ones((3, 3), np.uint8))) & ink
    return float(max(2.0 * np.median(distance[ridge]), 1.0))


RULE_LENGTH = 1 / 3  # a ruled line runs straight across at least this share of the sheet
RULES = 3  # ... and comes with at least two more, evenly spaced
RULE_WIDTH = 0.0025  # of the sheet's long side: the widest a printed line is across (0.75 mm
# of an A4 page's 297; ruled lines are printed 0.2-0.4 mm wide, a pen's stroke is wider)


def _without_rules(ink: np.ndarray) -> np.ndarray:
    """``ink`` without a notebook's printed lines, where they were dark enough to be taken for
    ink: thin (:data:`RULE_WIDTH` of the sheet across at most), straight, long
    (a third of the sheet), and, across the sheet, regular (at least :data:`RULES` of them,
    evenly spaced); or, down it, a single margin line two thirds of the sheet long. Strokes
    that cross them keep their pixels there."""
    h, w = ink.shape
    thin = max(int(round(RULE_WIDTH * max(h, w))), 2)
    mask = ink.astype(np.uint8)
    out = ink.copy()
    for axis, length in ((1, RULE_LENGTH * w), (0, 2 / 3 * h)):
        along = (1, int(length)) if axis == 1 else (int(length), 1)
        across = (thin + 1, 1) if axis == 1 else (1, thin + 1)
        long = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones(along, np.uint8)) > 0
        thick = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones(across, np.uint8)) > 0
        rules = long & ~thick
        lines = np.flatnonzero(rules.any(axis=axis))
        if lines.size == 0:
            continue
        if axis == 1:  # across the sheet: the lines on a lattice of the commonest spacing
            starts = lines[np.concatenate([[True], np.diff(lines) > 1])]  # one per line
            if len(starts) < RULES:
                continue
            spacing = float(np.median(np.diff(starts)))
            phase = (starts - starts[0]) % spacing
            ruled = starts[np.minimum(phase, spacing - phase) <= 2]
            if len(ruled) < RULES or spacing < 4 * thin:
                continue
            rows = np.zeros(h, bool)
            for start in ruled:
                rows[start : start + thin + 1] = True
            rules &= rows[:, None]
        out &= ~rules
    return out


def _without_specks(ink: np.ndarray, width: float) -> np.ndarray:
    """``ink`` without components smaller than three square stroke widths (dust, noise), nor
    those touching the sheet's edge (the table, or the sheet's rim, where the sheet found was a
    little too large)."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(ink.astype(np.uint8), connectivity=8)
    keep = np.zeros(count, bool)
    keep[1:] = stats[1:, cv2.CC_STAT_AREA] >= max(3.0 * width * width, 12)
    edge = np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]])
    keep[np.unique(edge)] = False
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


DOOR_SHARES = (16, 12, 9, 6)
"""The closings tried before the outside's fill, as parts of the drawing's long side: a door
(0.8-1 m) is a sixteenth to a sixth of a house of 5-15 m."""
SEALED = 0.9  # the share of the most that closing encloses, at which the openings are shut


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
    width (:data:`DOOR_SHARES`) are closed, for the fill only (the rooms keep their doors): the
    least closing that encloses :data:`SEALED` of what the widest one does is taken (none,
    where the boundary is closed already). Closing more only seals the outside's narrow
    recesses.

    Raises:
        CmnError: the outer boundary stays open even at a door's widest.
    """
    free = ~drawing
    walls = _closed(drawing, DOOR_SHARES[-1])
    outside = _reached_from_border(walls) & free
    most = int(free.sum() - outside.sum())
    if most <= 0.05 * free.sum():
        raise CmnError(
            "the drawing's outer boundary is open: draw the outer walls as one closed line "
            "(gaps in it wider than a door let the outside in)"
        )
    for part in (None, *DOOR_SHARES[:-1]):  # the least that seals, else the widest
        narrower = _closed(drawing, part)
        reached = _reached_from_border(narrower) & free
        if free.sum() - reached.sum() >= SEALED * most:
            if part is None:
                return reached, 0
            walls, outside = narrower, reached
            break
    return outside, _openings(walls & free, outside, free)


def _closed(drawing: np.ndarray, part: int | None) -> np.ndarray:
    """The drawing's ink with its gaps of up to ``part``-th of its long side closed (None:
    as it is)."""
    if part is None:
        return drawing
    return _closing(drawing, max(int(max(drawing.shape) / part), 3))


def _closing(mask: np.ndarray, size: int) -> np.ndarray:
    """``mask`` closed by a disc ``size`` px across: gaps narrower than it filled."""
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    return cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_CLOSE, kernel) > 0


def _openings(closed: np.ndarray, outside: np.ndarray, free: np.ndarray) -> int:
    """How many of the ``closed`` gaps lie between the outside and the rooms: the openings in
    the outer wall that the closing shut (beyond the drawing's edge is outside too)."""
    closed = np.pad(closed, 1, constant_values=False)
    outside = np.pad(outside, 1, constant_values=True)
    free = np.pad(free, 1, constant_values=True)
    count, labels = cv2.connectedComponents(closed.astype(np.uint8), connectivity=8)
    ring = np.ones((3, 3), np.uint8)
    rooms = free & ~outside & ~closed

    def touched(region: np.ndarray) -> set[int]:
        return set(np.unique(labels[cv2.dilate(region.astype(np.uint8), ring) > 0]).tolist())

    return len((touched(outside) & touched(rooms)) - {0})


def _reached_from_border(walls: np.ndarray) -> np.ndarray:
    """The paper that a path from beyond the drawing's edge reaches without crossing
    ``walls``."""
    padded = np.pad(~walls, 1, constant_values=True).astype(np.uint8)
    _, labels = cv2.connectedComponents(padded, connectivity=4)
    return (labels == labels[0, 0])[1:-1, 1:-1]


def preview_figure(photo: np.ndarray, imported: ImportedDrawing, out: Path) -> None:
    """The photo with the sheet found, the rectified sheet with its ink, and the grid with the
    marks, side by side, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmn_taichi.files import atomic_path

    fig, (left, middle, right) = plt.subplots(1, 3, figsize=(13, 4.5))
    left.imshow(photo)
    corners = np.vstack([imported.sheet, imported.sheet[:1]])
    left.plot(corners[:, 0], corners[:, 1], "-", color="tab:orange", lw=2)
    left.set_title("photo, sheet found" if imported.sheet_found else "photo (taken whole)")
    middle.imshow(imported.rectified)
    ink = np.ma.masked_where(~imported.ink, imported.ink)
    middle.imshow(ink, cmap="autumn", alpha=0.6)
    x0, y0, x1, y1 = imported.crop
    middle.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "--", color="tab:blue", lw=1)
    closed = f", {imported.openings} outer opening(s) closed" if imported.openings else ""
    middle.set_title(f"rectified, ink (strokes {imported.stroke_width:.1f} px){closed}")
    right.imshow(1 - imported.grid, cmap="gray", vmin=0, vmax=1)
    for name, colour in zip(MARK_COLOURS, ("tab:red", "tab:green"), strict=True):
        if name in imported.marks:
            row, col = imported.marks[name]
            right.plot(col, row, "*" if name == "goal" else "o", color=colour, ms=12, label=name)
    rows, cols = imported.grid.shape
    right.set_title(f"occupancy grid {rows} x {cols}")
    if imported.marks:
        right.legend(loc="lower right", fontsize=8)
    for ax in (left, middle, right):
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    with atomic_path(out) as partial:
        fig.savefig(partial, dpi=90)
    plt.close(fig)

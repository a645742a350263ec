"""The paper a drawing is on and the ink it is drawn in: a drawing's ink (a mask) as a clean scan
of its sheet shows it. A pen on plain off-white paper (:func:`sheet_image`, the thin style's), a
dark purple marker on plain paper (:func:`marker_sheet`) or on a lined notebook page
(:func:`notebook_sheet`: ruled lines, a printed header, a margin line, punched holes), a broad
marker on a squared pad sheet (:func:`pad_sheet`: a grid, a header, holes along the top, the
other side's writing showing through), and the marks (a red goal, a green start) as dots.
"""

from __future__ import annotations

import colorsys

import cv2
import numpy as np

from cmn_taichi.maps.photo import TABLE_RGB
from cmn_taichi.maps.sketch_styles import FilledStyle, PadStyle


def _paper_colour(rng: np.random.Generator) -> np.ndarray:
    """An off-white paper's RGB, a little yellowish, as plain sheets vary."""
    return np.array([rng.uniform(225, 250), rng.uniform(220, 245), rng.uniform(200, 235)])


def sheet_image(
    ink: np.ndarray,
    rng: np.random.Generator,
    marks: dict[str, tuple[float, float]] | None = None,
) -> np.ndarray:
    """The drawing on paper: (H, W, 3) uint8 RGB, the ink in a dark pen colour on off-white
    paper, with anti-aliased edges; ``marks`` (x, y) [px] drawn as a red (goal) or green
    (start) dot."""
    paper = _paper_colour(rng)
    pen = rng.choice([[25, 25, 30], [20, 30, 90], [40, 40, 40]]).astype(float)
    soft = cv2.GaussianBlur(ink.astype(np.float32), (0, 0), 0.8)[..., None]
    sheet = paper * (1 - soft) + pen * soft
    _dots(sheet, marks)
    return np.clip(sheet, 0, 255).astype(np.uint8)


MARK_RGB = {"goal": (200, 30, 30), "start": (30, 150, 40)}  # the marks' dots, red and green


def _dots(sheet: np.ndarray, marks: dict[str, tuple[float, float]] | None) -> None:
    """Draw ``marks`` (x, y) [px] on ``sheet`` (float RGB) as a red (goal) or green (start)
    dot of about a hundredth of the sheet's long side."""
    radius = max(int(0.012 * max(sheet.shape[:2])), 4)
    for name, (x, y) in (marks or {}).items():
        cv2.circle(sheet, (int(round(x)), int(round(y))), radius, MARK_RGB[name], -1, cv2.LINE_AA)


def marker_colour(rng: np.random.Generator, style: FilledStyle = FilledStyle()) -> np.ndarray:
    """A dark, greyish purple marker's colour, RGB (0-255), drawn within ``style``'s hue,
    saturation and brightness: the colour users' markers have, dark like a pen's but not
    black, and far from the saturated red of a goal mark."""
    hue = rng.uniform(*style.marker_hue) / 360.0
    saturation = rng.uniform(*style.marker_saturation)
    value = rng.uniform(*style.marker_value)
    return 255.0 * np.array(colorsys.hsv_to_rgb(hue, saturation, value))


def _marker_on(
    paper: np.ndarray,
    ink: np.ndarray,
    colour: np.ndarray,
    rng: np.random.Generator,
    texture: tuple[float, float] | None = None,
) -> np.ndarray:
    """``ink`` in a marker of ``colour`` over ``paper`` (float RGB): a marker's dye filters the
    light (what is printed beneath shows through, faintly), a little unevenly; anti-aliased
    edges. ``texture`` (a chance per pixel, a strength): a broad marker's fill is speckled
    with light spots of 1-3 px, where the tip left that share of the dye out."""
    h, w = ink.shape
    cover = ink.astype(np.float32)
    if texture is not None:
        chance, strength = texture
        spots = (rng.random((h, w)) < chance).astype(np.uint8)
        spots = cv2.dilate(spots, np.ones((2, 2), np.uint8)).astype(np.float32)
        cover = cover * (1 - strength * cv2.GaussianBlur(spots, (0, 0), 0.7))
    soft = cv2.GaussianBlur(cover, (0, 0), 0.8)[..., None]
    blotch = cv2.resize(rng.normal(0, 0.05, (h // 16 + 1, w // 16 + 1)), (w, h))
    dye = np.clip(colour / 255.0 * (1 + blotch[..., None]), 0, 1)
    return paper * (1 - soft * (1 - dye))


def marker_sheet(
    ink: np.ndarray,
    rng: np.random.Generator,
    marks: dict[str, tuple[float, float]] | None = None,
    style: FilledStyle = FilledStyle(),
) -> np.ndarray:
    """The drawing in marker on plain paper, as a clean scan shows it: (H, W, 3) uint8 RGB,
    off-white paper, the ink in a colour of :func:`marker_colour`; ``marks`` (x, y) [px] as
    :func:`sheet_image` draws them. The notebook page's drawing without the notebook."""
    paper = _paper_colour(rng)
    sheet = _marker_on(np.broadcast_to(paper, (*ink.shape, 3)), ink, marker_colour(rng, style), rng)
    _dots(sheet, marks)
    return np.clip(sheet, 0, 255).astype(np.uint8)


HEADER = "Date ______  No. ____"  # printed at the top of a notebook page
HOLE_RGB = TABLE_RGB  # what a punched hole shows on a clean sheet: the table's brown


def notebook_sheet(
    ink: np.ndarray,
    rng: np.random.Generator,
    marks: dict[str, tuple[float, float]] | None = None,
    style: FilledStyle = FilledStyle(),
) -> np.ndarray:
    """The drawing in marker on a notebook page, as a clean scan shows it: (H, W, 3) uint8
    RGB, ``ink`` (the whole page) in a colour of :func:`marker_colour` over the page's print
    (:func:`notebook_paper`), ``marks`` (x, y) [px] as :func:`sheet_image` draws them, and the
    page's punched holes (:func:`punched_holes`) through it all."""
    paper = notebook_paper(ink.shape, rng, style)
    sheet = _marker_on(paper, ink, marker_colour(rng, style), rng)
    _dots(sheet, marks)
    return _punched(sheet, style)


def notebook_paper(
    shape: tuple[int, int], rng: np.random.Generator, style: FilledStyle = FilledStyle()
) -> np.ndarray:
    """A blank notebook page of ``shape`` (H, W) [px], its long side ``style.page_mm[0]`` mm:
    (H, W, 3) float RGB, white paper with faint light blue-grey ruled lines (``style.rule``
    apart, from ``style.first_rule`` down), a faint red margin line ``style.margin_line`` from
    the left edge, and a small header printed in dark grey above the first line, at the
    right."""
    h, w = shape
    mm = max(shape) / style.page_mm[0]
    white = rng.uniform(238, 250)
    tint = np.array([white, white - rng.uniform(0, 3), white - rng.uniform(2, 8)])
    page = np.broadcast_to(tint, (h, w, 3)) + rng.normal(0, 1.5, (h, w, 1))
    first = rng.uniform(*style.first_rule) * mm
    spacing = rng.uniform(*style.rule) * mm
    rules = np.zeros(shape, np.float32)
    for y in np.arange(first, h - 6 * mm, spacing):  # sub-pixel places: shift 4 (1/16 px)
        row = int(round(y * 16))
        cv2.line(rules, (0, row), ((w - 1) * 16, row), 1.0, 1, cv2.LINE_AA, shift=4)
    blue = np.array([rng.uniform(140, 165), rng.uniform(165, 185), rng.uniform(195, 215)])
    page = _printed(page, rules, blue, rng.uniform(0.4, 0.6))
    margin = np.zeros(shape, np.float32)
    column = int(round(rng.uniform(*style.margin_line) * mm * 16))
    cv2.line(margin, (column, 0), (column, (h - 1) * 16), 1.0, 1, cv2.LINE_AA, shift=4)
    red = np.array([rng.uniform(215, 235), rng.uniform(80, 150), rng.uniform(100, 160)])
    page = _printed(page, margin, red, rng.uniform(0.5, 0.85))
    header = np.zeros(shape, np.uint8)  # putText draws on 8-bit images only
    scale = 2.6 * mm / 22  # FONT_HERSHEY_SIMPLEX's capitals are 22 px high at scale 1
    (text_w, _), _ = cv2.getTextSize(HEADER, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    origin = (int(w - 12 * mm - text_w), int(first - 3 * mm))
    cv2.putText(header, HEADER, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, 255, 1, cv2.LINE_AA)
    grey = rng.uniform(70, 100)
    return _printed(page, header / 255.0, np.array([grey, grey, grey + 4]), 0.9)


def _printed(page: np.ndarray, mask: np.ndarray, colour: np.ndarray, alpha: float) -> np.ndarray:
    """``page`` (float RGB) with ``colour`` printed where ``mask`` (0-1) is, at ``alpha``."""
    cover = alpha * mask[..., None]
    return page * (1 - cover) + colour * cover


def punched_holes(shape: tuple[int, int], style: FilledStyle = FilledStyle()) -> np.ndarray:
    """Where a page of ``shape`` (H, W) [px], its long side ``style.page_mm[0]`` mm, is
    punched: (H, W) float32, 1 in a hole (anti-aliased): ``style.holes`` round holes along the
    edge ``style.holes_edge`` (left or top), centred on it, of ``style.hole_mm`` diameter,
    spacing and inset. The same for every page of a style, as a punch makes them."""
    h, w = shape
    mm = max(shape) / style.page_mm[0]
    diameter, spacing, inset = style.hole_mm
    holes = np.zeros(shape, np.float32)
    along = h if style.holes_edge == "left" else w
    for k in range(style.holes):
        middle = along / 2 + (k - (style.holes - 1) / 2) * spacing * mm
        x, y = (inset * mm, middle) if style.holes_edge == "left" else (middle, inset * mm)
        centre = (int(round(x * 16)), int(round(y * 16)))
        cv2.circle(holes, centre, int(round(diameter / 2 * mm * 16)), 1.0, -1, cv2.LINE_AA, 4)
    return holes


PAD_HEADER = "NAME ________  DATE ______  SHEET ___ OF ___"  # printed at a pad sheet's top right
BLEED_WORDS = ("FLOOR", "PLAN", "LAB", "NOTES", "ROBOT", "ROOM")  # written on the other side
PAPERS = {  # a pad paper's tint, its grid's colour and its header's colour (RGB)
    "engineering": ((226, 238, 218), (110, 170, 120), (60, 140, 80)),
    "squared": ((244, 244, 240), (140, 160, 185), (90, 90, 95)),
}


def pad_sheet(
    ink: np.ndarray,
    rng: np.random.Generator,
    marks: dict[str, tuple[float, float]] | None = None,
    style: PadStyle = PadStyle(),
) -> np.ndarray:
    """The drawing in a broad marker on a pad sheet, as a clean scan shows it: (H, W, 3) uint8
    RGB, ``ink`` in a colour of :func:`marker_colour` over the sheet's print
    (:func:`pad_paper`), ``marks`` (x, y) [px] as :func:`sheet_image` draws them, and the
    sheet's punched holes (:func:`punched_holes`, along its top) through it all."""
    paper = pad_paper(ink.shape, rng, style)
    texture = (rng.uniform(*style.texture[:2]), rng.uniform(*style.texture[2:]))
    sheet = _marker_on(paper, ink, marker_colour(rng, style), rng, texture)
    _dots(sheet, marks)
    return _punched(sheet, style)


def _punched(sheet: np.ndarray, style: FilledStyle) -> np.ndarray:
    """``sheet`` (float RGB) as uint8 RGB with ``style``'s punched holes through it, showing
    the table (:data:`HOLE_RGB`)."""
    holes = punched_holes(sheet.shape[:2], style)[..., None]
    sheet = sheet * (1 - holes) + np.array(HOLE_RGB, float) * holes
    return np.clip(sheet, 0, 255).astype(np.uint8)


def pad_paper(
    shape: tuple[int, int], rng: np.random.Generator, style: PadStyle = PadStyle()
) -> np.ndarray:
    """A blank pad sheet of ``shape`` (H, W) [px], its long side ``style.page_mm[0]`` mm, of a
    paper drawn from ``style.papers`` (:data:`PAPERS`): (H, W, 3) float RGB, the paper's tint
    with a squared grid (five squares to the inch on engineering paper, 5 mm on squared paper),
    a header printed at the top right, and large letters written on the sheet's other side
    showing through, mirrored and blurred, in a light purple-grey."""
    h, w = shape
    mm = max(shape) / style.page_mm[0]
    kind = style.papers[int(rng.integers(len(style.papers)))]
    tint, grid_rgb, header_rgb = (np.array(c, float) for c in PAPERS[kind])
    tint = tint + rng.uniform(-4, 4, 3)
    page = np.broadcast_to(tint, (h, w, 3)) + rng.normal(0, 1.5, (h, w, 1))
    pitch = (25.4 / 5 if kind == "engineering" else 5.0) * mm
    grid = np.zeros(shape, np.float32)
    for down in (True, False):  # the columns' lines, then the rows'
        for at in np.arange(rng.uniform(0, pitch), w if down else h, pitch):
            p = int(round(at * 16))  # sub-pixel places: shift 4
            ends = ((p, 0), (p, (h - 1) * 16)) if down else ((0, p), ((w - 1) * 16, p))
            cv2.line(grid, *ends, 1.0, 1, cv2.LINE_AA, shift=4)
    if kind == "engineering":  # printed on the back: it shows through, soft
        grid = cv2.GaussianBlur(grid, (0, 0), 0.6) * 1.6
    page = _printed(page, np.clip(grid, 0, 1), grid_rgb, rng.uniform(*style.grid_alpha))
    header = np.zeros(shape, np.uint8)
    scale = 3.0 * mm / 22  # FONT_HERSHEY_SIMPLEX's capitals are 22 px high at scale 1
    (text_w, _), _ = cv2.getTextSize(PAD_HEADER, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    origin = (int(w - 10 * mm - text_w), int(8 * mm))
    cv2.putText(
        header,
        PAD_HEADER,
        origin,
        cv2.FONT_HERSHEY_SIMPLEX,
        scale,
        255,
        max(int(round(0.3 * mm)), 1),
        cv2.LINE_AA,
    )
    page = _printed(page, header / 255.0, header_rgb, 0.9)
    strength = rng.uniform(*style.bleed_alpha)
    if strength > 0:
        page = _printed(page, _bleed_through(shape, rng, mm), np.array([170.0, 155, 175]), strength)
    return page


def _bleed_through(shape: tuple[int, int], rng: np.random.Generator, mm: float) -> np.ndarray:
    """Where the writing on a sheet's other side shows through (H, W) 0-1: two to four large
    words in a marker's thick letters (20-40 mm high) across the sheet, mirrored (seen from
    behind) and blurred by the paper."""
    h, w = shape
    text = np.zeros(shape, np.uint8)
    for _ in range(int(rng.integers(2, 5))):
        word = BLEED_WORDS[int(rng.integers(len(BLEED_WORDS)))]
        scale = rng.uniform(20, 40) * mm / 22
        thickness = max(int(round(rng.uniform(2, 4) * mm)), 1)
        (text_w, text_h), _ = cv2.getTextSize(word, cv2.FONT_HERSHEY_SIMPLEX, scale, thickness)
        x = int(rng.uniform(0, max(w - text_w, 1)))
        y = int(rng.uniform(text_h, h))
        cv2.putText(
            text, word, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, 255, thickness, cv2.LINE_AA
        )
    mirrored = text[:, ::-1].astype(np.float32) / 255.0
    return cv2.GaussianBlur(mirrored, (0, 0), 1.5 * mm)

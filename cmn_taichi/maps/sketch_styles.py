"""The drawing styles of Task HD's hand-drawn maps, by name (:data:`STYLES`): how a person's
drawing departs from the house, and what it is drawn with and on. :class:`SketchStyle` draws thin
pen lines on plain paper, :class:`FilledStyle` a marker's bands and hatches on a notebook page,
:class:`PadStyle` a broad marker's thick, streaked walls and furniture on a squared pad sheet.
"""

from __future__ import annotations

from dataclasses import dataclass

from cmn_taichi.config import SKETCH_STYLES


@dataclass(frozen=True)
class SketchStyle:
    """How a person's drawing departs from the house (each drawn per house from its seed).

    Attributes:
        scale_error: standard deviation of the scale of each stretch between walls, per axis
            (0.15: a room drawn 15 % too long or short is common).
        wobble: amplitude of a wall's wobble, as a fraction of the sheet's long side.
        stroke: range of the pen's stroke width, as a fraction of the sheet's long side.
        door_shift: standard deviation of a door's move along its wall [m].
        min_furniture_area: furniture of a smaller footprint [m^2] is left out.
        forget: probability that a large piece of furniture is left out anyway.
        box_jitter: standard deviation of a drawn box's corners [m].
        sheet_px: the sheet's long side [px].
    """

    scale_error: float = 0.15
    wobble: float = 0.002
    stroke: tuple[float, float] = (0.004, 0.008)
    door_shift: float = 0.15
    min_furniture_area: float = 0.6
    forget: float = 0.15
    box_jitter: float = 0.08
    sheet_px: int = 1200


@dataclass(frozen=True)
class FilledStyle:
    """How a person draws a house with a marker on a notebook page (each drawn per house from
    its seed). Lengths on paper are in mm of an A4 sheet (:attr:`page_mm`), whatever the sheet's
    size in pixels: a marker's band, a notebook's rules and holes have a size on paper, not a
    share of the house.

    Attributes:
        scale_error, door_shift, min_furniture_area, forget, box_jitter: as
            :class:`SketchStyle`'s.
        band: range of a wall band's width [mm]: a marker's wall, drawn in one or two passes.
            Each drawing draws its width; each wall varies it by ``band_vary`` (a share).
        band_vary: how much a band's width varies from wall to wall (a share of it).
        wobble: standard deviation of a band's drift across its wall, and of its edges' [mm].
        hatch_stroke: range of a hatch stroke's width [mm] (the marker's tip, in one pass).
        hatch_gap: range of the paper left between two hatch strokes [mm].
        hatch_angle: range of the hatch's angle to the sheet's rows [degrees], either way; each
            drawing draws one, each box turns it a few degrees.
        marker_hue: range of the marker's hue [degrees]: a dark purple.
        marker_saturation: range of its saturation (0-1): low, unlike a red goal mark's.
        marker_value: range of its brightness (0-1): dark.
        openings: least and most doorways drawn in the outer wall (a house has entrances;
            people draw them as gaps), at least two on one side where they fit.
        opening_width: range of such a doorway's width [m of the house].
        page_mm: the sheet's long and short side [mm] (A4); the drawing's sheet is this page.
        sheet_px: the sheet's long side [px].
        rule: range of the ruled lines' spacing [mm] (7-8.5 mm: "college" to "wide" ruled).
        first_rule: range of the first ruled line's distance from the top edge [mm]; the
            header is printed above it.
        margin_line: range of the margin line's distance from the left edge [mm].
        holes: number of punched holes along the edge ``holes_edge`` (``left`` or ``top``).
        hole_mm: their diameter, their centres' spacing, and their centres' distance from that
            edge [mm] (ISO 838: 6 mm holes 80 mm apart, 12 mm in).
    """

    scale_error: float = 0.15
    door_shift: float = 0.15
    min_furniture_area: float = 0.6
    forget: float = 0.15
    box_jitter: float = 0.08
    band: tuple[float, float] = (3.0, 8.0)
    band_vary: float = 0.12
    wobble: float = 0.35
    hatch_stroke: tuple[float, float] = (1.5, 2.5)
    hatch_gap: tuple[float, float] = (2.0, 3.5)
    hatch_angle: tuple[float, float] = (30.0, 60.0)
    marker_hue: tuple[float, float] = (290.0, 310.0)
    marker_saturation: tuple[float, float] = (0.3, 0.42)
    marker_value: tuple[float, float] = (0.28, 0.36)
    openings: tuple[int, int] = (2, 4)
    opening_width: tuple[float, float] = (0.8, 1.0)
    page_mm: tuple[float, float] = (297.0, 210.0)
    sheet_px: int = 1200
    rule: tuple[float, float] = (7.0, 8.5)
    first_rule: tuple[float, float] = (18.0, 24.0)
    margin_line: tuple[float, float] = (26.0, 32.0)
    holes: int = 3
    hole_mm: tuple[float, float, float] = (6.0, 80.0, 12.0)
    holes_edge: str = "left"


@dataclass(frozen=True)
class PadStyle(FilledStyle):
    """How a person draws a floor plan with one broad marker on a squared pad sheet, as a
    real drawing made for a robot was (issue 40; each drawn per house from its seed). Lengths
    on paper are in mm of a US letter pad sheet (:attr:`page_mm`). The fields of
    :class:`FilledStyle` keep their meaning where not redefined here.

    Attributes:
        outer_band: range of the outer walls' thickness along the top and bottom [share of the
            sheet's short side]: thick bands, drawn outward from the rooms, coloured in with
            diagonal strokes.
        side_band: the left and right outer walls' thickness, as a share of the top's (thinner).
        band: range of an inner wall's band width [mm]: one or two passes of the marker.
        hatch_stroke: range of the broad marker's stroke width [mm] (a chisel tip).
        streak: chance that two neighbouring strokes of a coloured-in shape leave paper between
            them, and the range of that streak's width [mm]; elsewhere they overlap.
        chairs: range of a chair bump's diameter [m of the house], drawn along a desk's or a
            table's long sides (one or both); the desk and its bumps are one filled shape.
        pillars: least and most pillars hung from the outer walls inside (as a drawing shows
            a building's columns and the notches of its walls).
        pillar: range of a pillar's side [m of the house].
        papers: the pad papers drawn from: ``engineering`` (pale green, a green grid of five
            squares to the inch printed on the back showing through, a green header) or
            ``squared`` (white, a blue-grey 5 mm grid, a grey header).
        grid_alpha: range of the grid's strength (how dark its lines print).
        bleed_alpha: range of the strength of the text on the sheet's other side showing
            through, in large letters (0: none).
        texture: ranges of the chance per pixel of a light spot in the broad marker's fill,
            and of its strength (the share of the dye left out there).
        tilt: the camera's largest angle off vertical [degrees]: nearly square-on.
        jpeg: range of the photo's JPEG quality (a phone's files).
        warm: range of the photo's white balance: red gained by it, blue lost by half of it.
    """

    page_mm: tuple[float, float] = (279.4, 215.9)
    sheet_px: int = 1400
    outer_band: tuple[float, float] = (0.08, 0.12)
    side_band: tuple[float, float] = (0.4, 0.7)
    band: tuple[float, float] = (4.0, 7.0)
    hatch_stroke: tuple[float, float] = (4.0, 8.0)
    hatch_angle: tuple[float, float] = (35.0, 55.0)
    streak: tuple[float, float, float] = (0.35, 0.4, 1.5)
    marker_hue: tuple[float, float] = (280.0, 315.0)
    marker_saturation: tuple[float, float] = (0.35, 0.55)
    marker_value: tuple[float, float] = (0.3, 0.42)
    chairs: tuple[float, float] = (0.45, 0.6)
    pillars: tuple[int, int] = (0, 3)
    pillar: tuple[float, float] = (0.35, 0.6)
    papers: tuple[str, ...] = ("engineering", "squared")
    grid_alpha: tuple[float, float] = (0.25, 0.5)
    bleed_alpha: tuple[float, float] = (0.0, 0.25)
    holes: int = 3
    hole_mm: tuple[float, float, float] = (6.35, 108.0, 9.5)
    holes_edge: str = "top"
    texture: tuple[float, float, float, float] = (0.02, 0.06, 0.5, 0.8)
    tilt: float = 8.0
    warm: tuple[float, float] = (0.04, 0.14)
    jpeg: tuple[int, int] = (75, 92)


STYLES = SKETCH_STYLES  # the drawing styles, by name: SketchStyle, FilledStyle and PadStyle


def named_style(name: str) -> SketchStyle | FilledStyle:
    """The default style named ``name`` (one of :data:`STYLES`)."""
    if name not in STYLES:
        raise ValueError(f"no drawing style {name!r}; styles are {', '.join(STYLES)}")
    return {"thin": SketchStyle, "filled": FilledStyle, "pad": PadStyle}[name]()

"""The drawing styles of Task HD's hand-drawn maps, by name (:data:`STYLES`): how a person's
drawing departs from the house, and what it is drawn with and on. :class:`SketchStyle` draws thin
pen lines on plain paper, :class:`FilledStyle` a marker's bands and hatches on a notebook page.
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
        holes: number of punched holes along the left edge.
        hole_mm: their diameter, their centres' spacing, and their centres' distance from the
            left edge [mm] (ISO 838: 6 mm holes 80 mm apart, 12 mm in).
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


STYLES = SKETCH_STYLES  # the drawing styles, by name: SketchStyle and FilledStyle


def named_style(name: str) -> SketchStyle | FilledStyle:
    """The default style named ``name`` (one of :data:`STYLES`)."""
    if name not in STYLES:
        raise ValueError(f"no drawing style {name!r}; styles are {', '.join(STYLES)}")
    return SketchStyle() if name == "thin" else FilledStyle()

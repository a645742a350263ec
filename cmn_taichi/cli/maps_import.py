"""``maps import``: a photo or scan of a hand-drawn map as an occupancy grid (Task HD)."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

from cmn_taichi.cli.common import add_force_flag, add_json_flag, emit, integer, number
from cmn_taichi.errors import CmnError
from cmn_taichi.folders import check_writable

NAME = "maps-import"  # what ``maps import`` is parsed as (see cmn_taichi.cli.main)
DEFAULT_CELLS = 40


def register(subparsers) -> None:
    from cmn_taichi.maps.hand_drawn import MAX_CELLS, MIN_CELLS

    parser = subparsers.add_parser(
        NAME,
        prog="python -m cmn_taichi maps import",
        description="Turn a photo or a scan of a drawn map (dark strokes or filled shapes on "
        "light paper, possibly lying on a table, under uneven light, at a slant) into a binary "
        "occupancy grid: find the sheet and rectify it, find the ink, take the paper outside "
        "the drawn outer boundary as occupied, drop specks, resample to --cells on the long "
        "side. A red mark is the goal, a green one the start; their cells are reported.",
    )
    parser.add_argument("image", metavar="IMAGE", type=Path, help="the photo or scan (JPG/PNG)")
    parser.add_argument(
        "--out", type=Path, required=True, help="the grid, a .npy of 0/1 (1 = occupied)"
    )
    parser.add_argument(
        "--preview",
        type=Path,
        default=None,
        help="a PNG of the photo with the sheet found, the ink, and the grid (default: none)",
    )
    parser.add_argument(
        "--cells",
        type=integer(MIN_CELLS, MAX_CELLS, "a sketch holds no finer detail"),
        default=DEFAULT_CELLS,
        help=f"cells on the grid's long side, {MIN_CELLS} to {MAX_CELLS} (default %(default)s)",
    )
    fix = parser.add_argument_group(
        "corrections, where the preview shows a stage read wrong (each replaces what the "
        "importer reads from the photo)"
    )
    fix.add_argument(
        "--sheet",
        metavar="X0,Y0,...,X3,Y3",
        default=None,
        help="the sheet's four corners in the photo [px], any order (preview panel 1; default: "
        "the sheet found)",
    )
    fix.add_argument(
        "--ink-threshold",
        type=number(0.0, 1.0, low_open=True),
        default=None,
        metavar="SHARE",
        help="what is darker than this share of the paper's brightness is ink, 0-1 (preview "
        "panel 2; default: Otsu's threshold, within 0.5-0.85)",
    )
    fix.add_argument(
        "--stroke-width",
        type=number(0.0, low_open=True),
        default=None,
        metavar="PX",
        help="the strokes' width [px of the rectified sheet] (preview panel 3; default: read "
        "from the ink)",
    )
    fix.add_argument(
        "--crop",
        metavar="X0,Y0,X1,Y1",
        default=None,
        help="the drawing's box on the rectified sheet [px, the axes of preview panels 2-3]; "
        "all ink in it is the drawing (default: the box of the drawing found)",
    )
    fix.add_argument(
        "--no-marks",
        action="store_true",
        help="take no coloured mark for the goal or the start (preview panel 5)",
    )
    for name in ("start", "goal"):
        fix.add_argument(
            f"--{name}",
            metavar="X,Y",
            default=None,
            help=f"the {name} in the photo [px]: its cell is reported (replaces a mark; default: "
            "the mark's, if any)",
        )
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def _numbers(text: str | None, count: int, option: str, what: str) -> tuple[float, ...] | None:
    """``count`` comma-separated finite numbers; None stays None.

    Raises:
        CmnError: another count, or not numbers.
    """
    if text is None:
        return None
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise CmnError(f"{option} must be {what}, got {text!r}")
    return values


def _corrections(args: argparse.Namespace):
    """The user's corrections to the importer's reading, from the options.

    Raises:
        CmnError: an option that is not of its form.
    """
    from cmn_taichi.maps.hand_drawn import Corrections

    sheet = _numbers(args.sheet, 8, "--sheet", "four corners X0,Y0,X1,Y1,X2,Y2,X3,Y3 [px]")
    crop = _numbers(args.crop, 4, "--crop", "X0,Y0,X1,Y1 [px of the rectified sheet]")
    start, goal = (
        _numbers(text, 2, option, "X,Y [px of the photo]")
        for text, option in ((args.start, "--start"), (args.goal, "--goal"))
    )
    return Corrections(
        stroke_width=args.stroke_width,
        ink_threshold=args.ink_threshold,
        marks=not args.no_marks,
        sheet=None if sheet is None else tuple(zip(sheet[0::2], sheet[1::2], strict=True)),
        crop=None if crop is None else tuple(int(round(v)) for v in crop),  # type: ignore[arg-type]
        start=start,  # type: ignore[arg-type]
        goal=goal,  # type: ignore[arg-type]
    )


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from cmn_taichi.files import atomic_path
    from cmn_taichi.maps.hand_drawn import import_drawing, read_image
    from cmn_taichi.maps.import_preview import preview_figure

    out = check_writable(args.out, args.force, (".npy",))
    preview = None if args.preview is None else check_writable(args.preview, args.force, (".png",))
    if preview is not None and preview.resolve() == out.resolve():
        raise CmnError("--preview and --out name the same file")
    corrections = _corrections(args)
    photo = read_image(args.image)
    imported = import_drawing(photo, args.cells, corrections)
    with atomic_path(out) as partial:
        np.save(partial, imported.grid)
    files = [str(out)]
    if preview is not None:
        preview_figure(photo, imported, preview)
        files.append(str(preview))
    rows, cols = imported.grid.shape
    free = float((imported.grid == 0).mean())
    report = {
        "image": str(args.image),
        "shape": [rows, cols],
        "free_fraction": free,
        "sheet_found": imported.sheet_found,
        "sheet": imported.sheet.tolist(),
        "stroke_width_px": imported.stroke_width,
        "ink_threshold": imported.ink_threshold,
        "threshold": imported.threshold,
        "crop": list(imported.crop),
        "inside_occupied": imported.inside_occupied,
        "refused_marks": imported.refused_marks,
        "corrections": {
            key: value
            for key, value in dataclasses.asdict(corrections).items()
            if value is not None and value is not True
        },
        "marks": {name: list(cell) for name, cell in imported.marks.items()},
        "openings_closed": imported.openings,
        "warnings": imported.warnings,
        "files": files,
    }
    if corrections.sheet is not None:
        sheet = "sheet as given"
    elif imported.sheet_found:
        sheet = "sheet found"
    else:
        sheet = "no sheet stood out: the whole image taken"
    lines = [
        f"{args.image}: {sheet}; strokes {imported.stroke_width:.1f} px wide",
        f"grid {rows} x {cols} cells, {100 * free:.1f}% free",
    ]
    if imported.openings:
        lines.append(
            f"closed {imported.openings} opening(s) in the outer wall to tell outside from rooms"
        )
    lines += [f"{name} mark at cell {cell}" for name, cell in imported.marks.items()]
    lines.append(f"wrote {', '.join(files)}")
    for warning in imported.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    emit(args, report, lines)
    return 0

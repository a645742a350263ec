"""``maps import``: a photo or scan of a hand-drawn map as an occupancy grid (Task HD)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cmn_taichi.cli.common import add_force_flag, add_json_flag, emit, integer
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
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from cmn_taichi.files import atomic_path
    from cmn_taichi.maps.hand_drawn import import_drawing, preview_figure, read_image

    out = check_writable(args.out, args.force, (".npy",))
    preview = None if args.preview is None else check_writable(args.preview, args.force, (".png",))
    if preview is not None and preview.resolve() == out.resolve():
        raise CmnError("--preview and --out name the same file")
    photo = read_image(args.image)
    imported = import_drawing(photo, args.cells)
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
        "threshold": imported.threshold,
        "marks": {name: list(cell) for name, cell in imported.marks.items()},
        "openings_closed": imported.openings,
        "warnings": imported.warnings,
        "files": files,
    }
    sheet = "sheet found" if imported.sheet_found else "no sheet stood out: the whole image taken"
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

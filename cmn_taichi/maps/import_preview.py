"""The importer's preview (``maps import --preview``): each stage of
:func:`cmn_taichi.maps.hand_drawn.import_drawing` side by side, so that a user sees which one
read the drawing wrong, and which correction to give (:class:`~cmn_taichi.maps.hand_drawn.
Corrections`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cmn_taichi.maps.hand_drawn import MARK_COLOURS, ImportedDrawing


def _overlay(base: np.ndarray, layers: list[tuple[np.ndarray, tuple[int, int, int]]]) -> np.ndarray:
    """``base`` (RGB) with each mask of ``layers`` painted over it in its colour, half
    through."""
    out = base.astype(np.float32).copy()
    for mask, colour in layers:
        out[mask] = 0.45 * out[mask] + 0.55 * np.array(colour, np.float32)
    return out.astype(np.uint8)


def preview_figure(photo: np.ndarray, imported: ImportedDrawing, out: Path) -> None:
    """Six panels as a PNG: the photo with the sheet found (``--sheet``); the rectified sheet's
    dark pixels, the printed lines left out in blue (``--ink-threshold``); the drawing's ink
    and its crop, on the sheet's pixel axes (``--crop``, ``--stroke-width``); the drawing
    filled and the outside; the marks found and the shapes refused as marks
    (``--no-marks``, ``--goal``, ``--start``); and the grid with its marks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cmn_taichi.files import atomic_path

    stages = imported.stages
    sheet = imported.rectified
    fig, axes = plt.subplots(2, 3, figsize=(14, 9))
    (photo_ax, dark_ax, ink_ax), (fill_ax, marks_ax, grid_ax) = axes
    photo_ax.imshow(photo)
    corners = np.vstack([imported.sheet, imported.sheet[:1]])
    photo_ax.plot(corners[:, 0], corners[:, 1], "-", color="tab:orange", lw=2)
    photo_ax.set_title("1 sheet: found" if imported.sheet_found else "1 sheet: the whole image")
    dark_ax.imshow(
        _overlay(sheet, [(stages["dark"], (20, 20, 20)), (stages["rules"], (40, 110, 230))])
    )
    dark_ax.set_title(f"2 ink: darker than {imported.ink_threshold:.2f} of the paper")
    ink_ax.imshow(_overlay(sheet, [(imported.ink, (220, 40, 40))]))
    x0, y0, x1, y1 = imported.crop
    ink_ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "--", color="tab:blue", lw=1)
    ink_ax.set_title(f"3 drawing: strokes {imported.stroke_width:.1f} px, crop")
    fill_ax.imshow(
        _overlay(sheet, [(stages["outside"], (150, 150, 150)), (stages["filled"], (20, 20, 20))])
    )
    closed = f", {imported.openings} opening(s) closed" if imported.openings else ""
    fill_ax.set_title(f"4 filled, outside grey{closed}")
    marks_ax.imshow(
        _overlay(sheet, [(stages["marks"], (0, 200, 0)), (stages["refused"], (230, 0, 230))])
    )
    refused = f", {imported.refused_marks} refused (magenta)" if imported.refused_marks else ""
    marks_ax.set_title(f"5 marks: {len(imported.marks)}{refused}")
    grid_ax.imshow(1 - imported.grid, cmap="gray", vmin=0, vmax=1)
    for name, colour in zip(MARK_COLOURS, ("tab:red", "tab:green"), strict=True):
        if name in imported.marks:
            row, col = imported.marks[name]
            grid_ax.plot(col, row, "*" if name == "goal" else "o", color=colour, ms=12, label=name)
    rows, cols = imported.grid.shape
    free = 100 * float(np.mean(imported.grid == 0))
    grid_ax.set_title(f"6 grid {rows} x {cols}, {free:.0f}% free")
    if imported.marks:
        grid_ax.legend(loc="lower right", fontsize=8)
    for ax in (photo_ax, fill_ax, marks_ax, grid_ax):
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in (dark_ax, ink_ax):  # the rectified sheet's pixels, for --crop
        ax.tick_params(labelsize=7)
    if imported.warnings:
        fig.suptitle("\n".join(f"warning: {w}" for w in imported.warnings), fontsize=9, color="C3")
    fig.tight_layout()
    with atomic_path(out) as partial:
        fig.savefig(partial, dpi=80)
    plt.close(fig)

"""How well the importer reads the synthetic drawing styles back: for each style, the drawings of
the nine test houses (seeds 0 and 1) photographed and imported at Task HD's cells, against the
drawing's known grid (:func:`cmn_taichi.maps.sketch.known_grid`: what was drawn, its shapes
filled and the paper outside its outer walls occupied, cell by cell, without the importer) and
against the same ink on plain paper scanned clean, through the importer.

    python scripts/sketch_agreement.py [--styles thin,filled,pad] [--seeds 2] [--houses 9] [--json]

Per style: the drawings, how many came back at the known grid's shape, and of those the share
of cells that agree (min, mean); over all drawings, the known grid at the photo's own shape (a
row or a column more or less, where the drawing's proportions times the cells lie near a
rounding's edge: the same box split into that many cells); the photo against the clean scan;
and the largest share of cells inside the outer walls occupied (the importer warns above 75 %).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")


def agreement(style: str, seeds: int, houses: int = 9, bar=None) -> dict:
    """The style's drawings of the test houses against their known grids and clean scans
    (``bar``, a tqdm bar, counts them)."""
    from cmn_taichi.errors import CmnError
    from cmn_taichi.maps.hand_drawn import import_drawing
    from cmn_taichi.maps.sketch import known_grid, photographed_drawing
    from cmn_taichi.maps.sketch_styles import named_style
    from cmn_taichi.scene.houses import generate_named, house_names
    from cmn_taichi.sim.drawings import drawing_cells

    rows = []
    for name in house_names("test")[:houses]:
        info = generate_named(name).info
        x0, y0, x1, y1 = info["bounds"]
        cells = drawing_cells(x1 - x0, y1 - y0)
        for seed in range(seeds):
            drawing = photographed_drawing(info, seed, named_style(style))
            known = known_grid(drawing.sketch, cells)
            row: dict = {"house": name, "seed": seed, "shape": list(known.shape)}
            try:
                imported = import_drawing(drawing.photo, cells)
                photo = imported.grid
            except CmnError as exc:
                row["error"] = str(exc)
                rows.append(row)
                if bar is not None:
                    bar.update()
                continue
            clean = import_drawing(drawing.plain, cells).grid
            row["photo_shape"] = list(photo.shape)
            same = photo.shape == known.shape
            if same:
                row["photo_known"] = float(np.mean(photo == known))
            at_its_shape = known if same else known_grid(drawing.sketch, cells, photo.shape)
            row["photo_known_any_shape"] = float(np.mean(photo == at_its_shape))
            row["inside_occupied"] = imported.inside_occupied
            if clean.shape == photo.shape:
                row["photo_clean"] = float(np.mean(photo == clean))
            rows.append(row)
            if bar is not None:
                bar.update()
    return {"style": style, "drawings": rows}


def summary(result: dict) -> dict:
    """Drawings, those of the known grid's shape, and the agreement's min and mean."""
    rows = result["drawings"]
    out: dict = {"drawings": len(rows), "failed": sum("error" in r for r in rows)}
    inside = [r["inside_occupied"] for r in rows if "inside_occupied" in r]
    out["inside_occupied_max"] = max(inside) if inside else None
    for key in ("photo_known", "photo_known_any_shape", "photo_clean"):
        values = [r[key] for r in rows if key in r]
        out[key] = {
            "same_shape": len(values),
            "min": min(values) if values else None,
            "mean": float(np.mean(values)) if values else None,
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--styles", default="thin,filled,pad")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--houses", type=int, default=9, help="the first N test houses")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    from tqdm import tqdm

    styles = args.styles.split(",")
    total = len(styles) * args.seeds * min(args.houses, 9)
    with tqdm(total=total, desc="drawings", disable=args.json) as bar:
        results = [agreement(style, args.seeds, args.houses, bar) for style in styles]
    if args.json:
        for result in results:
            result["summary"] = summary(result)
        print(json.dumps({"styles": results, "seconds": time.perf_counter() - started}))
        return 0
    print(
        "| style | drawings | read | photo = known grid (same shape: min, mean) | all, at the "
        "photo's shape | photo = clean scan | most inside occupied |"
    )
    print("|---|---|---|---|---|---|---|")
    for result in results:
        s = summary(result)
        cells = []
        for key in ("photo_known", "photo_known_any_shape", "photo_clean"):
            k = s[key]
            low, mean = k["min"], k["mean"]
            figures = "-" if low is None else f"{100 * low:.1f} %, {100 * mean:.1f} %"
            cells.append(f"{k['same_shape']} of {s['drawings']}: {figures}")
        read = s["drawings"] - s["failed"]
        inside = s["inside_occupied_max"]
        most = "-" if inside is None else f"{100 * inside:.0f} %"
        print(f"| {result['style']} | {s['drawings']} | {read} | {' | '.join(cells)} | {most} |")
        for row in result["drawings"]:
            if "error" in row:
                print(f"  {row['house']} seed {row['seed']}: {row['error']}")
    print(f"({time.perf_counter() - started:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The generated houses against real homes: their facts (floor area, rooms, door widths, wall
thickness, navigable fraction, coarse-map free fraction), and how point-sampled coarse maps treat
them: the share of the cells the area rule (> 0.25) marks occupied that point sampling leaves
free, the share of the free cells in the largest free piece, and the free fraction.

    python scripts/map_stats.py [--split test] [--json]

The reference is a real Gibson house (its Habitat navmesh, agent radius 0.1 m), as measured for
issue 8: 6 / 6 / 19 % lost at MPP 0.3 / 0.4 / 0.5, one free piece at every MPP, 40 / 36 / 44 %
free. Calibrate the generated houses to such facts of real homes, never to success rates.
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np
from scipy import ndimage

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

MPPS = (0.3, 0.4, 0.5)


def house_stats(world) -> dict:
    """Per MPP: lost (of the cells the area rule would mark occupied, the share point sampling
    leaves free, on the same cells), the largest free piece's share of free cells, and the free
    fraction of the point-sampled map."""
    from cmn_taichi.config import CoarseMapConfig
    from cmn_taichi.maps.coarse import coarse_grid_map, occupied_fraction

    bounds = world.space.navigable_bounds()
    out = {}
    for mpp in MPPS:
        point = coarse_grid_map(world.metric, mpp, bounds, CoarseMapConfig(method="point"))
        fraction = occupied_fraction(world.metric.grid, world.metric.spec, point.spec)
        inside = (slice(1, -1), slice(1, -1))
        by_area = fraction[inside] > CoarseMapConfig.occupancy_threshold
        labels, count = ndimage.label(point.grid == 0)
        sizes = np.bincount(labels.ravel())[1:]
        out[f"{mpp:g}"] = {
            "lost": float(np.mean(point.grid[inside][by_area] == 0)),
            "largest_piece": float(sizes.max() / sizes.sum()) if count else 0.0,
            "free": float(np.mean(point.grid == 0)),
        }
    return out


def house_facts(name: str, world) -> dict:
    """Floor area (clear floor between the wall faces), rooms, door widths, wall thickness and
    the navigable share of the floor, from the house's info and its navigable space."""
    from cmn_taichi.scene.houses import generate_house, house_seed

    info = generate_house(house_seed(name), name).info
    floor = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in (r["bounds"] for r in info["rooms"]))
    navigable = float(world.space.navigable.sum() * world.space.spec.cell_size**2)
    return {
        "floor_area": floor,
        "rooms": len(info["rooms"]),
        "door_widths": [d["width"] for d in info["doors"]],
        "inner_wall": info["wall_thickness"]["inner"],
        "outer_wall": info["wall_thickness"]["outer"],
        "navigable_fraction": navigable / floor,
    }


def _spread(values) -> str:
    values = np.asarray(values, dtype=np.float64)
    return f"{np.median(values):.3g} ({values.min():.3g}-{values.max():.3g})"


def print_facts(facts: dict, stats: dict) -> None:
    rows = [
        ("floor area [m²]", _spread([f["floor_area"] for f in facts.values()]), "66 (38-125)"),
        ("rooms", _spread([f["rooms"] for f in facts.values()]), "5"),
        (
            "door clear width [m]",
            _spread([w for f in facts.values() for w in f["door_widths"]]),
            "0.70-0.86",
        ),
        ("interior wall [m]", _spread([f["inner_wall"] for f in facts.values()]), "0.115-0.13"),
        ("exterior wall [m]", _spread([f["outer_wall"] for f in facts.values()]), "0.16-0.30"),
        (
            "navigable share of the floor",
            _spread([f["navigable_fraction"] for f in facts.values()]),
            "not measured",
        ),
    ]
    reference = {"0.3": "40 %", "0.4": "36 %", "0.5": "44 %"}
    for mpp in MPPS:
        key = f"{mpp:g}"
        free = [100 * h[key]["free"] for h in stats.values()]
        rows.append((f"coarse map free at MPP {key} [%]", _spread(free), reference[key]))
    print("| fact | our houses: median (range) | real homes, Gibson |")
    print("|---|---:|---:|")
    for row in rows:
        print("| " + " | ".join(row) + " |")
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--split", default="test", choices=("train", "val", "test", "all"))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from cmn_taichi.scene.houses import house_names
    from cmn_taichi.sim.world import load_world

    worlds = {name: load_world(name) for name in house_names(args.split)}
    stats = {name: house_stats(world) for name, world in worlds.items()}
    facts = {name: house_facts(name, world) for name, world in worlds.items()}
    if args.json:
        print(json.dumps({"maps": stats, "houses": facts}, indent=2))
        return
    print_facts(facts, stats)
    header = " | ".join(f"MPP {m:g} lost / piece / free" for m in MPPS)
    print(f"| house | {header} |")
    print("|---|" + "---:|" * len(MPPS))
    for name, by_mpp in stats.items():
        cells = [
            f"{100 * s['lost']:.0f} / {100 * s['largest_piece']:.0f} / {100 * s['free']:.0f} %"
            for s in by_mpp.values()
        ]
        print(f"| {name} | " + " | ".join(cells) + " |")
    means = [
        " / ".join(
            f"{100 * np.mean([h[f'{m:g}'][k] for h in stats.values()]):.0f}"
            for k in ("lost", "largest_piece", "free")
        )
        + " %"
        for m in MPPS
    ]
    print("| mean | " + " | ".join(means) + " |")
    print("| Gibson house (issue 8) | 6 / 100 / 40 % | 6 / 100 / 36 % | 19 / 100 / 44 % |")


if __name__ == "__main__":
    main()

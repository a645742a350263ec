"""What drives Task CG's numbers: CMN's and RMN's success against wall thickness, door width and
house area, under the authors' protocol (point-sampled maps, their RMN and SPL).

    python scripts/sensitivity.py [--episodes 20] [--houses N] [--variants N] [--json]

``--json`` prints ``variants`` (per variant and house: the navigable area and each method's SR
per MPP), ``episodes``, ``seed``, ``seconds`` and ``made_by``; ``scripts/results_page.py
--sensitivity FILE PAGE`` writes the results page's table from that object.

Each variant rebuilds the nine test houses from their seeds with other dimensions
(:class:`cmn_taichi.scene.layout.HouseStyle`), one factor at a time, and runs the same seeded
episodes per house and MPP; house area is read off the default variant, house by house. A
reader sees which facts of a home move the table, which is what the houses should be calibrated
to (facts of real homes, never the success rates).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

MPPS = (0.3, 0.4, 0.5)
METHODS = ("cmn", "rmn")


def variants():
    from cmn_taichi.scene.layout import HouseStyle

    return {
        "real homes (the fixed set)": HouseStyle(),
        "inner walls 0.10 m": HouseStyle(inner_wall=(0.1, 0.1)),
        "inner walls 0.15 m": HouseStyle(inner_wall=(0.15, 0.15)),
        "doors 0.80-1.00 m": HouseStyle(door_width=(0.8, 1.0)),
        "hallways 1.2-1.6 m": HouseStyle(hallway_width=(1.2, 1.6)),
    }


def evaluate_house(name: str, style, episodes: int, seed: int) -> dict:
    """SR per method and MPP on one house built to ``style``, and its navigable area."""
    from cmn_taichi.evaluation.runs import build_run, episode_set
    from cmn_taichi.scene.houses import generate_house, house_seed
    from cmn_taichi.scene.loading import mesh_from_scene
    from cmn_taichi.sim.world import World

    house = generate_house(house_seed(name), name, style)
    world = World(name, mesh_from_scene(house.scene, up="z", source=name))
    out = {"area": float(world.space.navigable.sum() * world.space.spec.cell_size**2)}
    for mpp in MPPS:
        chosen = episode_set(world, "CG", mpp, episodes, seed)
        for method in METHODS:
            results = build_run(world, "CG", method, mpp, episodes=chosen, seed=seed).run()
            out[f"{method} {mpp:g}"] = float(np.mean([r.success for r in results]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=20, help="per house and MPP")
    parser.add_argument(
        "--houses", type=int, default=None, help="the first N test houses (default all)"
    )
    parser.add_argument(
        "--variants", type=int, default=None, help="the first N variants (default all)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    from tqdm import tqdm

    from cmn_taichi.runtime import init_taichi
    from cmn_taichi.scene.houses import house_names

    began = time.perf_counter()
    init_taichi("cpu")
    houses = house_names("test")[: args.houses]
    styles = dict(list(variants().items())[: args.variants])
    report = {}
    with tqdm(total=len(styles) * len(houses), desc="sensitivity", disable=args.json) as bar:
        for label, style in styles.items():
            report[label] = {}
            for name in houses:
                report[label][name] = evaluate_house(name, style, args.episodes, args.seed)
                bar.update(1)
    if args.json:
        from cmn_taichi.provenance import made_by

        seconds = round(time.perf_counter() - began, 1)
        summary = {"variants": report, "episodes": args.episodes, "seed": args.seed}
        print(json.dumps({**summary, "seconds": seconds, "made_by": made_by()}, indent=2))
        return
    print(variant_table(report))
    default = next(iter(report.values()))
    by_area = sorted(default.items(), key=lambda item: item[1]["area"])
    print("\n| house (default) | navigable area | " + " | ".join(COLUMNS) + " |")
    print("|---|---:|" + "---:|" * len(COLUMNS))
    for name, h in by_area:
        cells = " | ".join(f"{100 * h[c]:.0f}%" for c in COLUMNS)
        print(f"| {name} | {h['area']:.0f} m² | {cells} |")
    print(area_correlations(report))


COLUMNS = [f"{m} {mpp:g}" for m in METHODS for mpp in MPPS]


def variant_table(report: dict) -> str:
    """SR per variant, method and MPP, averaged over the houses, as a markdown table."""
    labels = [f"{m.upper()} {mpp:g} SR" for m in METHODS for mpp in MPPS]
    lines = ["| Houses built with | " + " | ".join(labels) + " |"]
    lines.append("|---|" + "---:|" * len(COLUMNS))
    for label, by_house in report.items():
        means = [np.mean([h[c] for h in by_house.values()]) for c in COLUMNS]
        lines.append(f"| {label} | " + " | ".join(f"{100 * v:.1f}%" for v in means) + " |")
    return "\n".join(lines)


def area_correlations(report: dict) -> str:
    """The correlation of each method's SR per MPP with the houses' navigable area, on the
    first variant's houses (the fixed set)."""
    default = next(iter(report.values()))
    areas = np.array([h["area"] for h in default.values()])
    parts = []
    for c in COLUMNS:
        rates = np.array([h[c] for h in default.values()])
        r = np.corrcoef(areas, rates)[0, 1] if rates.std() > 0 else float("nan")
        parts.append(f"{c} {r:+.2f}")
    return "correlation of SR with navigable area: " + ", ".join(parts)


if __name__ == "__main__":
    main()

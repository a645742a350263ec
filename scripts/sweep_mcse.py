"""MCSE's parameters, swept: success rate against the particle count and the scale walk, one
line per setting, on the validation houses (never the test houses the tables report).

    python scripts/sweep_mcse.py [--episodes 20] [--task CG] [--particles 1000,4000,16000]
                                 [--scale-walks 0,0.02,0.05] [--json]

Each setting runs the same seeded episodes per house and MPP (0.3, 0.4, 0.5) as ``evaluate``
would, with the other parameters at their defaults (:class:`cmn_taichi.config.MCSEConfig`).
Task CG (true local crops) isolates the filter from the predictor; ``--task CI`` sweeps with
the bundled local-occupancy models instead, about thirty times slower.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import replace

import numpy as np

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

MPPS = (0.3, 0.4, 0.5)
PARTICLES = (1000, 4000, 16000)
SCALE_WALKS = (0.0, 0.02, 0.05)


def success_rate(config, worlds, episodes: int, task: str, seed: int = 0) -> dict:
    """SR per MPP of MCSE with ``config``, averaged over ``worlds`` (paper V-B)."""
    from cmn_taichi.config import RunConfig
    from cmn_taichi.evaluation.runs import build_run, episode_set

    configs = RunConfig(mcse=config)
    rates = {}
    for mpp in MPPS:
        per_house = []
        for world in worlds:
            chosen = episode_set(world, task, mpp, episodes, seed, configs)
            run = build_run(world, task, "mcse", mpp, configs, episodes=chosen, seed=seed)
            per_house.append(np.mean([r.success for r in run.run()]))
        rates[f"{mpp:g}"] = float(np.mean(per_house))
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="per house and MPP")
    parser.add_argument("--task", choices=("CG", "CI"), default="CG")
    parser.add_argument(
        "--particles", default=",".join(map(str, PARTICLES)), help="particle counts to sweep"
    )
    parser.add_argument(
        "--scale-walks", default=",".join(map(str, SCALE_WALKS)), help="scale walks to sweep"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()

    from cmn_taichi.config import MCSEConfig
    from cmn_taichi.runtime import init_taichi
    from cmn_taichi.scene.houses import house_names
    from cmn_taichi.sim.world import load_world

    init_taichi("cpu")
    worlds = [load_world(name) for name in house_names("val")]
    rows = []
    if not args.json:
        print(
            f"MCSE, Task {args.task}, {len(worlds)} validation houses x {args.episodes} episodes",
            flush=True,
        )
        print(f"{'particles':>9} {'scale walk':>10}   " + "   ".join(f"MPP {m:g}" for m in MPPS))
    for particles in (int(n) for n in args.particles.split(",")):
        for walk in (float(w) for w in args.scale_walks.split(",")):
            config = replace(MCSEConfig(), particles=particles, scale_walk=walk)
            start = time.perf_counter()
            rates = success_rate(config, worlds, args.episodes, args.task)
            row = {"particles": particles, "scale_walk": walk, "sr": rates}
            row["seconds"] = time.perf_counter() - start
            rows.append(row)
            if not args.json:
                cells = "   ".join(f"{100 * rates[f'{m:g}']:6.1f}%" for m in MPPS)
                default = "  <- default" if config == MCSEConfig() else ""
                print(
                    f"{particles:>9} {walk:>10.2f}   {cells}  ({row['seconds']:.0f} s){default}",
                    flush=True,
                )
    if args.json:
        print(json.dumps({"task": args.task, "episodes": args.episodes, "rows": rows}))


if __name__ == "__main__":
    main()

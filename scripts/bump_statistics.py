"""How often a forward step is blocked, by what the coarse map shows ahead: the facts behind
``cmn-bump``'s evidence (:class:`cmn_taichi.config.BumpConfig`).

    python scripts/bump_statistics.py [--split train] [--poses 20000] [--mpp 0.3,0.4,0.5] [--json]

At uniformly drawn navigable poses of the split's houses (every heading alike), the robot takes
one move_forward with the simulator's own motion (sliding along walls, as Habitat's agents do);
the step is blocked where it moved less than half of its 0.15 m, as the env's bump sensor says.
Each pose is counted by the coarse-map cell it stands in and whether the next cell along its
heading is free. The ratio P(blocked | next cell free) / P(blocked | next cell occupied) is the
factor a bump multiplies the belief of free-ahead cells by. Houses of the training split only:
the test houses are never looked at.
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

import numpy as np  # noqa: E402

from cmn_taichi.actions import MOVE_FORWARD, STEP  # noqa: E402
from cmn_taichi.config import EnvConfig  # noqa: E402
from cmn_taichi.maps.coarse import robot_cells  # noqa: E402
from cmn_taichi.scene.houses import house_names  # noqa: E402
from cmn_taichi.sim.episodes import EpisodeSampler  # noqa: E402
from cmn_taichi.sim.world import load_world  # noqa: E402


def counts(world, mpp: float, poses: int, rng: np.random.Generator) -> np.ndarray:
    """[[blocked, steps] with the next cell free, [blocked, steps] with it occupied]."""
    coarse_map = world.coarse_map(mpp)
    motion = EpisodeSampler(world, coarse_map, EnvConfig()).motion
    cells = world.navigable_cells[rng.integers(len(world.navigable_cells), size=poses)]
    spec = world.space.spec
    x, y = spec.cell_to_world(cells[:, 0], cells[:, 1])
    jitter = (rng.random((poses, 2)) - 0.5) * spec.cell_size
    xy = np.column_stack([x, y]) + jitter
    headings = rng.integers(4, size=poses)
    moved, _ = motion.apply(xy, headings, np.full(poses, MOVE_FORWARD))
    blocked = np.linalg.norm(moved - xy, axis=1) < 0.5 * EnvConfig.forward_step
    at = robot_cells(coarse_map.spec, xy)
    ahead = at + STEP[headings]
    rows, cols = coarse_map.grid.shape
    inside = (ahead[:, 0] >= 0) & (ahead[:, 0] < rows) & (ahead[:, 1] >= 0) & (ahead[:, 1] < cols)
    free = np.zeros(poses, bool)
    free[inside] = coarse_map.grid[ahead[inside, 0], ahead[inside, 1]] == 0
    return np.array(
        [[np.sum(blocked & free), np.sum(free)], [np.sum(blocked & ~free), np.sum(~free)]]
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="train")
    parser.add_argument("--poses", type=int, default=20000, help="per house and MPP")
    parser.add_argument("--mpp", default="0.3,0.4,0.5")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    mpps = [float(m) for m in args.mpp.split(",")]
    totals = {m: np.zeros((2, 2), np.int64) for m in mpps}
    for name in house_names(args.split):
        world = load_world(name)
        for mpp in mpps:
            rng = np.random.default_rng([args.seed, int(mpp * 1000), len(name), ord(name[-1])])
            totals[mpp] += counts(world, mpp, args.poses, rng)
    report = {}
    for mpp, ((bf, nf), (bo, no)) in totals.items():
        free_rate, occupied_rate = bf / nf, bo / no
        report[f"{mpp:g}"] = {
            "blocked_if_free_ahead": free_rate,
            "blocked_if_occupied_ahead": occupied_rate,
            "ratio": free_rate / occupied_rate,
            "steps_free_ahead": int(nf),
            "steps_occupied_ahead": int(no),
        }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print("| MPP | P(blocked, next free) | P(blocked, next occupied) | ratio | steps |")
    print("|---|---:|---:|---:|---:|")
    for mpp, r in report.items():
        steps = r["steps_free_ahead"] + r["steps_occupied_ahead"]
        print(
            f"| {mpp} | {r['blocked_if_free_ahead']:.3f} | {r['blocked_if_occupied_ahead']:.3f} | "
            f"{r['ratio']:.3f} | {steps:,} |"
        )


if __name__ == "__main__":
    main()

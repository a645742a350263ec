"""How a step's cost grows with the map: CMN in Task CG and Task CI on worlds of about 30², 100²,
300² and 1,000² coarse cells, at batch 1 and 32, each stage timed apart, with the per-episode
set-up and the memory per robot.

    python scripts/bench_scale.py [--sizes 30,100,300,1000] [--batches 1,32] [--mpp 0.3]
                                  [--steps 20] [--rounds 3] [--threads 2] [--json]

A world of side S cells is test_00 tiled k x k times (k = S MPP / the house's side: one house,
then 3 x 3, 10 x 10 and 33 x 33 houses; the houses are closed, so episodes stay within one, as
trips do between the rooms of a floor), which keeps the rooms and walls of a real home at every
size while the map, the belief and the mesh grow. Episodes start and end in random houses'
rooms; each batch runs ``--steps`` lockstep steps after a warm-up, ``--rounds`` times, and
reports medians per agent-step:

- ``transition``, ``likelihood``, ``estimate``: the localizer's predict, correct and location
  estimate (one belief per robot over the whole map);
- ``plan``: the heuristic path's next cell and the lookahead tree;
- ``observe``: Task CG's 3 x 3 crop, or Task CI's panorama (the ray caster on the tiled mesh)
  and the local-occupancy predictor; ``env``: the rest of the environment's step;
- ``setup``: per episode, starting its belief and the shortest paths from its goal on the
  coarse map (Dijkstra), timed apart from the steps;
- ``memory_per_robot``: the process's resident memory at batch B minus at batch 1, over B - 1,
  after a step, in bytes.

The ratio columns divide each stage's time by the smallest map's and by the growth of the cell
count: at most 1 means the stage grows no faster than the cells. ``--json`` prints each figure
keyed by task, cell count and batch.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import time
from collections import defaultdict

import numpy as np

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")

HOUSE = "test_00"


def tiled_world(side: int, mpp: float):
    """test_00 tiled k x k times so that its MPP map is about ``side`` cells across: its mesh
    and its navigable grid repeated at one pitch (a whole number of fine cells), the
    navigable space of every house kept (each house a closed flat of one floor)."""
    from cmn_taichi.grid import GridSpec
    from cmn_taichi.scene.navigable import NavigableSpace
    from cmn_taichi.sim.world import World, load_world

    house = load_world(HOUSE)
    space, mesh = house.space, house.mesh
    rows, cols = space.navigable.shape
    k = max(1, round(side * mpp / float(np.sqrt(rows * cols) * space.spec.cell_size)))
    cell = space.spec.cell_size
    pitch = np.array([cols * cell, rows * cell])  # one house's grid beside the next

    def tile(grid: np.ndarray) -> np.ndarray:
        return np.tile(grid, (k, k))

    spec = space.spec
    tiled_spec = GridSpec(
        spec.origin_x, spec.origin_y + (k - 1) * rows * cell, cell, k * rows, k * cols
    )
    grids = (space.floor, space.obstacles, space.free, space.navigable)
    tiled_space = NavigableSpace(tiled_spec, space.floor_height, *map(tile, grids))
    copies = [(i, j) for i in range(k) for j in range(k)]
    shifts = np.array([[i * pitch[0], j * pitch[1], 0.0] for i, j in copies], np.float32)
    v = len(mesh.vertices)
    tiled = dataclasses.replace(
        mesh,
        vertices=np.concatenate([mesh.vertices + s for s in shifts]),
        faces=np.concatenate([mesh.faces + n * v for n in range(len(copies))]),
        vertex_colors=np.tile(mesh.vertex_colors, (len(copies), 1)),
        uv=np.tile(mesh.uv, (len(copies), 1)),
        face_materials=np.tile(mesh.face_materials, len(copies)),
        source=f"{HOUSE} tiled {k} x {k}",
    )
    world = World(f"{HOUSE}x{k}", tiled)
    world.__dict__["space"] = tiled_space  # what the cached property would compute, per house
    return world, k, (house, pitch)


def episodes_in_houses(world, house_and_pitch, k: int, count: int, seed: int):
    """``count`` episodes, each from a navigable point of a random house to another of the same
    house (l and d the straight line: the steps, not the scores, are timed)."""
    from cmn_taichi.sim.episodes import Episode, Pose

    house, pitch = house_and_pitch
    rng = np.random.default_rng(seed)
    cells = house.navigable_cells
    spec = house.space.spec
    episodes = []
    while len(episodes) < count:
        i, j = rng.integers(k, size=2)
        a, b = cells[rng.integers(len(cells), size=2)]
        (ax, ay), (bx, by) = spec.cell_to_world(*a), spec.cell_to_world(*b)
        start = (float(ax + i * pitch[0]), float(ay + j * pitch[1]))
        goal = (float(bx + i * pitch[0]), float(by + j * pitch[1]))
        far = float(np.hypot(start[0] - goal[0], start[1] - goal[1]))
        if far > 1.0 and world.space.is_navigable(*start) and world.space.is_navigable(*goal):
            episodes.append(Episode(Pose(*start, int(rng.integers(4))), goal, far, far))
    return episodes


def _resident_bytes() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def measure(world, task: str, mpp: float, episodes, steps: int, rounds: int, model) -> dict:
    """Median milliseconds per agent-step of each stage, and of the per-episode set-up."""
    from cmn_taichi.evaluation.runs import build_run
    from cmn_taichi.evaluation.stages import Stages

    batch = len(episodes)
    built = build_run(world, task, "cmn", mpp, episodes=episodes, seed=0, models=model)
    env, agent = built.env, built.agent
    slots = np.arange(batch)
    per_round: dict[str, list[float]] = defaultdict(list)
    resident = 0
    for round_index in range(rounds + 1):  # the first a warm-up: kernels compile, BVH builds
        observations, info = env.reset(options={"episodes": episodes})
        agent.reset(env.coarse_map, batch)
        start = time.perf_counter()
        agent.start(slots, info["goal_cell"], built.rngs)
        setup = (time.perf_counter() - start) / batch
        stages = Stages()
        stages.wrap(agent.planner, "next_cell", "plan")
        stages.wrap(agent.planner, "actions", "plan")
        stages.wrap(agent.localizer, "predict", "transition")
        stages.wrap(agent.localizer, "correct", "likelihood")
        stages.wrap(agent.localizer, "estimate", "estimate")
        stages.wrap(agent, "occupancy", "observe")
        for sensor in env.sim.sensors:
            stages.wrap(sensor, "observe", "observe")
        step = env.step

        def timed_step(actions, step=step, stages=stages):
            began = time.perf_counter()
            observed = stages.seconds["observe"]
            try:
                return step(actions)
            finally:
                inside = stages.seconds["observe"] - observed
                stages.seconds["env"] += time.perf_counter() - began - inside

        env.step = timed_step
        active = np.ones(batch, bool)
        agent_steps = 0
        for _ in range(steps):
            actions = agent.act(observations, active)
            agent_steps += int(active.sum())
            observations, _, terminated, truncated, _ = env.step(actions)
            active &= ~(terminated | truncated)
            if not active.any():
                break
        env.step = step
        resident = _resident_bytes()
        if round_index == 0:
            continue
        for stage, seconds in stages.seconds.items():
            per_round[stage].append(1e3 * seconds / agent_steps)
        per_round["setup"].append(1e3 * setup)
    figures = {stage: 0.0 for stage in STAGES}  # a stage never run (no forward step) cost 0
    figures.update({stage: float(np.median(values)) for stage, values in per_round.items()})
    figures["step"] = sum(v for k, v in figures.items() if k != "setup")
    return {"ms": figures, "resident": resident, "cells": int(env.coarse_map.grid.size)}


STAGES = ("transition", "likelihood", "estimate", "plan", "observe", "env", "step", "setup")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="30,100,300,1000", help="map sides [cells]")
    parser.add_argument("--batches", default="1,32")
    parser.add_argument("--tasks", default="CG,CI")
    parser.add_argument("--mpp", type=float, default=0.3)
    parser.add_argument("--steps", type=int, default=20, help="lockstep steps per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()

    import torch

    from cmn_taichi.perception.checkpoint import find
    from cmn_taichi.runtime import init_taichi

    torch.set_num_threads(args.threads)
    init_taichi("cpu", num_threads=args.threads)
    model = find(args.mpp)
    batches = [int(b) for b in args.batches.split(",")]
    report: dict = {"mpp": args.mpp, "threads": args.threads, "house": HOUSE, "worlds": {}}
    results: dict = {task: {} for task in args.tasks.split(",")}
    for side in (int(s) for s in args.sizes.split(",")):
        began = time.perf_counter()
        world, k, house = tiled_world(side, args.mpp)
        cells = int(world.coarse_map(args.mpp).grid.size)
        build = time.perf_counter() - began
        report["worlds"][str(cells)] = {
            "tiles": f"{k} x {k}",
            "shape": list(world.coarse_map(args.mpp).grid.shape),
            "triangles": int(len(world.mesh.faces)),
            "fine_cells": int(world.space.navigable.size),
            "build_s": build,
        }
        for task in results:
            rows = {}
            base = 0
            for batch in batches:
                episodes = episodes_in_houses(world, house, k, batch, args.seed)
                figures = measure(world, task, args.mpp, episodes, args.steps, args.rounds, model)
                if batch == batches[0]:
                    base = figures["resident"]
                rows[str(batch)] = figures["ms"]
                if batch != batches[0]:
                    extra = (figures["resident"] - base) / (batch - batches[0])
                    rows[str(batch)]["memory_per_robot"] = float(extra)
            results[task][str(cells)] = rows
        if not args.json:
            print(f"built {cells:,} cells ({k} x {k} houses) in {build:.1f} s", flush=True)
    report["ms_per_agent_step"] = results
    report["growth"] = growth(results)
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print_tables(report, batches)


def growth(results: dict) -> dict:
    """Each stage's time over the smallest map's, divided by the cells' growth: at most 1 where
    the stage grows no faster than the cells."""
    out: dict = {}
    for task, by_cells in results.items():
        sizes = sorted(by_cells, key=int)
        first = sizes[0]
        out[task] = {}
        for cells in sizes[1:]:
            scale = int(cells) / int(first)
            out[task][cells] = {
                batch: {
                    stage: by_cells[cells][batch][stage] / by_cells[first][batch][stage] / scale
                    for stage in STAGES
                    if by_cells[first][batch].get(stage)
                }
                for batch in by_cells[cells]
            }
    return out


def print_tables(report: dict, batches: list[int]) -> None:
    print(f"CMN at MPP {report['mpp']:g}, {report['threads']} threads, ms per agent-step")
    for task, by_cells in report["ms_per_agent_step"].items():
        for batch in map(str, batches):
            print(f"\nTask {task}, batch {batch}")
            print("| cells | " + " | ".join(STAGES) + " | memory / robot |")
            print("|---:|" + "---:|" * (len(STAGES) + 1))
            for cells in sorted(by_cells, key=int):
                row = by_cells[cells][batch]
                memory = row.get("memory_per_robot")
                shown = "" if memory is None else f"{memory / 2**20:.1f} MiB"
                values = " | ".join(f"{row.get(s, 0.0):.3f}" for s in STAGES)
                print(f"| {int(cells):,} | {values} | {shown} |")
            print("\ngrowth over the smallest map / growth of the cells (at most 1: linear)")
            for cells, by_batch in report["growth"][task].items():
                ratios = by_batch[batch]
                shown = ", ".join(f"{s} {ratios[s]:.2f}" for s in STAGES if s in ratios)
                print(f"  {int(cells):,} cells: {shown}")
    print("\nworlds:", json.dumps(report["worlds"]))


if __name__ == "__main__":
    main()

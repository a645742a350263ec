"""``navigate``: the robot, step by step, in a house it has never seen, with the map it is given;
the episode as a figure (like the paper's Fig. 5), an animation and a JSON record."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from cmn_taichi.actions import ACTION_NAMES
from cmn_taichi.cli.common import (
    OldSpelling,
    add_arch_option,
    add_coarse_options,
    add_floor_height_option,
    add_force_flag,
    add_house_argument,
    add_json_flag,
    add_method_options,
    add_navmesh_options,
    add_own_map_options,
    add_sketch_style_option,
    add_up_flag,
    coarse_config,
    emit,
    house_of,
    integer,
    navigable_config,
    note_navmesh,
    number,
    parse_pose,
    parse_xy,
    run_config,
    seed_number,
)
from cmn_taichi.config import (
    HD_MPP,
    MAX_FIRST,
    TASKS,
    TYPICAL_EPISODE,
    NavigableConfig,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import METHODS
from cmn_taichi.scene.mesh import mesh_frame

DEFAULT_MPP = 0.3
MAX_MPP = 2.0  # a coarser cell holds a whole room: no map to localise on
MAX_EPISODES = 1000


def register(subparsers) -> None:
    from cmn_taichi.maps.hand_drawn import MAX_CELLS, MIN_CELLS

    parser = subparsers.add_parser(
        "navigate",
        help="run the robot with a coarse map, step by step, and draw what it did",
        description="Drop the robot in a house it has never seen, give it the house's coarse map "
        "with the goal marked, and run it to the goal (or 500 steps), printing every step. "
        "Writes, per episode, a JSON record of every step, a figure of the trajectory and the "
        "belief (like the paper's Fig. 5) and an animation (GIF, and MP4 where OpenCV can "
        "encode it) to --out. With no options: the bundled unseen house test_00, its coarse map "
        "at MPP 0.3, Task CI with the bundled model, CMN, seed 0. With --hand-drawn, your "
        "drawing of the house instead (Task HD).",
    )
    where = parser.add_argument_group("the house and its map")
    add_house_argument(where, old_mesh=True)
    add_up_flag(where)
    add_floor_height_option(where)
    add_navmesh_options(where)
    add_own_map_options(where)
    where.add_argument(
        "--mpp",
        type=number(NavigableConfig.cell_size, MAX_MPP),
        default=None,
        help=f"metres per coarse cell, {NavigableConfig.cell_size:g} to {MAX_MPP:g} (default "
        f"{DEFAULT_MPP}, or what --coarse-map's sidecar or yaml says)",
    )
    add_coarse_options(where)
    where.add_argument(
        "--hand-drawn",
        type=Path,
        default=None,
        metavar="IMAGE",
        help="a photo or scan of your drawing of the house (JPG/PNG, north up; a red mark is "
        "the goal), imported as `maps import` does, or the grid (.npy) `maps import` wrote of "
        "it (after your corrections: give the goal with --goal-cell), stretched over the "
        "house's navigable bounds for the evaluator: Task HD (default: none; Task HD without "
        "it draws a generated house's map with `houses sketch`)",
    )
    add_sketch_style_option(where)
    where.add_argument(
        "--cells",
        type=integer(MIN_CELLS, MAX_CELLS, "a sketch holds no finer detail"),
        default=None,
        help=f"--hand-drawn: cells on the drawing's long side (default: cells of {HD_MPP:g} m "
        "on average over the house)",
    )

    what = parser.add_argument_group("the episode")
    what.add_argument(
        "--task",
        choices=TASKS,
        default=None,
        help="CG: the true 3 x 3 crop of the map is observed; CI: the local occupancy is "
        "predicted from the panorama; HD: CI with a hand-drawn map (default CI, to show a "
        "panorama-reading robot, where evaluate's is CG, the cheapest; HD with --hand-drawn; "
        "CG with --metric-map, which has nothing to render)",
    )
    what.add_argument(
        "--method",
        choices=[name for name, spec in METHODS.items() if "CI" in spec.tasks],
        default="cmn",
        help="; ".join(
            f"{name}: {spec.help}" for name, spec in METHODS.items() if "CI" in spec.tasks
        )
        + " (default %(default)s)",
    )
    what.add_argument(
        "--model",
        type=Path,
        default=None,
        help="Tasks CI and HD: the local-occupancy checkpoint for the map's MPP (Task HD: "
        f"{HD_MPP:g}; rmn-step-model: 0.15) (default: the bundled one)",
    )
    what.add_argument(
        "--start",
        default=None,
        metavar="X,Y,HEADING",
        help="start pose: metres, metres, degrees counter-clockwise from east (0, 90, 180 or "
        "270) (default: drawn from the seed)",
    )
    what.add_argument("--goal", default=None, metavar="X,Y", help="goal [m] (default: drawn)")
    what.add_argument(
        "--goal-cell",
        default=None,
        metavar="ROW,COL",
        help="the goal as a cell of the coarse map (row 0 north, column 0 west): the navigable "
        "point of the cell nearest its centre (default: drawn)",
    )
    what.add_argument(
        "--episodes",
        type=integer(1, MAX_EPISODES),
        default=1,
        help="episodes, run in lockstep (default %(default)s)",
    )
    what.add_argument(
        "--episode",
        type=integer(0, MAX_FIRST),
        default=None,
        metavar="K",
        help="the first episode's index: episodes K .. K + --episodes - 1 of `evaluate` with "
        f"the same seed and settings, step for step (default 0; with no house, map, task, MPP, "
        f"seed, start, goal or --episodes given, {TYPICAL_EPISODE}: the default house's typical "
        "episode)",
    )
    what.add_argument(
        "--seed",
        type=seed_number,
        default=0,
        help="seed of the episodes and of the method's draws; episode i is episode i of "
        "`evaluate` with this seed (default %(default)s)",
    )
    add_arch_option(what)
    add_method_options(parser.add_argument_group("the method and the robot"))

    out = parser.add_argument_group("output")
    out.add_argument(
        "--out", type=Path, default=Path("cmn_output"), help="output folder (default %(default)s)"
    )
    out.add_argument(
        "--figures",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="a figure and an animation of each episode; --no-figures: the JSON records only, "
        "faster (default: figures)",
    )
    add_force_flag(
        out, "replace this command's files in --out where they exist (others are left alone)"
    )
    out.add_argument("--overwrite", action=OldSpelling, new="--force", flag=True, dest="force")
    add_json_flag(out)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmn_taichi.evaluation.navigation import Navigation, outcome
    from cmn_taichi.runtime import init_taichi

    began = time.perf_counter()
    navigation = Navigation(spec_of(args))
    files = navigation.output_files(args.out, args.figures, args.force)  # before any work
    navigation.prepare()
    world = navigation.world
    note_navmesh(world)
    for warning in navigation.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    frame, frame_text = mesh_frame(world.mesh) if world.mesh is not None else ({}, "")
    if frame_text and not args.json:
        print(f"{world.name}: {frame_text}")
    init_taichi(args.arch)
    runs = navigation.run(
        args.figures, lambda steps: _Progress(world, steps, args.episodes, args.json)
    )
    records = navigation.records(runs)
    written = navigation.write(records, runs, files)
    seconds = time.perf_counter() - began
    lines = [outcome(r) for r in records]
    lines.append(f"wrote {', '.join(str(p) for p in written)} in {seconds:.0f} s")
    summary = {
        "episodes": records,
        "files": [str(p) for p in written],
        "mesh": frame,
        "seconds": seconds,
    }
    emit(args, summary, lines)
    return 0


def spec_of(args: argparse.Namespace):
    """The navigation that ``args`` asks for, checked."""
    from cmn_taichi.evaluation.navigation import NavigationSpec
    from cmn_taichi.sim.world_spec import WorldSpec

    house = house_of(args)
    if house is not None and args.metric_map is not None:
        raise CmnError("give a house or --metric-map, not both")
    goal_cell = None
    if args.goal_cell is not None:
        try:
            row, col = (int(v) for v in args.goal_cell.split(","))
        except ValueError:
            raise CmnError(
                f"--goal-cell must be ROW,COL (whole numbers), got {args.goal_cell!r}"
            ) from None
        goal_cell = (row, col)
    world = WorldSpec(
        house,
        args.metric_map,
        up=args.up,
        units=args.units,
        navigable=navigable_config(args),
        coarse=coarse_config(args),
        navmesh=args.navmesh,
        find_navmesh=not args.no_navmesh,
        inflate=args.inflate,
        deskew=args.deskew,
        coarse_map=args.coarse_map,
        map_origin=parse_xy(args.map_origin, "--map-origin"),
    )
    return NavigationSpec(
        world,
        args.task,
        args.method,
        args.mpp,
        episodes=args.episodes,
        first=_first_episode(args),
        seed=args.seed,
        run=run_config(args),
        model=args.model,
        start=None if args.start is None else parse_pose(args.start, "--start"),
        goal=parse_xy(args.goal, "--goal"),
        goal_cell=goal_cell,
        drawing=args.hand_drawn,
        drawing_cells=args.cells,
        sketch_style=args.sketch_style,
    )


def _first_episode(args: argparse.Namespace) -> int:
    """--episode, or where the user chose nothing of the episode, the typical one."""
    if args.episode is not None:
        return args.episode
    given = [args.house, args.mesh, args.metric_map, args.coarse_map, args.hand_drawn, args.task]
    given += [args.mpp, args.start, args.goal, args.goal_cell]
    untouched = all(v is None for v in given) and args.seed == 0 and args.episodes == 1
    return TYPICAL_EPISODE if untouched else 0


class _Progress:
    """A line per step for one episode; a progress bar of finished episodes for several (a
    recorder, after ``steps``, which it reads)."""

    def __init__(self, world, steps, episodes: int, quiet: bool):
        from tqdm import tqdm

        self.world, self.steps, self.quiet = world, steps, quiet
        self.bar = None
        if episodes > 1:
            self.bar = tqdm(total=episodes, desc="navigate", unit="episode", disable=quiet)

    def reset(self, count: int) -> None:
        pass

    def begin(self, episodes, slots, observations, info, agent) -> None:
        if self.bar is None and not self.quiet:
            x, y, heading = info["pose"][slots[0]]
            x, y = self.world.to_file_frame(x, y)
            print(f"start at ({x:.2f}, {y:.2f}) facing {_HEADINGS[int(heading)]}", flush=True)

    def record(self, episodes, slots, observations, info, agent, actions, ended) -> None:
        if self.bar is not None:
            self.bar.update(int(np.sum(ended)))
            if np.any(ended) and self.bar.n == self.bar.total:
                self.bar.close()
            return
        if self.quiet or not len(episodes):
            return
        step = self.steps.steps[0][-1]
        belief = ""
        if step.estimate is not None:
            belief = f"  belief peak {step.belief_peak:.3f} at {tuple(step.estimate)}"
        print(
            f"step {len(self.steps.steps[0]):3d}  {ACTION_NAMES[step.action]:<12}{belief}  "
            f"{step.distance:5.2f} m to the goal",
            flush=True,
        )


_HEADINGS = ("east", "north", "west", "south")

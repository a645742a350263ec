"""``navigate``: the robot, step by step, in a house it has never seen, with the map it is given;
the episode as a figure (like the paper's Fig. 5), an animation and a JSON record."""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cmn_taichi.actions import ACTION_NAMES
from cmn_taichi.cli.common import (
    add_coarse_options,
    add_floor_height_option,
    add_json_flag,
    add_method_options,
    add_metric_map_options,
    add_navmesh_options,
    add_sketch_style_option,
    add_up_flag,
    coarse_config,
    emit,
    heading_index,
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
    IMAGE_TASKS,
    TASKS,
    CoarseMapConfig,
    NavigableConfig,
    RunConfig,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import METHODS
from cmn_taichi.evaluation.spec import check_methods
from cmn_taichi.folders import check_output_folder
from cmn_taichi.runtime import ARCHS
from cmn_taichi.scene.mesh import mesh_frame

if TYPE_CHECKING:
    from cmn_taichi.evaluation.recorders import Step
    from cmn_taichi.evaluation.runner import EpisodeResult

DEFAULT_MPP = 0.3
MAX_MPP = 2.0  # a coarser cell holds a whole room: no map to localise on
MAX_EPISODES = 1000
MAX_TREE_DEPTH = 8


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
    where.add_argument(
        "--mesh",
        default=None,
        help="a .glb/.gltf/.obj/.ply house, or a bundled house name (default test_00)",
    )
    add_up_flag(where)
    add_floor_height_option(where)
    add_navmesh_options(where)
    where.add_argument(
        "--metric-map",
        type=Path,
        default=None,
        help="a metric map instead of a mesh (a ROS map_server .yaml, or a .npy/.png with its "
        ".json sidecar): a 2-D world, Task CG only (default: none)",
    )
    add_metric_map_options(where)
    where.add_argument(
        "--coarse-map",
        type=Path,
        default=None,
        help="your own coarse map (.npy / .png / ROS .yaml; 1 or black = occupied) (default: "
        "the one made from the house)",
    )
    where.add_argument(
        "--map-origin",
        default=None,
        metavar="X,Y",
        help="world position [m] of --coarse-map's top-left corner (default: its sidecar's, "
        "else the north-west corner of the house's navigable bounds)",
    )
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
        "the goal), imported as `maps import` does and stretched over the house's navigable "
        "bounds for the evaluator: Task HD (default: none; Task HD without it draws a "
        "generated house's map with `houses sketch`)",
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
        "predicted from the panorama; HD: CI with a hand-drawn map (default CI; HD with "
        "--hand-drawn; CG with --metric-map, which has nothing to render)",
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
        "--seed",
        type=seed_number,
        default=0,
        help="seed of the episodes and of the method's draws; episode i is episode i of "
        "`evaluate` with this seed (default %(default)s)",
    )
    what.add_argument(
        "--arch", choices=ARCHS, default="cpu", help="Taichi backend (default %(default)s)"
    )
    add_method_options(parser.add_argument_group("the method and the robot"))

    out = parser.add_argument_group("output")
    out.add_argument(
        "--out", type=Path, default=Path("cmn_output"), help="output folder (default %(default)s)"
    )
    out.add_argument(
        "--no-figures", action="store_true", help="write the JSON records only (faster)"
    )
    out.add_argument(
        "--overwrite",
        "--force",
        dest="overwrite",
        action="store_true",
        help="replace this command's files in --out where they exist (others are left alone)",
    )
    add_json_flag(out)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmn_taichi.evaluation.runs import task_map
    from cmn_taichi.runtime import init_taichi

    began = time.perf_counter()
    _check_options(args)
    files = _output_files(args)  # existing outputs are refused here, before any work
    world = _world(args)
    mpp = args.mpp
    coarse_map = task_map(world, args.task, mpp)
    _check_model(args, mpp)  # a checkpoint of another MPP is refused here
    frame, frame_text = mesh_frame(world.mesh) if world.mesh is not None else ({}, "")
    if frame_text and not args.json:
        print(f"{world.name}: {frame_text}")
    init_taichi(args.arch)
    episodes = _episodes(args, world, coarse_map)
    env, runs = _run(args, world, mpp, episodes)
    from cmn_taichi.maps.coarse import NearestFreeCell

    goal_cells = NearestFreeCell(coarse_map)(np.array([e.goal for e in episodes]))
    records = [_record(args, world, goal_cells[i], env, i, run) for i, run in enumerate(runs)]
    written = _write(args, world, env, records, runs, files)
    seconds = time.perf_counter() - began
    lines = [_outcome(r) for r in records]
    lines.append(f"wrote {', '.join(str(p) for p in written)} in {seconds:.0f} s")
    summary = {
        "episodes": records,
        "files": [str(p) for p in written],
        "mesh": frame,
        "seconds": seconds,
    }
    emit(args, summary, lines)
    return 0


def _check_options(args: argparse.Namespace) -> None:
    """Options that contradict each other, refused before anything is read."""
    if args.mesh is not None and args.metric_map is not None:
        raise CmnError("give --mesh or --metric-map, not both")
    if args.task is None:
        args.task = "HD" if args.hand_drawn else "CG" if args.metric_map is not None else "CI"
    if args.task in IMAGE_TASKS and args.metric_map is not None:
        raise CmnError(
            f"Task {args.task} renders panoramas: it needs a mesh, not a metric map (--task CG)"
        )
    sees = METHODS[args.method].sees_images
    if args.model is not None and (args.task not in IMAGE_TASKS or not sees):
        raise CmnError("--model serves Tasks CI and HD with a method that sees (rnd is blind)")
    if args.hand_drawn is not None and args.task != "HD":
        raise CmnError("--hand-drawn hands the robot a drawing: that is Task HD")
    if args.cells is not None and args.hand_drawn is None:
        raise CmnError("--cells sizes a --hand-drawn drawing; give the drawing too")
    if args.sketch_style != "thin" and (args.task != "HD" or args.hand_drawn is not None):
        raise CmnError(
            "--sketch-style is how Task HD draws a generated house's map; give --task HD "
            "without --hand-drawn (your drawing is read whatever its style)"
        )
    if args.task == "HD":
        if args.coarse_map is not None or args.mpp is not None:
            raise CmnError("Task HD hands the robot a drawing; drop --coarse-map and --mpp")
        if coarse_config(args) != CoarseMapConfig():
            raise CmnError("the coarse-map options do not apply to Task HD's drawings")
    if args.goal is not None and args.goal_cell is not None:
        raise CmnError("give --goal or --goal-cell, not both")
    if args.map_origin is not None and args.coarse_map is None:
        raise CmnError("--map-origin places a --coarse-map; give the map too")
    coarse_config(args)  # --threshold / --anchor fit --coarse-method
    check_methods(args.task, (args.method,), run_config(args))


def _world(args: argparse.Namespace):
    """The world (mesh or metric map), handed the user's coarse map if one was given; fixes
    ``args.mpp`` to the map's own where it was not given."""
    from cmn_taichi.sim.world_spec import WorldSpec

    if args.coarse_map is not None and (args.coarse_map.is_dir() or not args.coarse_map.exists()):
        raise CmnError(f"coarse map file not found: {args.coarse_map}")
    own = args.task != "HD" and args.coarse_map is not None
    spec = WorldSpec(
        args.mesh,
        args.metric_map,
        up=args.up,
        units=args.units,
        navigable=navigable_config(args),
        coarse=coarse_config(args),
        navmesh=args.navmesh,
        find_navmesh=not args.no_navmesh,
        inflate=args.inflate,
        coarse_map=args.coarse_map if own else None,
        coarse_map_mpp=args.mpp,
        map_origin=parse_xy(args.map_origin, "--map-origin"),
    )
    world = spec.build()
    note_navmesh(world)
    if args.task == "HD":
        args.mpp = HD_MPP
        return _with_drawing(args, world)
    if own:
        (args.mpp,) = world.own_coarse_map_mpps
    if args.mpp is None:
        args.mpp = DEFAULT_MPP
    return world


def _with_drawing(args: argparse.Namespace, world):
    """``world`` handed the --hand-drawn drawing, whose red mark is the goal unless one is
    given; or, without one, the generated house's drawing (drawn from the seed)."""
    from cmn_taichi.scene.houses import house_names
    from cmn_taichi.sim.drawings import drawing_cells, use_drawing, use_sketch

    if args.hand_drawn is None:
        if world.name not in house_names("all") or args.mesh not in (None, world.name):
            raise CmnError(
                "Task HD without --hand-drawn draws a generated house's map (train_00 .. "
                f"test_08), not {args.mesh}; give your drawing with --hand-drawn"
            )
        return use_sketch(world, args.seed, args.sketch_style)
    from cmn_taichi.maps.hand_drawn import import_drawing, read_image

    photo = read_image(args.hand_drawn)
    x_min, x_max, y_min, y_max = world.space.navigable_bounds()
    cells = args.cells or drawing_cells(x_max - x_min, y_max - y_min)
    imported = import_drawing(photo, cells)
    for warning in imported.warnings:
        print(f"warning: {args.hand_drawn}: {warning}", file=sys.stderr)
    use_drawing(world, imported.grid)
    if "goal" in imported.marks and args.goal is None and args.goal_cell is None:
        args.goal_cell = ",".join(str(v) for v in imported.marks["goal"])
    return world


def _check_model(args: argparse.Namespace, mpp: float) -> None:
    """Refuse a missing local-occupancy model of Tasks CI and HD, or one of another MPP (for
    rmn-step-model, of its 0.15 m cells), before any work."""
    spec = METHODS[args.method]
    if args.task not in IMAGE_TASKS or not spec.sees_images:
        return
    from cmn_taichi.perception.checkpoint import find, load_checked

    model_mpp = spec.model_mpp(mpp, RunConfig())
    load_checked(find(model_mpp, args.model), model_mpp)


def _output_files(args: argparse.Namespace) -> list[dict[str, Path]]:
    """Each episode's output files, none of which may exist unless --overwrite."""
    check_output_folder(args.out)
    files = []
    for i in range(args.episodes):
        paths = {"record": args.out / f"episode_{i:03d}.json"}
        if not args.no_figures:
            paths["figure"] = args.out / f"trajectory_{i:03d}.png"
            paths["gif"] = args.out / f"animation_{i:03d}.gif"
            paths["mp4"] = args.out / f"animation_{i:03d}.mp4"
        files.append(paths)
    existing = [p for paths in files for p in paths.values() if p.exists()]
    if existing and not args.overwrite:
        more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
        raise CmnError(
            f"{existing[0]} exists{more}; pass --overwrite to replace it, or choose another --out"
        )
    folders = [p for p in existing if p.is_dir()]
    if folders:
        raise CmnError(f"{folders[0]} is a folder; choose another --out")
    return files


def _goal_in_cell(world, coarse_map, text: str) -> tuple[float, float]:
    """The world point of ``--goal-cell ROW,COL``: the navigable point of that free cell
    nearest its centre."""
    try:
        row, col = (int(v) for v in text.split(","))
    except ValueError:
        raise CmnError(f"--goal-cell must be ROW,COL (whole numbers), got {text!r}") from None
    spec = coarse_map.spec
    if not (0 <= row < spec.rows and 0 <= col < spec.cols):
        raise CmnError(
            f"--goal-cell ({row}, {col}) is off the map ({spec.rows} rows x {spec.cols} columns)"
        )
    if coarse_map.grid[row, col] != 0:
        raise CmnError(f"--goal-cell ({row}, {col}) is occupied on the map; choose a free cell")
    cells = world.navigable_cells
    fine = world.space.spec
    x, y = fine.cell_to_world(cells[:, 0], cells[:, 1])
    rows, cols = spec.world_to_cell(x, y)
    inside = np.flatnonzero((rows == row) & (cols == col))
    if not inside.size:
        raise CmnError(
            f"--goal-cell ({row}, {col}) is free on the map, but no navigable floor of the house "
            "lies in it"
        )
    cx, cy = spec.cell_to_world(row, col)
    best = inside[np.argmin(np.hypot(x[inside] - cx, y[inside] - cy))]
    return float(x[best]), float(y[best])


def _episodes(args: argparse.Namespace, world, coarse_map):
    """The episodes: drawn from the seed as `evaluate` draws them, with the given start or goal
    kept (positions given in the file's frame)."""
    from cmn_taichi.evaluation.seeds import episode_seed
    from cmn_taichi.sim.episodes import EpisodeSampler, Pose

    start = None
    if args.start is not None:
        x, y, heading = parse_pose(args.start, "--start")
        start_x, start_y = world.from_file_frame(x, y)
        start = Pose(start_x, start_y, heading_index(heading, "--start"))
    goal = parse_xy(args.goal, "--goal")
    if goal is not None:
        goal = world.from_file_frame(*goal)
    elif args.goal_cell is not None:
        goal = _goal_in_cell(world, coarse_map, args.goal_cell)
    rng = np.random.default_rng(episode_seed(args.seed, world.name, args.mpp))
    sampler = EpisodeSampler(world, coarse_map, run_config(args).env)
    return [sampler.sample(rng, start, goal) for _ in range(args.episodes)]


@dataclass
class _Run:
    """One episode as it ran."""

    result: EpisodeResult
    steps: list[Step]
    trajectory: np.ndarray  # (T + 1, 3) x, y, heading
    panoramas: np.ndarray | None  # (T + 1, 4, h, w, 3) seen before each step and after the last


def _run(args, world, mpp: float, episodes) -> tuple[object, list[_Run]]:
    """Run the episodes in lockstep: the env they ran in, and each as it ran."""
    from cmn_taichi.evaluation.recorders import (
        FrameRecorder,
        Recorder,
        StepRecorder,
        TrajectoryRecorder,
    )
    from cmn_taichi.evaluation.runs import build_run

    figures = not args.no_figures and world.mesh is not None
    configs = run_config(args)
    run = build_run(
        world,
        args.task,
        args.method,
        mpp,
        configs,
        episodes=episodes,
        seed=args.seed,
        models=args.model,
        panoramas=figures,
    )
    steps = StepRecorder(arrays=not args.no_figures)
    trajectories = TrajectoryRecorder()
    recorders: list[Recorder] = [
        steps,
        trajectories,
        _Progress(world, steps, len(episodes), args.json),
    ]
    frames = None
    if figures:
        frames = FrameRecorder(("panorama",))
        recorders.append(frames)
    results = run.run(recorders)
    panoramas = [f["panorama"] for f in frames.frames] if frames else [None] * len(episodes)
    runs = zip(results, steps.steps, trajectories.trajectories, panoramas, strict=True)
    return run.env, [_Run(*run) for run in runs]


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


def _record(args, world, goal_cell, env, index: int, run: _Run) -> dict:
    """The JSON record of one episode, positions in the file's frame; ``goal_cell`` is on the
    coarse map given, estimates are cells of the map the method was handed (``estimate_grid``:
    for RMN, the rescaled map)."""

    def in_file(pose) -> list:
        x, y = world.to_file_frame(float(pose[0]), float(pose[1]))
        return [x, y, int(pose[2])]

    result = run.result
    episode = result.episode
    return {
        "house": world.name,
        "task": args.task,
        "method": args.method,
        "mpp": args.mpp,
        "hand_drawn": None if args.hand_drawn is None else str(args.hand_drawn),
        "seed": args.seed,
        "episode": index,
        "start": in_file((episode.start.x, episode.start.y, episode.start.heading)),
        "goal": list(world.to_file_frame(*episode.goal)),
        "goal_cell": [int(v) for v in goal_cell],
        "success": result.success,
        "steps": result.steps,
        "path_length": result.path_length,
        "shortest_path_length": episode.shortest_path_length,
        "geodesic_distance": episode.geodesic_distance,
        "spl": result.spl,
        "final_distance": result.final_distance,
        "final_pose": in_file(run.trajectory[-1]),
        "estimate_grid": env.coarse_map.spec.to_dict(),
        "trajectory": [{**s.to_dict(), "pose": in_file(s.pose)} for s in run.steps],
    }


def _outcome(record: dict) -> str:
    head = f"episode {record['episode']}: "
    if record["success"]:
        return head + (
            f"success in {record['steps']} steps, path {record['path_length']:.2f} m "
            f"(shortest {record['shortest_path_length']:.2f} m), SPL {record['spl']:.2f}"
        )
    return head + (
        f"failure after {record['steps']} steps, {record['final_distance']:.2f} m from the goal"
    )


def _write(args, world, env, records, runs, files) -> list[Path]:
    """Write each episode's record, figure and animation; the files written."""
    from cmn_taichi.files import write_atomically

    args.out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for record, run, paths in zip(records, runs, files, strict=True):
        write_atomically(paths["record"], json.dumps(record, indent=1) + "\n")
        written.append(paths["record"])
        if not args.no_figures:
            written += _pictures(args, world, env, record, run, paths)
    return written


def _pictures(args, world, env, record: dict, run: _Run, paths: dict) -> list[Path]:
    """The trajectory figure and the animation of one episode."""
    from cmn_taichi.evaluation.animation import episode_frames, write_animation
    from cmn_taichi.evaluation.figures import episode_figure

    steps = run.steps
    belief_spec = env.coarse_map.spec if steps and steps[0].belief is not None else None
    estimates = None
    if belief_spec is not None:
        estimates = np.array([s.estimate for s in steps], dtype=np.int64).reshape(-1, 2)
    given = "hand-drawn map" if args.task == "HD" else f"MPP {args.mpp:g}"
    title = f"{args.method.upper()} on {world.name}, Task {args.task}, {given}"
    title += f", episode {record['episode']}"
    final_belief = steps[-1].belief if steps else None
    episode_figure(
        run.result,
        run.trajectory,
        world.metric,
        env.coarse_map,
        final_belief,
        belief_spec,
        title,
        paths["figure"],
        estimates,
    )
    frames = episode_frames(
        steps,
        run.trajectory[-1],
        run.result.episode.goal,
        env.coarse_map,
        belief_spec,
        run.panoramas,
        args.tree_depth,
        title,
        _outcome(record).split(": ", 1)[1].replace(", ", "\n"),
    )
    return [paths["figure"], *write_animation(frames, paths["gif"], paths["mp4"])]

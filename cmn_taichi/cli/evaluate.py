"""``evaluate``: episodes per house and MPP for each method, SR and SPL tables (paper V)."""

from __future__ import annotations

import argparse
import contextvars
import functools
import json
import math
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from cmn_taichi.cli.common import (
    add_coarse_options,
    add_executor_options,
    add_floor_height_option,
    add_force_flag,
    add_json_flag,
    add_metric_map_options,
    add_navmesh_options,
    add_protocol_options,
    add_robot_options,
    add_sketch_style_option,
    add_up_flag,
    check_executor_options,
    check_output_folder,
    check_writable,
    coarse_config,
    emit,
    episode_count,
    integer,
    mesh_frame,
    metric_world,
    mpp_list,
    navigable_config,
    navmesh_args,
    note_navmesh,
    parse_xy,
    protocol_configs,
    robot_config,
    seed_number,
    use_own_coarse_map,
)
from cmn_taichi.config import (
    DEFAULT_MPPS,
    HD_MPP,
    IMAGE_TASKS,
    LIKELIHOODS,
    SPL_REFERENCES,
    TASKS,
    TRANSITION_PS,
    AgentConfig,
    EnvConfig,
    EvaluationConfig,
    RunConfig,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import METHODS, METHODS_VERSION
from cmn_taichi.files import canonical, read_json, shape_error, write_atomically
from cmn_taichi.folders import append_text, hold, holds_files, refuse_links
from cmn_taichi.runtime import ARCHS

VARIANT_FIELDS = (
    "crop_at",
    "cell_offset",
    "path_connectivity",
    "lagged_update",
    "transition_p",
    "actuation_noise",
    "actuation_noise_scale",
    "compass",
    "heading",
)
"""Options that vary the method or the robot (the authors' code's choices, eq. 1's p, a real
robot's terms), kept in run.json where a run takes them (and out of the code's digest, whose
defaults they do not change)."""
MAX_TREE_DEPTH = 8  # 3^8 = 6,561 leaves scored per step and episode
LOCKSTEP = 256
"""Most episodes of a job stepped at once (a slot takes the next episode as one ends, which
changes no episode): a job of many episodes holds this many beliefs, not one per episode."""


class _BarProgress:
    """What the jobs run in the process that shows the progress bar tell it as they go: the
    episodes drawn so far (in the bar's text, at most twice a second) and each episode's end
    (on the bar). Jobs in other processes or on Ray move the bar as each finishes."""

    def __init__(self, bar):
        self.bar, self.counted, self.shown = bar, 0, 0.0

    def drawn(self, what: str, total: int, done: int) -> None:
        now = time.monotonic()
        if done == total:
            self.bar.set_postfix_str(f"{what}: {total} episodes drawn, running them")
        elif now - self.shown >= 0.5:
            self.bar.set_postfix_str(f"{what}: drawing episodes, {done} of {total}")
            self.shown = now

    def ended(self, count: int) -> None:
        self.counted += count
        self.bar.update(count)


BAR_PROGRESS: contextvars.ContextVar[_BarProgress | None] = contextvars.ContextVar(
    "bar_progress", default=None
)

RECORDS, RUN, RESULTS, TABLE, FIGURES, TIMES = (
    "episodes.jsonl",
    "run.json",
    "results.json",
    "table.md",
    "figures",
    "times.json",
)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "evaluate",
        help="run navigation episodes and write SR / SPL tables like the paper's",
        description="Run --episodes episodes per house and MPP for each method (the same "
        "episodes for every method); write per-episode records (episodes.jsonl), results.json "
        "and a Markdown table (table.md) to --out. An interrupted run resumes where it stopped; "
        "the same seed gives the same numbers.",
    )
    parser.add_argument(
        "--task",
        choices=TASKS,
        default="CG",
        help="the task: CG, the coarse map given and the true local crop observed; CI, the "
        "local occupancy predicted from the panorama by the local-occupancy model; HD, CI with "
        "a hand-drawn map of each generated house (houses sketch) instead of the coarse map "
        "(default CG)",
    )
    parser.add_argument(
        "--models",
        type=Path,
        default=None,
        help="Task CI: a folder of local-occupancy checkpoints named local_occupancy_mpp<M>.pt, "
        "one per MPP (rmn-step-model's at the forward step, 0.15) (default: the bundled models)",
    )
    parser.add_argument(
        "--methods",
        default="cmn,rmn,rnd",
        help="comma-separated, from: "
        + "; ".join(f"{name}: {spec.help}" for name, spec in METHODS.items())
        + " (default %(default)s)",
    )
    parser.add_argument(
        "--mpp",
        type=mpp_list,
        default=None,
        help="coarse-map MPPs, comma-separated (default 0.3,0.4,0.5; Task HD: its drawings, "
        f"imported at cells of {HD_MPP:g} m on average)",
    )
    parser.add_argument(
        "--split",
        choices=("train", "val", "test", "all"),
        default="test",
        help="the houses, unless --mesh or --metric-map is given (default %(default)s)",
    )
    parser.add_argument(
        "--mesh",
        type=Path,
        action="append",
        default=[],
        help="evaluate on this mesh file or bundled house instead of a split (repeatable; "
        "default: the split)",
    )
    parser.add_argument(
        "--houses",
        type=integer(1),
        default=None,
        help="only the split's first N houses (default: all of them)",
    )
    add_up_flag(parser)
    add_floor_height_option(parser)
    add_navmesh_options(parser)
    parser.add_argument(
        "--metric-map",
        type=Path,
        action="append",
        default=[],
        help="evaluate on this metric map instead (a ROS map_server .yaml, or a .npy/.png with "
        "its .json sidecar): a 2-D world without a mesh (repeatable; default: none)",
    )
    add_metric_map_options(parser)
    parser.add_argument(
        "--coarse-map",
        type=Path,
        default=None,
        help="your own coarse map (.npy/.png) of the one --mesh, at the one --mpp (default: "
        "the map made from the house)",
    )
    parser.add_argument(
        "--map-origin",
        default=None,
        metavar="X,Y",
        help="world position of the coarse map's top-left corner [m]; write "
        "--map-origin=X,Y when X is negative "
        "(default: from the map's .json sidecar if it has one, else the north-west corner of "
        "the house's navigable bounds)",
    )
    add_coarse_options(parser)
    parser.add_argument(
        "--episodes",
        type=episode_count,
        default=None,
        help=f"episodes per house and MPP (default {EvaluationConfig.episodes}; with "
        "--episodes-file, every episode of each scene, or the first N)",
    )
    parser.add_argument(
        "--episodes-file",
        type=Path,
        default=None,
        metavar="FILE.json.gz",
        help="run habitat-lab PointNav episodes instead of drawing them, each on the scene its "
        "scene_id names (found under --scenes-dir), the start heading snapped to the nearest of "
        "four; those the house or the coarse map cannot hold are dropped and counted "
        "(default: none, episodes are drawn)",
    )
    parser.add_argument(
        "--scenes-dir",
        type=Path,
        default=None,
        help="where --episodes-file's scenes lie (default: the file's folder)",
    )
    parser.add_argument(
        "--export-episodes",
        type=Path,
        default=None,
        metavar="FILE.json.gz",
        help="also write the run's episodes as a habitat-lab PointNav file, so that the same "
        "episodes run in Habitat (default: none)",
    )
    parser.add_argument(
        "--seed",
        type=seed_number,
        default=EvaluationConfig.seed,
        help="seed of the episodes and of every method's draws (default %(default)s)",
    )
    parser.add_argument(
        "--tree-depth",
        type=integer(1, MAX_TREE_DEPTH, f"3^k leaves per step, {3**MAX_TREE_DEPTH:,} at k = 8"),
        default=AgentConfig.tree_depth,
        help=f"k of the lookahead tree, 1 to {MAX_TREE_DEPTH} (default %(default)s)",
    )
    parser.add_argument(
        "--likelihood",
        choices=LIKELIHOODS,
        default=AgentConfig.likelihood,
        help="CMN's measurement model: soft, the paper's eq. 2 (default); exact, the authors' "
        "grid-observation score (1.01 for an exact match, 0.01 otherwise)",
    )
    add_sketch_style_option(parser)
    parser.add_argument("--no-sliding", action="store_true", help="blocked steps do not slide")
    add_protocol_options(parser)
    add_robot_options(parser)
    parser.add_argument(
        "--transition-p",
        choices=TRANSITION_PS,
        default=AgentConfig.transition_p,
        help="CMN's p of eq. 1: uniform, drawn U[0, 1] at every forward step as the paper "
        "(default %(default)s); step, the share of a cell one step covers (0.15 / MPP)",
    )
    parser.add_argument(
        "--spl-reference",
        choices=SPL_REFERENCES,
        default=EnvConfig.spl_reference,
        help="l of SPL: actions, 0.15 m per forward action of a greedy geodesic follower, as the "
        "authors measured it (default); geodesic, the geodesic distance (kept in every record "
        "either way)",
    )
    parser.add_argument("--figures", action="store_true", help="a PNG per episode (Fig. 5)")
    parser.add_argument(
        "--arch", choices=ARCHS, default="cpu", help="Taichi backend (default %(default)s)"
    )
    add_executor_options(parser, "the (house, MPP, method) jobs")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmn_taichi.runtime import init_taichi

    check_output_folder(args.out)
    with hold(args.out):  # for the run's life: a second run into the folder is refused
        evaluation = prepare(args)
        if evaluation.jobs:
            init_taichi(args.arch)  # warns where it falls back to the CPU
        with progress_bar(evaluation.total, evaluation.done, "evaluate", args.json) as bar:
            execute([evaluation], bar, args)
        summary, table = evaluation.finish()
        if args.export_episodes is not None:
            summary["exported"] = export_episodes(evaluation)
    emit(
        args,
        {**summary, "meshes": evaluation.frames, "out": str(args.out)},
        [table.rstrip(), f"wrote {args.out}"],
    )
    return 0


@dataclass
class Evaluation:
    """One evaluation, checked and ready to run: its options, methods, houses, settings and
    folder, and the (house, MPP, method) jobs that the folder's records lack."""

    args: argparse.Namespace
    methods: list[str]
    houses: list[HouseSource]
    settings: dict
    folder: _RunFolder
    jobs: list[tuple[HouseSource, float, str]]
    frames: dict  # how each mesh of the run was read, by house

    @property
    def total(self) -> int:
        """Episodes of the whole evaluation."""
        per_house = sum(house.count(self.args) for house in self.houses)
        return per_house * len(self.args.mpp) * len(self.methods)

    @property
    def done(self) -> int:
        """Episodes already in the folder."""
        return self.total - sum(house.count(self.args) for house, _, _ in self.jobs)

    def add(self, job: JobResult) -> None:
        """A finished job's records and figures, into the folder."""
        self.folder.append(job.records, job.figures, job.seconds)
        if job.frame is not None:
            self.frames.setdefault(job.house, job.frame[0])

    def finish(self) -> tuple[dict, str]:
        """Write results.json and table.md over the run's houses, MPPs and methods (the folder's
        records put in one order first); the summary and the table written."""
        from cmn_taichi.evaluation.report import markdown_table, mpp_key, summarise

        args, names = self.args, [house.name for house in self.houses]
        records = self.folder.finish(names)
        mpps = [mpp_key(m) for m in args.mpp]
        chosen = [
            r
            for r in records
            if r["method"] in self.methods and r["mpp"] in mpps and r["house"] in names
        ]
        results = summarise(chosen)
        table = markdown_table(results, args.task, self.methods, mpps)
        dropped = [r for r in chosen if "dropped" in r and r["method"] == self.methods[0]]
        if dropped:
            reasons = sorted({r["dropped"] for r in dropped})
            counts = ", ".join(f"{sum(r['dropped'] == w for r in dropped)} {w}" for w in reasons)
            table += f"\nDropped from the episodes file: {counts}.\n"
        summary = {"results": results, "houses": names, "settings": self.settings}
        write_atomically(args.out / RESULTS, json.dumps(summary, indent=2) + "\n")
        write_atomically(args.out / TABLE, table)
        return summary, table


def prepare(args: argparse.Namespace) -> Evaluation:
    """The evaluation that ``args`` asks for, every option and input file checked (a bad one is
    refused before anything is written), and the jobs it still lacks."""
    from cmn_taichi.evaluation.report import mpp_key

    methods = _methods(args.methods)
    check_executor_options(args)
    if args.task == "HD" and args.mpp is not None:
        raise CmnError(
            f"Task HD imports each drawing at cells of {HD_MPP:g} m on average; drop --mpp"
        )
    args.mpp = (HD_MPP,) if args.task == "HD" else (args.mpp or DEFAULT_MPPS)
    if args.episodes_file is None and args.episodes is None:
        args.episodes = EvaluationConfig.episodes
    if args.export_episodes is not None:
        check_writable(args.export_episodes, args.force, (".gz", ".json"))
    settings = _settings(args)
    houses = _houses(args)  # checks the input files before anything is written
    settings["inputs"] = _input_digests(args, [house.name for house in houses])
    parameters = {m: METHODS[m].own_parameters(_configs(args)) for m in methods}
    counts = {house.name: house.count(args) for house in houses}
    own = {m: p for m, p in parameters.items() if p}
    folder = _RunFolder(args.out, settings, args.force, own, counts)
    done = {(r["method"], r["mpp"], r["house"]) for r in folder.records}
    jobs = [
        (house, mpp, method)
        for house in houses
        for mpp in args.mpp
        for method in methods
        if (method, mpp_key(mpp), house.name) not in done
    ]
    return Evaluation(args, methods, houses, settings, folder, jobs, {})


def progress_bar(total: int, done: int, name: str, quiet: bool):
    """A progress bar over episodes (none with ``quiet``); use it as a context, so that it is
    closed, its line ended, before an error is printed."""
    from tqdm import tqdm

    return tqdm(total=total, initial=done, desc=name, unit="episode", disable=quiet)


def execute(evaluations: list[Evaluation], bar, options: argparse.Namespace) -> None:
    """Run the jobs of all ``evaluations`` (here, in --workers processes or on Ray, as
    ``options`` say), and add each job's records to its evaluation's folder as it finishes."""
    from cmn_taichi.evaluation.executors import run_jobs

    calls = [(e, job) for e in evaluations for job in e.jobs]
    jobs = [(e.args, *job) for e, job in calls]
    progress = _BarProgress(bar)
    token = BAR_PROGRESS.set(progress)  # read by the jobs run in this process only
    try:
        for index, job in run_jobs(evaluation_job, jobs, options.workers, options.ray):
            _finished(calls[index][0], job, bar, len(job.records) - progress.counted)
            progress.counted = 0
    finally:
        BAR_PROGRESS.reset(token)


def _finished(evaluation: Evaluation, job: JobResult, bar, uncounted: int) -> None:
    """A job's records into its folder, and onto the bar (``uncounted`` of them not yet)."""
    first = job.house not in evaluation.frames
    evaluation.add(job)
    if first and evaluation.args.mesh and job.frame is not None and not evaluation.args.json:
        bar.write(f"{job.house}: {job.frame[1]}")
    kept = [r for r in job.records if "dropped" not in r]
    quiet = evaluation.args.json
    if len(kept) < len(job.records) and job.method == evaluation.methods[0] and not quiet:
        dropped, planned = len(job.records) - len(kept), len(job.records)
        bar.write(f"{job.house} MPP {job.mpp}: {dropped} of {planned} episodes dropped")
    rate = sum(r["success"] for r in kept) / max(len(kept), 1)
    task = evaluation.args.task
    bar.set_postfix_str(f"{task} {job.house} MPP {job.mpp} {job.method}: SR {100 * rate:.0f}%")
    bar.update(uncounted)


def _settings(args: argparse.Namespace) -> dict:
    """What a run is, checked: a folder holding a run with other settings is not resumed."""
    coarse = coarse_config(args)
    origin = parse_xy(args.map_origin, "--map-origin")
    if args.mesh and args.metric_map:
        raise CmnError("give --mesh or --metric-map, not both")
    if args.episodes_file is not None:
        if args.mesh or args.metric_map or args.houses is not None or args.task == "HD":
            raise CmnError(
                "--episodes-file names its own scenes; drop --mesh, --metric-map, --houses "
                "(and Task HD, whose drawings are of the generated houses)"
            )
        if args.coarse_map is not None:
            raise CmnError("--coarse-map needs one --mesh; give the episodes' scenes no map")
    elif args.scenes_dir is not None:
        raise CmnError("--scenes-dir is where --episodes-file's scenes lie; give the file")
    if args.navmesh is not None and len(args.mesh) != 1:
        raise CmnError(
            "--navmesh is one mesh's; give exactly one --mesh (a navmesh beside each mesh, "
            "NAME.navmesh by NAME.glb, is taken without it)"
        )
    houses = len(args.mesh) + len(args.metric_map)
    if houses and args.houses is not None:
        raise CmnError("--houses counts the split's houses; drop it with --mesh or --metric-map")
    if args.coarse_map is not None and (houses != 1 or len(args.mpp) != 1):
        raise CmnError(
            "--coarse-map needs exactly one --mesh or --metric-map and one --mpp (the map's own)"
        )
    if origin is not None and args.coarse_map is None:
        raise CmnError("--map-origin places a --coarse-map; give the map too")
    if args.task == "HD":
        if args.metric_map or args.coarse_map is not None:
            raise CmnError("Task HD draws the generated houses' maps; give no map of your own")
        if coarse.method != "point" or coarse.anchor is not None:
            raise CmnError("the coarse-map options do not apply to Task HD's drawings")
    elif args.sketch_style != "thin":
        raise CmnError("--sketch-style is how Task HD's drawings are drawn; give --task HD")
    for name in _methods(args.methods):
        if args.task not in METHODS[name].tasks:
            raise CmnError(
                f"{name} has no Task {args.task} form (it runs Task "
                f"{', '.join(METHODS[name].tasks)}); drop it"
            )
    if args.task in IMAGE_TASKS:
        if args.metric_map:
            raise CmnError(f"Task {args.task} renders panoramas: it needs a mesh, not a metric map")
        if args.likelihood != AgentConfig.likelihood:
            raise CmnError(
                "--likelihood scores grid observations; a prediction is scored by the authors' "
                "rounded eq. 2 in Task CI"
            )
    elif args.models is not None:
        raise CmnError(f"--models serves the image tasks ({', '.join(IMAGE_TASKS)})")
    settings = {
        "task": args.task,
        "episodes": args.episodes,
        "seed": args.seed,
        "tree_depth": args.tree_depth,
        "likelihood": args.likelihood,
        "sliding": not args.no_sliding,
        "spl_reference": args.spl_reference,
        "coarse_map_config": {
            "method": coarse.method,
            "threshold": coarse.occupancy_threshold if coarse.method == "area" else None,
            "anchor": list(coarse.anchor) if coarse.anchor else None,
        },
        "coarse_map": str(args.coarse_map) if args.coarse_map else None,
        "map_origin": list(origin) if origin else None,
        "up": args.up,
        "units": args.units,
        "metric_maps": [str(p) for p in args.metric_map],
        "inflate": args.inflate if args.metric_map else None,
    }
    configs = _configs(args)
    for name in _methods(args.methods):
        METHODS[name].check_heading(configs)
    if configs.agent.lagged_update and "mcse" in _methods(args.methods):
        raise CmnError("the lagged update is the authors' CMN code's; drop it or MCSE")
    # where given only, so that a run made before these options resumes as it was
    optional = {
        "episodes_file": args.episodes_file,
        "floor_height": args.floor_height,
        "navmesh": args.navmesh,
        "no_navmesh": args.no_navmesh or None,
        "sketch_style": None if args.sketch_style == "thin" else args.sketch_style,
        **{
            name: getattr(config, name)
            for config, defaults in ((configs.env, EnvConfig()), (configs.agent, AgentConfig()))
            for name in VARIANT_FIELDS
            if hasattr(config, name) and getattr(config, name) != getattr(defaults, name)
        },
    }
    settings.update(
        {k: str(v) if isinstance(v, Path) else v for k, v in optional.items() if v is not None}
    )
    return settings


def _methods(text: str) -> list[str]:
    methods = list(dict.fromkeys(m.strip().lower() for m in text.split(",") if m.strip()))
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise CmnError(
            f"unknown method {', '.join(unknown) or text!r}; choose from {', '.join(METHODS)}"
        )
    return methods


@dataclass(frozen=True)
class HouseSource:
    """One house of a run, as any process can load it: a generated or bundled house by
    ``name``, or the user's mesh or metric map at ``path``."""

    name: str
    path: Path | None = None
    pointnav: tuple = ()  # the episodes file's episodes on this scene (PointNavEpisode)

    def count(self, args: argparse.Namespace) -> int:
        """Episodes per (MPP, method) job: the file's on this scene, else --episodes."""
        return len(self.pointnav) if self.pointnav else args.episodes

    def load(self, args: argparse.Namespace):
        """Its world as the run's options make it (Task HD: with its drawing; a --coarse-map
        handed over), kept for the process's next job on the same house, options and files."""
        global _last_world
        key = (self, *self._inputs(args))
        if _last_world is not None and _last_world[0] == key:
            return _last_world[1]
        _last_world = None  # the old world goes before the new one is built
        world = self._load(args)
        _last_world = (key, world)
        return world

    def _inputs(self, args: argparse.Namespace) -> tuple:
        """What its world depends on: the options that load it and its files' stamps."""

        def stamp(path: Path | None) -> tuple | None:
            if path is None or not path.is_file():
                return None
            stat = path.stat()
            return (str(path.resolve()), stat.st_size, stat.st_mtime_ns)

        options = ("task", "seed", "up", "units", "coarse_map", "map_origin", "inflate", "mpp",
                   "navmesh", "no_navmesh", "floor_height", "sketch_style")  # fmt: skip
        values = tuple(str(getattr(args, name, None)) for name in options)
        beside = None if self.path is None else self.path.with_suffix(".navmesh")
        files = (self.path, args.coarse_map, getattr(args, "navmesh", None), beside)
        return (*values, str(coarse_config(args)), *(stamp(f) for f in files))

    def _load(self, args: argparse.Namespace):
        from cmn_taichi.sim.drawings import use_sketch
        from cmn_taichi.sim.world import load_world

        coarse = coarse_config(args)
        if args.task == "HD":  # drawings are made from the generated houses' layouts
            return use_sketch(load_world(self.name), args.seed, args.sketch_style)
        if self.path is None:
            return load_world(self.name, coarse_config=coarse)
        if args.metric_map:
            world = metric_world(self.path, args.inflate, coarse)
        else:
            world = load_world(
                self.path,
                args.up,
                args.units,
                navigable_config=navigable_config(args),
                coarse_config=coarse,
                **navmesh_args(args),
            )
            note_navmesh(world)
        if args.coarse_map is not None:
            origin = parse_xy(args.map_origin, "--map-origin")
            use_own_coarse_map(world, args.coarse_map, args.mpp[0], origin)
        return world


_last_world: tuple[tuple, object] | None = None  # HouseSource.load's, per process


def _houses(args: argparse.Namespace) -> list[HouseSource]:
    """The houses of the --mesh files, the --metric-map files or the split; the user's files
    are read here, before anything is written, so that a bad one is refused at once."""
    from cmn_taichi.scene.houses import house_names

    if args.task == "HD":
        names = [str(m) for m in args.mesh] or house_names(args.split)[: args.houses]
        unknown = [n for n in names if n not in house_names("all")]
        if unknown:
            raise CmnError(
                f"Task HD draws generated houses (train_00 .. test_08), not {unknown[0]}"
            )
        return [HouseSource(name) for name in names]
    if args.episodes_file is not None:
        return _scenes(args)
    if args.mesh:  # a file, or a house name as every command takes it
        from cmn_taichi.scene.catalog import resolve_house

        args.mesh = [resolve_house(p) for p in args.mesh]
    files = args.mesh or args.metric_map
    missing = [str(p) for p in files if not p.is_file()]
    if missing:
        raise CmnError(f"map file not found: {missing[0]}")
    if len({p.stem for p in files}) != len(files):
        raise CmnError("two house files share a name; rename one")
    houses = []
    for path in files:
        house = HouseSource(path.stem, path)
        house.load(args)  # checked now; kept for this process's first job on it
        houses.append(house)
    return houses or [HouseSource(name) for name in house_names(args.split)[: args.houses]]


def _scenes(args: argparse.Namespace) -> list[HouseSource]:
    """The scenes of --episodes-file, each with its episodes (the first --episodes of them),
    in the order they first appear; their meshes are read here, as --mesh files are."""
    from cmn_taichi.sim.pointnav import find_scene, read_episodes

    items = read_episodes(args.episodes_file)
    scenes_dir = args.scenes_dir or args.episodes_file.parent
    by_scene: dict[str, list] = {}
    for item in items:
        by_scene.setdefault(item.scene_id, []).append(item)
    paths = {scene: find_scene(scene, scenes_dir) for scene in by_scene}
    if len({p.stem for p in paths.values()}) != len(paths):
        raise CmnError("two scenes of the episodes file share a name; rename one")
    args.mesh = list(paths.values())
    houses = []
    for scene, path in paths.items():
        house = HouseSource(path.stem, path, tuple(by_scene[scene][: args.episodes]))
        house.load(args)
        houses.append(house)
    return houses


def export_episodes(evaluation: Evaluation) -> dict:
    """Write the run's episodes (each (house, MPP)'s, as its first method ran them; an episode
    of the episodes file once, under its own id) to --export-episodes as habitat-lab PointNav
    episodes; what was written."""
    from cmn_taichi.sim.pointnav import habitat_heights, to_pointnav, write_episodes

    args = evaluation.args
    first = evaluation.methods[0]
    out, seen = [], set()
    for house in evaluation.houses:
        world = house.load(args)
        scene_id = f"{house.name}.glb" if house.path is None else _scene_id(house.path, args)
        for record in evaluation.folder.records:
            if record["house"] != house.name or record["method"] != first or "dropped" in record:
                continue
            episode_id = record.get("episode_id") or (
                f"{house.name}_mpp{record['mpp']}_{record['episode']:03d}"
            )
            if (scene_id, episode_id) not in seen:
                seen.add((scene_id, episode_id))
                heights = habitat_heights(world, [record["start"][:2], record["goal"]])
                out.append(to_pointnav(episode_id, scene_id, record, tuple(heights)))
    write_episodes(args.export_episodes, out)
    return {"file": str(args.export_episodes), "episodes": len(out)}


def _scene_id(path: Path, args: argparse.Namespace) -> str:
    """A scene's id in an exported file: its path under --scenes-dir, else its file name."""
    if args.scenes_dir is not None:
        try:
            return path.resolve().relative_to(args.scenes_dir.resolve()).as_posix()
        except ValueError:
            pass
    return path.name


def _configs(args: argparse.Namespace) -> RunConfig:
    """The episode rules and navigators' parameters of the options."""
    env, agent = protocol_configs(
        args,
        robot_config(
            args, EnvConfig(sliding=not args.no_sliding, spl_reference=args.spl_reference)
        ),
        AgentConfig(
            tree_depth=args.tree_depth,
            likelihood=args.likelihood,
            transition_p=args.transition_p,
        ),
    )
    return RunConfig(env=env, agent=agent)


@dataclass
class JobResult:
    """What one (house, MPP, method) job gives back: its episodes' records, its figures (file
    name: PNG bytes, with --figures) and how its mesh was read (:func:`mesh_frame`'s; None
    for a metric map)."""

    house: str
    mpp: str
    method: str
    records: list[dict]
    figures: dict[str, bytes]
    frame: tuple[dict, str] | None
    seconds: float  # the job's wall-clock time


def evaluation_job(
    args: argparse.Namespace, house: HouseSource, mpp: float, method: str, threads: int | None
) -> JobResult:
    """One method on one house's episodes at one MPP, all in lockstep in one vector env, in
    whatever process runs it (``threads``: the CPU threads it may use, None for all)."""
    from cmn_taichi.evaluation.recorders import BeliefRecorder, EndCounter, TrajectoryRecorder
    from cmn_taichi.evaluation.report import mpp_key
    from cmn_taichi.evaluation.runs import build_run, episode_set
    from cmn_taichi.runtime import use_threads

    began = time.perf_counter()
    use_threads(args.arch, threads)
    world = house.load(args)
    configs = _configs(args)
    common = {"task": args.task, "method": method, "mpp": mpp_key(mpp), "house": world.name}
    progress = BAR_PROGRESS.get()  # set where this process shows the progress bar
    records: list[dict] = []  # a dropped episode of the episodes file's, then every one run
    ids: list[str] = []
    if house.pointnav:
        from cmn_taichi.evaluation.runs import task_map
        from cmn_taichi.sim.pointnav import to_episodes

        converted = to_episodes(world, task_map(world, args.task, mpp), house.pointnav, configs.env)
        ids = [item.episode_id for item in house.pointnav]
        indices = [i for i, e in enumerate(converted) if not isinstance(e, str)]
        episodes = [e for e in converted if not isinstance(e, str)]
        records = [
            {**common, "episode": i, "episode_id": ids[i], "dropped": why}
            for i, why in enumerate(converted)
            if isinstance(why, str)
        ]
    else:
        drawn = None
        if progress is not None:
            drawn = functools.partial(progress.drawn, f"{world.name} MPP {mpp:g}", args.episodes)
        episodes = episode_set(world, args.task, mpp, args.episodes, args.seed, configs, drawn)
        indices = list(range(len(episodes)))
    figures: dict[str, bytes] = {}
    if episodes:
        run = build_run(
            world, args.task, method, mpp, configs, episodes=episodes, seed=args.seed,
            indices=indices, models=args.models, batch=LOCKSTEP,
        )  # fmt: skip
        recorders = (TrajectoryRecorder(), BeliefRecorder()) if args.figures else ()
        results = run.run([*recorders, EndCounter(progress.ended)] if progress else recorders)
        for i, result in zip(indices, results, strict=True):
            named = {"episode_id": ids[i]} if ids else {}
            record = _in_file_frame(world, result.to_dict())
            records.append({**common, "episode": i, **named, **record})
        if args.figures:
            figures = _figures(run.env, method, mpp, results, *recorders)
    records.sort(key=lambda r: r["episode"])
    frame = mesh_frame(world.mesh) if world.mesh is not None else None
    seconds = time.perf_counter() - began
    return JobResult(world.name, mpp_key(mpp), method, records, figures, frame, seconds)


def _in_file_frame(world, record: dict) -> dict:
    """An episode record with its start and goal in the mesh file's frame."""
    x, y = world.to_file_frame(record["start"][0], record["start"][1])
    gx, gy = world.to_file_frame(*record["goal"])
    return {**record, "start": [x, y, record["start"][2]], "goal": [gx, gy]}


def _figures(env, method, mpp, results, trajectories, beliefs) -> dict[str, bytes]:
    """A picture of each episode (Fig. 5): file name, PNG bytes."""
    import tempfile

    from cmn_taichi.evaluation.figures import episode_figure
    from cmn_taichi.evaluation.report import mpp_key

    world = env.world
    figures = {}
    with tempfile.TemporaryDirectory() as folder:
        for index, result in enumerate(results):
            name = f"{world.name}_{mpp_key(mpp)}_{method}_{index:03d}.png"
            episode_figure(
                result,
                trajectories.trajectories[index],
                world.metric,
                env.coarse_map,
                beliefs.final[index],
                beliefs.spec,
                f"{method.upper()} on {world.name}, MPP {mpp:g}, episode {index}",
                Path(folder) / name,
            )
            figures[name] = (Path(folder) / name).read_bytes()
    return figures


class _RunFolder:
    """The output folder of a run: the records of an earlier run there with the same settings
    and inputs (to resume), or none.

    A folder holding a run with other settings or inputs is refused unless ``force``, and even
    then left as it is until the new run writes its first batch (:meth:`append`), so that a run
    that fails to start loses nothing; so is ``run.json``, so that a failed start leaves no run
    behind to refuse the corrected command. A method with parameters of its own (``methods``,
    kept under run.json's ``methods``) joins an earlier run; one that ran there with other
    parameters is refused, as other settings are.
    """

    def __init__(
        self, out: Path, settings: dict, force: bool, methods: dict, counts: dict[str, int]
    ):
        # in the form run.json gives back, so that a tuple compares equal to its list
        settings, methods = canonical(settings), canonical(methods)
        self.out, self.settings, self.started = out, settings, False
        self.methods = methods
        self.replace = False
        self.records: list[dict] = []
        run_file = out / RUN
        check_output_folder(out)
        refuse_links(out, (RECORDS, RUN, RESULTS, TABLE, TIMES, FIGURES))
        if run_file.is_file():
            try:
                previous = read_json(run_file, "run settings")
            except CmnError:
                previous = None  # refused below as a run with other settings, or replaced
            earlier = previous.pop("methods", {}) if isinstance(previous, dict) else {}
            if not isinstance(earlier, dict):
                previous, earlier = None, {}
            changed = [m for m, p in methods.items() if earlier.get(m, p) != p]
            same = _continues(previous, settings)
            if changed and same and not force:
                raise CmnError(
                    f"{out} holds {changed[0]} episodes run with other parameters; pass --force "
                    "to replace the run, or choose another --out"
                )
            if not same or changed:
                if not force:
                    what = _what_differs(previous, settings)
                    raise CmnError(
                        f"{out} holds a run with other {what}; pass --force to replace it, or "
                        "choose another --out"
                    )
                self.replace = True
            else:
                self.started = True
                self.records = _read_records(out / RECORDS, counts)
                self.methods = {**earlier, **methods}
                assert isinstance(previous, dict)  # _continues checked it
                inputs = {**previous["inputs"], **settings["inputs"]}
                self.settings = {**settings, "inputs": inputs}
                if self.methods != earlier or inputs != previous["inputs"]:
                    self._write_run()  # a method joins the run, maybe with an input of its own
        elif holds_files(out) and not force:
            raise CmnError(f"{out} is not empty and holds no evaluation; choose another --out")

    def append(self, batch: list[dict], figures: dict[str, bytes], seconds: float) -> None:
        """Add a finished job's records (and its figures: file name, PNG bytes) to the
        folder, starting the run's files on the first, and its time to times.json."""
        if not self.started:
            self.out.mkdir(parents=True, exist_ok=True)
            if self.replace:
                for name in (RECORDS, RESULTS, TABLE, TIMES):
                    (self.out / name).unlink(missing_ok=True)
                shutil.rmtree(self.out / FIGURES, ignore_errors=True)
            self._write_run()
            self.started = True
        _append(self.out / RECORDS, batch)
        self.records += batch
        first = batch[0]
        times = read_times(self.out)
        times[f"{first['house']} {first['mpp']} {first['method']}"] = round(seconds, 3)
        write_atomically(self.out / TIMES, json.dumps(times, indent=2) + "\n")
        for name, data in figures.items():
            write_atomically(self.out / FIGURES / name, data)

    def finish(self, houses: list[str]) -> list[dict]:
        """Every record of the run, rewritten in one order (house as ``houses`` lists them,
        MPP, method as the method table lists them, episode), so that the folder holds the
        same bytes however its jobs were spread and in whatever order they finished."""
        mpps = sorted({r["mpp"] for r in self.records}, key=float)
        order = {
            "house": {h: i for i, h in enumerate(houses)},
            "mpp": {m: i for i, m in enumerate(mpps)},
            "method": {m: i for i, m in enumerate(METHODS)},
        }
        records = sorted(
            self.records,
            key=lambda r: (
                order["house"].get(r["house"], len(houses)),
                r["house"],
                order["mpp"][r["mpp"]],
                order["method"].get(r["method"], len(METHODS)),
                r["method"],
                r["episode"],
            ),
        )
        if records != self.records:
            write_atomically(self.out / RECORDS, "".join(json.dumps(r) + "\n" for r in records))
            self.records = records
        return records

    def _write_run(self) -> None:
        run = {**self.settings, "methods": self.methods} if self.methods else self.settings
        write_atomically(self.out / RUN, json.dumps(run, indent=2) + "\n")


def read_times(out: Path) -> dict[str, float]:
    """Seconds each finished job of the run in ``out`` took ("house MPP method": seconds)."""
    try:
        times = read_json(out / TIMES, "job times") or {}
    except CmnError:
        return {}  # a cache of the jobs' times: rebuilt as jobs finish
    return {k: v for k, v in times.items() if isinstance(v, (int, float))}


def _continues(previous: dict | None, settings: dict) -> bool:
    """Whether a run of ``settings`` continues the run whose run.json (less its ``methods``)
    is ``previous``: the same settings, and the same digest of every input both name. A method
    may read an input the earlier run had no use for (rmn-step-model its 0.15 m model), and
    joins the run with it."""
    if not isinstance(previous, dict) or not isinstance(previous.get("inputs"), dict):
        return previous == settings

    def others(run: dict) -> dict:
        return {k: v for k, v in run.items() if k != "inputs"}

    before, now = previous["inputs"], settings["inputs"]
    return others(previous) == others(settings) and all(
        before[k] == now[k] for k in before.keys() & now.keys()
    )


def _what_differs(previous: dict | None, settings: dict) -> str:
    if not isinstance(previous, dict):
        return "settings (its run.json is unreadable)"
    if {k: v for k, v in previous.items() if k != "inputs"} == {
        k: v for k, v in settings.items() if k != "inputs"
    }:
        return "inputs (a mesh, map or the code's defaults changed)"
    return "settings"


def _input_digests(args: argparse.Namespace, names: list[str]) -> dict:
    """What the run's results depend on besides its options: a content hash of every input
    file (mesh, metric map, coarse map, with the files they name), the generator version and
    seed of each generated house, and the code's version and defaults."""
    import dataclasses
    import hashlib

    from cmn_taichi import __version__, config
    from cmn_taichi.evaluation.seeds import STREAMS_VERSION
    from cmn_taichi.scene.catalog import resolve_house
    from cmn_taichi.scene.houses import GENERATOR_VERSION, house_seed

    def digest(*paths: Path) -> str:
        h = hashlib.sha256()
        for path in paths:
            if path.is_file():
                h.update(path.read_bytes())
        return h.hexdigest()

    inputs: dict = {}
    for path in [*args.mesh, *args.metric_map]:
        inputs[path.stem] = digest(path, *_companions(path))
    if args.navmesh is not None:
        inputs["navmesh"] = digest(args.navmesh)
    if args.episodes_file is not None:
        inputs["episodes_file"] = digest(args.episodes_file)
    for name in names:
        if name in inputs:
            continue
        try:
            inputs[name] = digest(resolve_house(name))  # a bundled house
        except CmnError:
            inputs[name] = f"generated v{GENERATOR_VERSION} seed {house_seed(name)}"
    if args.coarse_map is not None:
        inputs["coarse_map"] = digest(args.coarse_map, *_companions(args.coarse_map))
    models = _model_paths(args)
    for mpp, path in models.items():
        inputs[f"model_{mpp:g}"] = digest(path)
    if models:  # its runtime rounds otherwise, which may tip a rounded prediction
        from cmn_taichi.perception.inference import runtime_version

        inputs["predictor"] = runtime_version()
    defaults = [
        {k: v for k, v in dataclasses.asdict(cls()).items() if k not in VARIANT_FIELDS}
        for cls in (
            config.RobotConfig,
            config.NavigableConfig,
            config.EnvConfig,
            config.AgentConfig,
            config.PanoramaCamera,
        )
    ]
    if args.task == "HD":  # how its drawings are made and read
        from cmn_taichi.maps.hand_drawn import IMPORTER_VERSION
        from cmn_taichi.maps.sketch import named_style

        defaults.append(dataclasses.asdict(named_style(args.sketch_style)))
        defaults.append({"importer": IMPORTER_VERSION})
    code = json.dumps(
        [__version__, GENERATOR_VERSION, STREAMS_VERSION, METHODS_VERSION, defaults],
        sort_keys=True,
        default=str,
    )
    inputs["code"] = hashlib.sha256(code.encode()).hexdigest()
    return inputs


def _model_paths(args: argparse.Namespace) -> dict[float, Path]:
    """The local-occupancy checkpoint each MPP of an image task needs, by MPP: each coarse
    map's, and for rmn-step-model the forward step's (its map's cells), checked to exist."""
    from cmn_taichi.perception.checkpoint import find, load_checked

    if args.task not in IMAGE_TASKS:
        return {}
    seeing = [METHODS[m] for m in _methods(args.methods) if METHODS[m].sees_images]
    configs = _configs(args)
    mpps = [spec.model_mpp(mpp, configs) for spec in seeing for mpp in args.mpp]
    paths = {mpp: find(mpp, args.models) for mpp in dict.fromkeys(mpps)}
    for mpp, path in paths.items():
        load_checked(path, mpp)  # a checkpoint for another MPP is refused before any work
    return paths


def _companions(path: Path) -> list[Path]:
    """The files a map or mesh file brings along: a map's .json sidecar, a ROS map's image, a
    mesh's navmesh beside it."""
    from cmn_taichi.maps.io import map_sidecar

    if path.suffix.lower() == ".yaml":
        try:
            import yaml

            image = yaml.safe_load(path.read_text()).get("image")
            return [path.parent / str(image)] if image else []
        except Exception:  # the map loader reports a bad yaml in its own words
            return []
    return [map_sidecar(path), path.with_suffix(".navmesh")]


RECORD_SHAPE: dict[str, type | tuple] = {"house": str, "mpp": str, "method": str, "episode": int}
OUTCOME_SHAPE: dict[str, type | tuple] = {"success": bool, "spl": float}
"""What every line of episodes.jsonl holds at least, with its type: the job and episode, and
its outcome where it ran (a dropped episode says why instead)."""


def _is_record(value) -> bool:
    if shape_error(value, RECORD_SHAPE) is not None:
        return False
    try:
        if not math.isfinite(float(value["mpp"])):
            return False
    except ValueError:
        return False
    outcome: dict[str, type | tuple] = {"dropped": str} if "dropped" in value else OUTCOME_SHAPE
    return shape_error(value, outcome) is None


def _read_records(path: Path, counts: dict[str, int]) -> list[dict]:
    """Records of whole batches only (``counts``: a batch's episodes, by house): a batch cut
    short by an interruption, or one with a damaged line (not a record of
    :func:`_is_record`, or one episode twice), is run again, and the file rewritten without
    it; a warning counts the damaged lines."""
    if not path.is_file():
        return []
    records, damaged = [], 0
    data = path.read_bytes()
    lines = data.split(b"\n")
    for line in lines:
        try:
            record = json.loads(line)
        except (UnicodeDecodeError, json.JSONDecodeError):
            record = None
        if _is_record(record):
            records.append(record)
        elif line.strip():
            damaged += 1
    interrupted = bool(lines[-1].strip())  # a run cut short leaves its last line unended
    if damaged > interrupted:
        print(
            f"warning: {path}: {damaged} damaged lines; their (house, MPP, method) jobs run again",
            file=sys.stderr,
        )
    groups: dict = {}
    for r in records:
        groups.setdefault((r["method"], r["mpp"], r["house"]), []).append(r)
    whole = [
        r
        for key, g in groups.items()
        if len(g) == counts.get(key[2]) and len({r["episode"] for r in g}) == len(g)
        for r in g
    ]
    text = "".join(json.dumps(r) + "\n" for r in whole)
    if text.encode() != data:
        write_atomically(path, text)
    return whole


def _append(path: Path, records: list[dict]) -> None:
    append_text(path, "".join(json.dumps(r) + "\n" for r in records))

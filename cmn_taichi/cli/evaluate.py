"""``evaluate``: episodes per house and MPP for each method, SR and SPL tables (paper V). The
options are parsed into an :class:`~cmn_taichi.evaluation.spec.EvaluationSpec`, which an
:class:`~cmn_taichi.evaluation.experiment.Experiment` runs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cmn_taichi.cli.common import (
    OldSpelling,
    add_arch_option,
    add_coarse_options,
    add_executor_options,
    add_floor_height_option,
    add_force_flag,
    add_house_argument,
    add_json_flag,
    add_method_options,
    add_navmesh_options,
    add_own_map_options,
    add_seed_option,
    add_sketch_style_option,
    add_up_flag,
    coarse_config,
    emit,
    episode_count,
    executor,
    house_of,
    integer,
    mpp_list,
    parse_xy,
    run_config,
)
from cmn_taichi.config import (
    HD_MPP,
    TASKS,
    EvaluationConfig,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import METHODS
from cmn_taichi.evaluation.spec import SPLITS, EvaluationSpec
from cmn_taichi.folders import check_writable


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "evaluate",
        help="run navigation episodes and write SR / SPL tables like the paper's",
        description="Run --episodes episodes per house and MPP for each method (the same "
        "episodes for every method); write per-episode records (episodes.jsonl), results.json "
        "and a Markdown table (table.md) to --out. An interrupted run resumes where it stopped; "
        "the same seed gives the same numbers. The default task is CG, the paper's cheapest "
        "(navigate's is CI, to show a panorama-reading robot).",
    )
    what = parser.add_argument_group("the experiment")
    what.add_argument(
        "--task",
        choices=TASKS,
        default="CG",
        help="the task: CG, the coarse map given and the true local crop observed; CI, the "
        "local occupancy predicted from the panorama by the local-occupancy model; HD, CI with "
        "a hand-drawn map of each generated house (houses sketch) instead of the coarse map "
        "(default CG)",
    )
    what.add_argument(
        "--method",
        default="cmn,rmn,rnd",
        help="comma-separated, from: "
        + "; ".join(f"{name}: {spec.help}" for name, spec in METHODS.items())
        + " (default %(default)s)",
    )
    what.add_argument(
        "--mpp",
        type=mpp_list,
        default=None,
        help="coarse-map MPPs, comma-separated (default 0.3,0.4,0.5; Task HD: its drawings, "
        f"imported at cells of {HD_MPP:g} m on average)",
    )
    what.add_argument(
        "--episodes",
        type=episode_count,
        default=None,
        help=f"episodes per house and MPP (default {EvaluationConfig.episodes}; with "
        "--episodes-file, every episode of each scene, or the first N)",
    )
    what.add_argument("--methods", action=OldSpelling, new="--method", dest="method")
    add_seed_option(what)
    what.add_argument(
        "--model",
        type=Path,
        default=None,
        help="Tasks CI and HD: a folder of local-occupancy checkpoints named "
        "local_occupancy_mpp<M>.pt, one per MPP (rmn-step-model's at the forward step, 0.15), "
        "or with one MPP its checkpoint (default: the bundled models)",
    )
    what.add_argument("--models", action=OldSpelling, new="--model", dest="model", type=Path)
    houses = parser.add_argument_group("the houses and their maps")
    houses.add_argument(
        "--split",
        choices=SPLITS,
        default="test",
        help="the houses (all: the 45), or the office buildings (office_train, office_test), "
        "unless HOUSE or --metric-map is given (default %(default)s)",
    )
    houses.add_argument(
        "--houses",
        type=integer(1),
        default=None,
        help="only the split's first N houses (default: all of them)",
    )
    add_house_argument(houses, many=True, old_mesh=True)
    add_up_flag(houses)
    add_floor_height_option(houses)
    add_navmesh_options(houses)
    add_own_map_options(houses, many=True)
    add_coarse_options(houses)
    add_sketch_style_option(houses)
    episodes = parser.add_argument_group("habitat-lab episodes")
    episodes.add_argument(
        "--episodes-file",
        type=Path,
        default=None,
        metavar="FILE.json.gz",
        help="run habitat-lab PointNav episodes instead of drawing them, each on the scene its "
        "scene_id names (found under --scenes-dir), the start heading snapped to the nearest of "
        "four; those the house or the coarse map cannot hold are dropped and counted "
        "(default: none, episodes are drawn)",
    )
    episodes.add_argument(
        "--scenes-dir",
        type=Path,
        default=None,
        help="where --episodes-file's scenes lie (default: the file's folder)",
    )
    episodes.add_argument(
        "--export-episodes",
        type=Path,
        default=None,
        metavar="FILE.json.gz",
        help="also write the run's episodes as a habitat-lab PointNav file, so that the same "
        "episodes run in Habitat (default: none)",
    )
    add_method_options(parser.add_argument_group("the method and the robot"))
    run = parser.add_argument_group("running and output")
    run.add_argument(
        "--figures",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="a PNG per episode (Fig. 5) (default: none, as a run has many episodes)",
    )
    add_arch_option(run)
    add_executor_options(run, "the (house, MPP, method) jobs")
    run.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(run)
    add_json_flag(run)
    parser.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from cmn_taichi.evaluation.experiment import Experiment

    spec = spec_of(args)
    if args.export_episodes is not None:
        check_writable(args.export_episodes, args.force, (".gz", ".json"))
    experiment = Experiment(spec, args.out, args.force)
    try:
        results = experiment.run(executor(args), not args.json, args.arch, args.export_episodes)
    except KeyboardInterrupt:
        kept = len(experiment.folder.records) if experiment.folder else 0
        print(
            f"error: interrupted; {kept} episodes are kept in {args.out}: run the same command "
            "to resume",
            file=sys.stderr,
        )
        return 130
    summary = {**results.summary, "meshes": experiment.frames, "out": str(args.out)}
    if args.export_episodes is not None:
        summary["exported"] = {"file": str(args.export_episodes), "episodes": experiment.exported}
    emit(args, summary, [results.table.rstrip(), f"wrote {args.out}"])
    return 0


def spec_of(args: argparse.Namespace) -> EvaluationSpec:
    """The evaluation that ``args`` asks for, checked."""
    methods = tuple(dict.fromkeys(m.strip().lower() for m in args.method.split(",") if m.strip()))
    if not methods:
        raise CmnError(f"unknown method {args.method!r}; choose from {', '.join(METHODS)}")
    return EvaluationSpec(
        task=args.task,
        methods=methods,
        mpps=args.mpp,
        split=args.split,
        houses=args.houses,
        meshes=tuple(house_of(args)),
        metric_maps=tuple(args.metric_map),
        episodes=args.episodes,
        episodes_file=args.episodes_file,
        scenes_dir=args.scenes_dir,
        seed=args.seed,
        run=run_config(args),
        models=args.model,
        figures=args.figures,
        up=args.up,
        units=args.units,
        floor_height=args.floor_height,
        navmesh=args.navmesh,
        find_navmesh=not args.no_navmesh,
        coarse=coarse_config(args),
        inflate=args.inflate,
        deskew=args.deskew,
        coarse_map=args.coarse_map,
        map_origin=parse_xy(args.map_origin, "--map-origin"),
        sketch_style=args.sketch_style,
    )

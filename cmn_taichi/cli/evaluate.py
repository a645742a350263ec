"""``evaluate``: episodes per house and MPP for each method, SR and SPL tables (paper V)."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from cmn_taichi.agents import METHOD_HELP
from cmn_taichi.cli.common import (
    add_coarse_options,
    add_force_flag,
    add_json_flag,
    add_metric_map_options,
    add_up_flag,
    coarse_config,
    emit,
    inflate_arg,
    mesh_frame,
    mpp_list,
    parse_xy,
)
from cmn_taichi.config import (
    DEFAULT_MPPS,
    LIKELIHOODS,
    SPL_REFERENCES,
    AgentConfig,
    EnvConfig,
    EvaluationConfig,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.runtime import ARCHS

TASKS = ("CG",)  # Tasks CI and HD need the perception model
RECORDS, RUN, RESULTS, TABLE, FIGURES = (
    "episodes.jsonl",
    "run.json",
    "results.json",
    "table.md",
    "figures",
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
    parser.add_argument("--task", choices=TASKS, default="CG", help="the task (default CG)")
    parser.add_argument(
        "--methods",
        default="cmn,rmn,rnd",
        help="comma-separated, from: "
        + "; ".join(f"{name}: {text}" for name, text in METHOD_HELP.items()),
    )
    parser.add_argument("--mpp", type=mpp_list, default=DEFAULT_MPPS, help="coarse-map MPPs")
    parser.add_argument("--split", choices=("train", "val", "test", "all"), default="test")
    parser.add_argument(
        "--mesh",
        type=Path,
        action="append",
        default=[],
        help="evaluate on this mesh instead of a split (repeatable)",
    )
    add_up_flag(parser)
    parser.add_argument(
        "--metric-map",
        type=Path,
        action="append",
        default=[],
        help="evaluate on this metric map instead (a ROS map_server .yaml, or a .npy/.png with "
        "its .json sidecar): a 2-D world without a mesh (repeatable)",
    )
    add_metric_map_options(parser)
    parser.add_argument(
        "--coarse-map",
        type=Path,
        default=None,
        help="your own coarse map (.npy/.png) of the one --mesh, at the one --mpp",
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
        type=int,
        default=EvaluationConfig.episodes,
        help="episodes per house and MPP (default %(default)s)",
    )
    parser.add_argument("--seed", type=int, default=EvaluationConfig.seed)
    parser.add_argument(
        "--tree-depth",
        type=int,
        default=AgentConfig.tree_depth,
        help="k of the lookahead tree (default %(default)s)",
    )
    parser.add_argument(
        "--likelihood",
        choices=LIKELIHOODS,
        default=AgentConfig.likelihood,
        help="CMN's measurement model: soft, the paper's eq. 2 (default); exact, the authors' "
        "grid-observation score (1.01 for an exact match, 0.01 otherwise)",
    )
    parser.add_argument("--no-sliding", action="store_true", help="blocked steps do not slide")
    parser.add_argument(
        "--spl-reference",
        choices=SPL_REFERENCES,
        default=EnvConfig.spl_reference,
        help="l of SPL: actions, 0.15 m per forward action of a greedy geodesic follower, as the "
        "authors measured it (default); geodesic, the geodesic distance (kept in every record "
        "either way)",
    )
    parser.add_argument("--figures", action="store_true", help="a PNG per episode (Fig. 5)")
    parser.add_argument("--arch", choices=ARCHS, default="cpu", help="Taichi backend")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmn_taichi.runtime import init_taichi

    methods = _methods(args.methods)
    settings = _settings(args)
    houses = _houses(args)  # checks the meshes before anything is written
    records = _open_run(args.out, settings, args.force)
    init_taichi(args.arch)
    new, frames = _run_missing(args, houses, methods, records)
    _report(args, records + new, [name for name, _ in houses], methods, settings, frames)
    return 0


def _settings(args: argparse.Namespace) -> dict:
    """What a run is, checked: a folder holding a run with other settings is not resumed."""
    if args.episodes <= 0 or args.tree_depth <= 0:
        raise CmnError("--episodes and --tree-depth must be positive")
    coarse = coarse_config(args)
    origin = parse_xy(args.map_origin, "--map-origin")
    if args.mesh and args.metric_map:
        raise CmnError("give --mesh or --metric-map, not both")
    houses = len(args.mesh) + len(args.metric_map)
    if args.coarse_map is not None and (houses != 1 or len(args.mpp) != 1):
        raise CmnError(
            "--coarse-map needs exactly one --mesh or --metric-map and one --mpp (the map's own)"
        )
    if origin is not None and args.coarse_map is None:
        raise CmnError("--map-origin places a --coarse-map; give the map too")
    return {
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


def _run_missing(
    args: argparse.Namespace, houses, methods: list[str], records
) -> tuple[list[dict], dict]:
    """Run every (house, MPP, method) batch that ``records`` lacks, with a progress bar, and
    append each to the records file as it finishes; the new records, and how each mesh loaded
    in this run was read (up axis and why)."""
    from tqdm import tqdm

    from cmn_taichi.evaluation.report import mpp_key

    done = {(r["method"], r["mpp"], r["house"]) for r in records}
    new: list[dict] = []
    frames: dict = {}
    bar = tqdm(
        total=len(houses) * len(args.mpp) * len(methods),
        desc="evaluate",
        unit="batch",
        disable=args.json,
    )
    for name, load in houses:
        todo = {
            mpp: [m for m in methods if (m, mpp_key(mpp), name) not in done] for mpp in args.mpp
        }
        bar.update(sum(len(methods) - len(t) for t in todo.values()))
        if not any(todo.values()):
            continue
        world = _world(load(), args)
        if world.mesh is not None:
            frames[name], text = mesh_frame(world.mesh)
            if args.mesh and not args.json:
                bar.write(f"{name}: {text}")
        for mpp, mpp_methods in todo.items():
            if not mpp_methods:
                continue
            episodes = _episode_set(world, mpp, args)  # faced by every method
            for method in mpp_methods:
                batch = _run_method(world, mpp, episodes, method, args)
                new += batch
                _append(args.out / RECORDS, batch)
                rate = sum(r["success"] for r in batch) / len(batch)
                bar.set_postfix_str(f"{name} MPP {mpp:g} {method}: SR {100 * rate:.0f}%")
                bar.update(1)
    bar.close()
    return new, frames


def _report(
    args, records: list[dict], names: list[str], methods: list[str], settings, frames: dict
) -> None:
    """Write results.json and table.md over the chosen houses, MPPs and methods, and print
    (with, under ``meshes``, how the meshes loaded in this run were read)."""
    from cmn_taichi.evaluation.report import markdown_table, mpp_key, summarise

    mpps = [mpp_key(m) for m in args.mpp]
    chosen = [
        r for r in records if r["method"] in methods and r["mpp"] in mpps and r["house"] in names
    ]
    results = summarise(chosen)
    table = markdown_table(results, args.task, methods, mpps)
    summary = {"results": results, "houses": names, "settings": settings}
    (args.out / RESULTS).write_text(json.dumps(summary, indent=2) + "\n")
    (args.out / TABLE).write_text(table)
    emit(
        args,
        {**summary, "meshes": frames, "out": str(args.out)},
        [table.rstrip(), f"wrote {args.out}"],
    )


def _methods(text: str) -> list[str]:
    from cmn_taichi.agents import METHODS

    methods = [m.strip().lower() for m in text.split(",") if m.strip()]
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise CmnError(
            f"unknown method {', '.join(unknown) or text!r}; choose from {', '.join(METHODS)}"
        )
    return methods


def _houses(args: argparse.Namespace) -> list[tuple[str, object]]:
    """(name, a function loading its world) for the --mesh files, the --metric-map files or
    the split; the files are checked here, before anything is written."""
    from cmn_taichi.scene.houses import house_names
    from cmn_taichi.sim.world import load_world

    coarse = coarse_config(args)
    inflate = inflate_arg(args)
    files = args.mesh or args.metric_map
    missing = [str(p) for p in files if not p.is_file()]
    if missing:
        raise CmnError(f"{'mesh' if args.mesh else 'map'} file not found: {missing[0]}")
    if len({p.stem for p in files}) != len(files):
        raise CmnError("two house files share a name; rename one")
    if args.metric_map:  # small 2-D worlds, built now: a bad map is refused before any output
        worlds = [_metric_world(p, inflate, coarse) for p in files]
        return [(world.name, lambda world=world: world) for world in worlds]
    refs = files or house_names(args.split)
    return [
        (Path(ref).stem, lambda ref=ref: load_world(ref, args.up, args.units, coarse_config=coarse))
        for ref in refs
    ]


def _metric_world(path: Path, inflate: float, coarse):
    """The 2-D world of a metric map that says where it lies (a ROS .yaml, or our .npy/.png
    with its .json sidecar)."""
    from cmn_taichi.maps.io import load_map
    from cmn_taichi.sim.world import World

    return World.from_metric_map(path.stem, load_map(path), inflate, coarse)


def _world(world, args: argparse.Namespace):
    """``world`` with the user's own coarse map, if one was given. It lies at --map-origin if
    given, else where its sidecar says, else with its top-left corner at the north-west corner
    of the house's navigable bounds."""
    from cmn_taichi.maps.io import load_map, map_sidecar

    if args.coarse_map is None:
        return world
    origin = parse_xy(args.map_origin, "--map-origin")
    if origin is None and not map_sidecar(args.coarse_map).is_file():
        x_min, _, _, y_max = world.space.navigable_bounds()
        origin = (x_min, y_max)
    mpp = args.mpp[0]
    world.use_coarse_map(mpp, load_map(args.coarse_map, meters_per_cell=mpp, origin=origin))
    return world


def _episode_set(world, mpp: float, args: argparse.Namespace):
    """The episodes of one (house, MPP), drawn from their own seed."""
    import numpy as np

    from cmn_taichi.evaluation.seeds import episode_seed
    from cmn_taichi.sim.episodes import EpisodeSampler

    coarse_map = world.coarse_map(mpp)
    rng = np.random.default_rng(episode_seed(args.seed, world.name, mpp))
    return EpisodeSampler(world, coarse_map, _env_config(args)).sample_many(args.episodes, rng)


def _env_config(args: argparse.Namespace):
    from cmn_taichi.config import EnvConfig

    return EnvConfig(sliding=not args.no_sliding, spl_reference=args.spl_reference)


def _run_method(world, mpp: float, episodes, method: str, args: argparse.Namespace) -> list[dict]:
    """One method on one episode set, all episodes in lockstep in one vector env: its records,
    and its figures with --figures."""
    import numpy as np
    from gymnasium.vector import AutoresetMode

    from cmn_taichi.agents import make_agent, robot_map
    from cmn_taichi.config import AgentConfig
    from cmn_taichi.evaluation.recorders import BeliefRecorder, TrajectoryRecorder
    from cmn_taichi.evaluation.report import mpp_key
    from cmn_taichi.evaluation.runner import run_episodes
    from cmn_taichi.evaluation.seeds import agent_seed
    from cmn_taichi.maps.rescale import topdown_shape
    from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv

    config = _env_config(args)
    # the authors' RMN takes its shape from the house's top-down map, for maps made here
    shape = None
    if args.coarse_map is None:
        shape = topdown_shape(world.space.navigable_bounds(), config.forward_step)
    env = CoarseMapNavVectorEnv(
        len(episodes),
        world,
        coarse_map=robot_map(method, world.coarse_map(mpp), config, shape),
        config=config,
        autoreset_mode=AutoresetMode.DISABLED,
    )
    agent_config = AgentConfig(tree_depth=args.tree_depth, likelihood=args.likelihood)
    agent = make_agent(method, agent_config, config)
    rng = np.random.default_rng(agent_seed(args.seed, world.name, mpp, method))
    recorders = (TrajectoryRecorder(), BeliefRecorder()) if args.figures else ()
    results = run_episodes(env, episodes, agent, rng, recorders)
    common = {"task": args.task, "method": method, "mpp": mpp_key(mpp), "house": world.name}
    records = [{**common, "episode": i, **r.to_dict()} for i, r in enumerate(results)]
    if args.figures:
        _figures(args, env, method, mpp, results, *recorders)
    return records


def _figures(args, env, method, mpp, results, trajectories, beliefs) -> None:
    from cmn_taichi.evaluation.figures import episode_figure
    from cmn_taichi.evaluation.report import mpp_key

    folder = args.out / FIGURES
    folder.mkdir(parents=True, exist_ok=True)
    world = env.world
    for index, result in enumerate(results):
        episode_figure(
            result,
            trajectories.trajectories[index],
            world.metric,
            env.coarse_map,
            beliefs.final[index],
            beliefs.spec,
            f"{method.upper()} on {world.name}, MPP {mpp:g}, episode {index}",
            folder / f"{world.name}_{mpp_key(mpp)}_{method}_{index:03d}.png",
        )


def _open_run(out: Path, settings: dict, force: bool) -> list[dict]:
    """The records of an earlier run in ``out`` with the same settings (to resume), or none.

    A folder holding a run with other settings is left alone unless ``force``.
    """
    run_file = out / RUN
    if run_file.is_file():
        try:
            previous = json.loads(run_file.read_text())
        except (OSError, json.JSONDecodeError):
            previous = None
        if previous != settings:
            if not force:
                raise CmnError(
                    f"{out} holds a run with other settings; pass --force to replace "
                    "it, or choose another --out"
                )
            for name in (RECORDS, RESULTS, TABLE):
                (out / name).unlink(missing_ok=True)
            shutil.rmtree(out / FIGURES, ignore_errors=True)
    elif out.exists() and any(out.iterdir()) and not force:
        raise CmnError(f"{out} is not empty and holds no evaluation; choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    run_file.write_text(json.dumps(settings, indent=2) + "\n")
    return _read_records(out / RECORDS, settings["episodes"])


def _read_records(path: Path, episodes: int) -> list[dict]:
    """Records of whole batches only: a batch cut short by an interruption is run again."""
    if not path.is_file():
        return []
    records = []
    for line in path.read_text().splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            continue  # a line cut short when the run was interrupted
    groups: dict = {}
    for r in records:
        groups.setdefault((r["method"], r["mpp"], r["house"]), []).append(r)
    whole = [r for g in groups.values() if len(g) == episodes for r in g]
    if len(whole) != len(records):
        path.write_text("".join(json.dumps(r) + "\n" for r in whole))
    return whole


def _append(path: Path, records: list[dict]) -> None:
    with path.open("a") as handle:
        handle.write("".join(json.dumps(r) + "\n" for r in records))
        handle.flush()

"""``evaluate``: episodes per house and MPP for each method, SR and SPL tables (paper V)."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

from cmn_taichi.cli.common import (
    add_coarse_options,
    add_force_flag,
    add_json_flag,
    add_metric_map_options,
    add_up_flag,
    check_output_folder,
    coarse_config,
    emit,
    integer,
    mesh_frame,
    metric_world,
    mpp_list,
    parse_xy,
    use_own_coarse_map,
)
from cmn_taichi.config import (
    DEFAULT_MPPS,
    HD_MPP,
    IMAGE_TASKS,
    LIKELIHOODS,
    SPL_REFERENCES,
    TASKS,
    AgentConfig,
    EnvConfig,
    EvaluationConfig,
    RunConfig,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import METHODS
from cmn_taichi.files import write_atomically
from cmn_taichi.runtime import ARCHS

MAX_TREE_DEPTH = 8  # 3^8 = 6,561 leaves scored per step and episode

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
        "one per MPP (RMN's at the forward step, 0.15) (default: the bundled models)",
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
    add_up_flag(parser)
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
        type=integer(1),
        default=EvaluationConfig.episodes,
        help="episodes per house and MPP (default %(default)s)",
    )
    parser.add_argument(
        "--seed",
        type=integer(0),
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
    parser.add_argument(
        "--arch", choices=ARCHS, default="cpu", help="Taichi backend (default %(default)s)"
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmn_taichi.runtime import init_taichi

    methods = _methods(args.methods)
    if args.task == "HD" and args.mpp is not None:
        raise CmnError(
            f"Task HD imports each drawing at cells of {HD_MPP:g} m on average; drop --mpp"
        )
    args.mpp = (HD_MPP,) if args.task == "HD" else (args.mpp or DEFAULT_MPPS)
    settings = _settings(args)
    houses = _houses(args)  # checks the input files before anything is written
    settings["inputs"] = _input_digests(args, [name for name, _ in houses])
    parameters = {m: METHODS[m].own_parameters(_configs(args)) for m in methods}
    folder = _RunFolder(args.out, settings, args.force, {m: p for m, p in parameters.items() if p})
    init_taichi(args.arch)  # warns where it falls back to the CPU
    new, frames = _run_missing(args, houses, methods, folder)
    _report(args, folder.records + new, [name for name, _ in houses], methods, settings, frames)
    return 0


def _settings(args: argparse.Namespace) -> dict:
    """What a run is, checked: a folder holding a run with other settings is not resumed."""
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
    if args.task == "HD":
        if args.metric_map or args.coarse_map is not None:
            raise CmnError("Task HD draws the generated houses' maps; give no map of your own")
        if coarse.method != "point" or coarse.anchor is not None:
            raise CmnError("the coarse-map options do not apply to Task HD's drawings")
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
    args: argparse.Namespace, houses, methods: list[str], folder: _RunFolder
) -> tuple[list[dict], dict]:
    """Run every (house, MPP, method) batch that the folder's records lack, with a progress
    bar, and append each to the folder as it finishes; the new records, and how each mesh
    loaded in this run was read (up axis and why)."""
    from tqdm import tqdm

    from cmn_taichi.evaluation.report import mpp_key
    from cmn_taichi.evaluation.runs import episode_set

    done = {(r["method"], r["mpp"], r["house"]) for r in folder.records}
    new: list[dict] = []
    frames: dict = {}
    bar = tqdm(
        total=len(houses) * len(args.mpp) * len(methods),
        desc="evaluate",
        unit="batch",
        disable=args.json,
    )
    with bar:  # closed, its line ended, before an error is printed
        for name, load in houses:
            todo = {
                mpp: [m for m in methods if (m, mpp_key(mpp), name) not in done] for mpp in args.mpp
            }
            bar.update(sum(len(methods) - len(t) for t in todo.values()))
            if not any(todo.values()):
                continue
            world = load()
            if world.mesh is not None:
                frames[name], text = mesh_frame(world.mesh)
                if args.mesh and not args.json:
                    bar.write(f"{name}: {text}")
            for mpp, mpp_methods in todo.items():
                if not mpp_methods:
                    continue
                configs = _configs(args)
                episodes = episode_set(world, args.task, mpp, args.episodes, args.seed, configs)
                for method in mpp_methods:
                    batch = _run_method(world, mpp, episodes, method, args)
                    new += batch
                    folder.append(batch)
                    rate = sum(r["success"] for r in batch) / len(batch)
                    bar.set_postfix_str(f"{name} MPP {mpp:g} {method}: SR {100 * rate:.0f}%")
                    bar.update(1)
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
    write_atomically(args.out / RESULTS, json.dumps(summary, indent=2) + "\n")
    write_atomically(args.out / TABLE, table)
    emit(
        args,
        {**summary, "meshes": frames, "out": str(args.out)},
        [table.rstrip(), f"wrote {args.out}"],
    )


def _methods(text: str) -> list[str]:
    methods = list(dict.fromkeys(m.strip().lower() for m in text.split(",") if m.strip()))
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
    from cmn_taichi.sim.drawings import use_sketch
    from cmn_taichi.sim.world import load_world

    coarse = coarse_config(args)
    if args.task == "HD":  # drawings are made from the generated houses' layouts
        names = [str(m) for m in args.mesh] or house_names(args.split)
        unknown = [n for n in names if n not in house_names("all")]
        if unknown:
            raise CmnError(
                f"Task HD draws generated houses (train_00 .. test_08), not {unknown[0]}"
            )
        return [(name, lambda name=name: use_sketch(load_world(name), args.seed)) for name in names]
    if args.mesh:  # a file, or a house name as every command takes it
        from cmn_taichi.scene.catalog import resolve_house

        args.mesh = [resolve_house(p) for p in args.mesh]
    files = args.mesh or args.metric_map
    missing = [str(p) for p in files if not p.is_file()]
    if missing:
        raise CmnError(f"map file not found: {missing[0]}")
    if len({p.stem for p in files}) != len(files):
        raise CmnError("two house files share a name; rename one")
    if files:  # the user's files, read now: a bad mesh or map is refused before any output
        if args.metric_map:
            worlds = [metric_world(p, args.inflate, coarse) for p in files]
        else:
            worlds = [load_world(p, args.up, args.units, coarse_config=coarse) for p in files]
        if args.coarse_map is not None:
            origin = parse_xy(args.map_origin, "--map-origin")
            for world in worlds:
                use_own_coarse_map(world, args.coarse_map, args.mpp[0], origin)
        return [(world.name, lambda world=world: world) for world in worlds]
    return [
        (name, lambda name=name: load_world(name, coarse_config=coarse))
        for name in house_names(args.split)
    ]


def _configs(args: argparse.Namespace) -> RunConfig:
    """The episode rules and navigators' parameters of the options."""
    return RunConfig(
        env=EnvConfig(sliding=not args.no_sliding, spl_reference=args.spl_reference),
        agent=AgentConfig(tree_depth=args.tree_depth, likelihood=args.likelihood),
    )


def _run_method(world, mpp: float, episodes, method: str, args: argparse.Namespace) -> list[dict]:
    """One method on one episode set, all episodes in lockstep in one vector env: its records,
    and its figures with --figures."""
    from cmn_taichi.evaluation.recorders import BeliefRecorder, TrajectoryRecorder
    from cmn_taichi.evaluation.report import mpp_key
    from cmn_taichi.evaluation.runs import build_run

    run = build_run(
        world,
        args.task,
        method,
        mpp,
        _configs(args),
        episodes=episodes,
        seed=args.seed,
        models=args.models,
    )
    recorders = (TrajectoryRecorder(), BeliefRecorder()) if args.figures else ()
    results = run.run(recorders)
    common = {"task": args.task, "method": method, "mpp": mpp_key(mpp), "house": world.name}
    records = [
        {**common, "episode": i, **_in_file_frame(world, r.to_dict())}
        for i, r in enumerate(results)
    ]
    if args.figures:
        _figures(args, run.env, method, mpp, results, *recorders)
    return records


def _in_file_frame(world, record: dict) -> dict:
    """An episode record with its start and goal in the mesh file's frame."""
    x, y = world.to_file_frame(record["start"][0], record["start"][1])
    gx, gy = world.to_file_frame(*record["goal"])
    return {**record, "start": [x, y, record["start"][2]], "goal": [gx, gy]}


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

    def __init__(self, out: Path, settings: dict, force: bool, methods: dict):
        self.out, self.settings, self.started = out, settings, False
        self.methods = methods
        self.replace = False
        self.records: list[dict] = []
        run_file = out / RUN
        check_output_folder(out)
        if run_file.is_file():
            try:
                previous = json.loads(run_file.read_text())
            except (OSError, json.JSONDecodeError):
                previous = None
            earlier = previous.pop("methods", {}) if isinstance(previous, dict) else {}
            changed = [m for m, p in methods.items() if earlier.get(m, p) != p]
            if changed and previous == settings and not force:
                raise CmnError(
                    f"{out} holds {changed[0]} episodes run with other parameters; pass --force "
                    "to replace the run, or choose another --out"
                )
            if previous != settings or changed:
                if not force:
                    what = _what_differs(previous, settings)
                    raise CmnError(
                        f"{out} holds a run with other {what}; pass --force to replace it, or "
                        "choose another --out"
                    )
                self.replace = True
            else:
                self.started = True
                self.records = _read_records(out / RECORDS, settings["episodes"])
                self.methods = {**earlier, **methods}
                if self.methods != earlier:  # a method joins the run
                    self._write_run()
        elif out.exists() and any(out.iterdir()) and not force:
            raise CmnError(f"{out} is not empty and holds no evaluation; choose another --out")

    def append(self, batch: list[dict]) -> None:
        """Add a finished batch to the records, starting the run's files on the first."""
        if not self.started:
            self.out.mkdir(parents=True, exist_ok=True)
            if self.replace:
                for name in (RECORDS, RESULTS, TABLE):
                    (self.out / name).unlink(missing_ok=True)
                shutil.rmtree(self.out / FIGURES, ignore_errors=True)
            self._write_run()
            self.started = True
        _append(self.out / RECORDS, batch)

    def _write_run(self) -> None:
        run = {**self.settings, "methods": self.methods} if self.methods else self.settings
        write_atomically(self.out / RUN, json.dumps(run, indent=2) + "\n")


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
    for name in names:
        if name in inputs:
            continue
        try:
            inputs[name] = digest(resolve_house(name))  # a bundled house
        except CmnError:
            inputs[name] = f"generated v{GENERATOR_VERSION} seed {house_seed(name)}"
    if args.coarse_map is not None:
        inputs["coarse_map"] = digest(args.coarse_map, *_companions(args.coarse_map))
    for mpp, path in _model_paths(args).items():
        inputs[f"model_{mpp:g}"] = digest(path)
    defaults = [
        dataclasses.asdict(cls())
        for cls in (
            config.RobotConfig,
            config.NavigableConfig,
            config.EnvConfig,
            config.AgentConfig,
            config.PanoramaCamera,
        )
    ]
    if args.task == "HD":  # how its drawings are made
        from cmn_taichi.maps.sketch import SketchStyle

        defaults.append(dataclasses.asdict(SketchStyle()))
    code = json.dumps(
        [__version__, GENERATOR_VERSION, STREAMS_VERSION, defaults], sort_keys=True, default=str
    )
    inputs["code"] = hashlib.sha256(code.encode()).hexdigest()
    return inputs


def _model_paths(args: argparse.Namespace) -> dict[float, Path]:
    """The local-occupancy checkpoint each MPP of an image task needs, by MPP: each coarse
    map's, and for the authors' RMN the forward step's (its map's cells), checked to exist."""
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
    """The files a map or mesh file brings along: a map's .json sidecar, a ROS map's image."""
    from cmn_taichi.maps.io import map_sidecar

    if path.suffix.lower() == ".yaml":
        try:
            import yaml

            image = yaml.safe_load(path.read_text()).get("image")
            return [path.parent / str(image)] if image else []
        except Exception:  # the map loader reports a bad yaml in its own words
            return []
    return [map_sidecar(path)]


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

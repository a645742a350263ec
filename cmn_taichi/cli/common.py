"""Options and output shared by the subcommands."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from cmn_taichi.config import (
    COARSE_METHODS,
    HORIZON_SCALE,
    MAX_HORIZON,
    MAX_SAMPLES,
    MAX_SEED,
    MAX_THREADS,
    PROTOCOLS,
    SKETCH_STYLES,
    AgentConfig,
    CoarseMapConfig,
    EnvConfig,
    NavigableConfig,
    RobotConfig,
    RunConfig,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.scene.loading import UNITS

# --------------------------------------------------------------------------------------------
# Option values, checked at parse time: every numeric option takes one of these types


def number(low: float | None = None, high: float | None = None, low_open: bool = False):
    """argparse type: a finite number in [low, high] (``low_open``: above ``low``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not np.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
        if low is not None and (value <= low if low_open else value < low):
            raise argparse.ArgumentTypeError(
                f"must be {'above' if low_open else 'at least'} {low:g}, got {text}"
            )
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"must be at most {high:g}, got {text}")
        return value

    return parse


def integer(low: int | None = None, high: int | None = None, why: str = ""):
    """argparse type: a whole number in [low, high]; ``why`` explains the upper bound."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
        if low is not None and value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}, got {value}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(
                f"must be at most {high}{f' ({why})' if why else ''}, got {value}"
            )
        return value

    return parse


length = number(0.0, low_open=True)
"""A positive finite length [m]."""

# Counts bounded where they are parsed, so that a mistyped one fails at once, with its limit,
# rather than after an allocation that cannot be made.
seed_number = integer(0, MAX_SEED, "seeds are 32-bit, as NumPy's and torch's own")
sample_count = integer(1, MAX_SAMPLES, "a million panoramas take 77 GB to train on")
thread_count = integer(1, MAX_THREADS, "CPU threads")
MAX_WORKERS = 256
worker_count = integer(1, MAX_WORKERS, "processes on one machine; beyond it, use --ray")
MAX_EPISODES = 100_000
episode_count = integer(1, MAX_EPISODES, "per house and MPP")


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one ``error:`` line (and exit status 2); its
    subcommands' parsers are of the same class."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


COMMA_LIST_OPTIONS = (
    "--pose",
    "--anchor",
    "--origin",
    "--map-origin",
    "--start",
    "--goal",
    "--goal-cell",
    "--sheet",
)


def join_negative_values(argv: list[str]) -> list[str]:
    """``--pose -3,3,-45`` as ``--pose=-3,3,-45``: argparse takes a value that starts with a
    minus sign and is not a plain number for an option, so comma lists of numbers would need
    the ``=`` form."""
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in COMMA_LIST_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-"):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def add_seed_option(parser) -> None:
    """An evaluation's ``--seed``: of its episodes and of every method's draws."""
    from cmn_taichi.config import EvaluationConfig

    parser.add_argument(
        "--seed",
        type=seed_number,
        default=EvaluationConfig.seed,
        help="seed of the episodes and of every method's draws (default %(default)s)",
    )


def add_force_flag(
    parser: argparse.ArgumentParser, help: str = "overwrite output files that already exist"
) -> None:
    parser.add_argument("--force", action="store_true", help=help)


class OldSpelling(argparse.Action):
    """An option's spelling before version 0.2, kept for that one version and hidden from
    ``--help``: it sets what its new spelling ``new`` sets, after a line on stderr saying so.
    ``flag``: it takes no value; ``append``: each use adds a value to a list."""

    def __init__(self, option_strings, dest, new: str, flag=False, append=False, **kwargs):
        super().__init__(option_strings, dest, nargs=0 if flag else None, **kwargs)
        self.new, self.flag, self.append = new, flag, append
        self.help = argparse.SUPPRESS

    def __call__(self, parser, namespace, values, option_string=None):
        print(
            f"warning: {option_string} is now spelt {self.new}; the old spelling goes in the "
            "next version",
            file=sys.stderr,
        )
        if self.flag:
            values = True
        elif self.append:
            values = [*(getattr(namespace, self.dest, None) or []), values]
        setattr(namespace, self.dest, values)


def add_house_argument(parser, many: bool = False, old_mesh: bool = False) -> None:
    """The positional HOUSE (``many``: HOUSE ...): any of the 45 houses or 17 offices by name,
    or a mesh file; with ``old_mesh``, ``--mesh`` too, its old spelling (see
    :func:`house_of`)."""
    parser.add_argument(
        "house",
        metavar="HOUSE",
        nargs="*" if many else "?",
        default=[] if many else None,
        help="a house by name (the bundled test_00, test_01, train_00, or any of the 45 "
        "generated: train_00 .. train_32, val_00 .. val_02, test_00 .. test_08), an office "
        "building (office_train_00 .. office_train_07, office_test_00 .. office_test_08) or a "
        ".glb/.gltf/.obj/.ply mesh file"
        + (" (repeatable; default: the --split)" if many else " (default test_00)"),
    )
    if not old_mesh:
        return
    parser.add_argument(
        "--mesh",
        action=OldSpelling,
        new="HOUSE (positional)",
        append=many,
        dest="mesh",
        default=[] if many else None,
    )


def house_of(args: argparse.Namespace):
    """The house (or, for ``add_house_argument(many=True)``, the houses) the user named, in
    either spelling."""
    if not hasattr(args, "mesh"):
        return args.house
    if isinstance(args.house, list):
        return [*args.house, *args.mesh]
    if args.house is not None and args.mesh is not None:
        raise CmnError("give the house once (as HOUSE, not also as --mesh)")
    return args.house if args.house is not None else args.mesh


def add_max_steps_option(parser) -> None:
    """``--max-steps``, the horizon (a number, or ``scaled`` with the trip), and
    ``--geodesic-range``, the band of trip lengths episodes are drawn in."""
    parser.add_argument(
        "--max-steps",
        type=max_steps,
        default=EnvConfig.horizon,
        help="the horizon: an episode not stopped ends after this many steps (default "
        f"%(default)s, the paper's); scaled: {HORIZON_SCALE:g} steps per forward step of the "
        "episode's geodesic distance, never under 500 (the paper's 500 over the median trip "
        "of our houses, so that a trip through a large building gets the allowance of a "
        "typical one through a home)",
    )
    parser.add_argument(
        "--geodesic-range",
        metavar="MIN,MAX",
        type=geodesic_range,
        default=None,
        help="draw only episodes whose geodesic distance from start to goal lies in MIN-MAX "
        "metres, as PointNav sets split easy, medium and hard (default: any)",
    )


def max_steps(text: str) -> int | str:
    """A horizon of ``--max-steps``: 1 to MAX_HORIZON steps, or ``scaled``."""
    if text == "scaled":
        return text
    try:
        return integer(1, MAX_HORIZON, "15 km of forward steps")(text)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{exc} (or scaled)") from None


def geodesic_range(text: str) -> tuple[float, float]:
    """``MIN,MAX`` [m] of ``--geodesic-range``: finite, 0 <= MIN < MAX."""
    try:
        low, high = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not MIN,MAX in metres: {text!r}") from None
    if not (np.isfinite(low) and np.isfinite(high) and 0 <= low < high):
        raise argparse.ArgumentTypeError(f"MIN,MAX must be finite with 0 <= MIN < MAX: {text!r}")
    return low, high


def add_mesh_argument(parser: argparse.ArgumentParser) -> None:
    """The positional HOUSE (see :func:`add_house_argument`) and its mesh's ``--up`` axis."""
    add_house_argument(parser)
    add_up_flag(parser)


def add_up_flag(parser: argparse.ArgumentParser) -> None:
    """The mesh file's ``--up`` axis and length ``--units``."""
    parser.add_argument(
        "--up",
        choices=("auto", "x", "y", "z"),
        default="auto",
        help="the mesh file's up axis (default auto: the axis a storey high that carries the "
        "floors and ceilings, whatever the format)",
    )
    parser.add_argument(
        "--units",
        choices=tuple(UNITS),
        default="m",
        help="the mesh file's length unit (default m)",
    )


def add_navmesh_options(parser: argparse.ArgumentParser) -> None:
    """A Habitat navmesh for the mesh: ``--navmesh FILE``, or ``--no-navmesh`` to ignore the
    ``NAME.navmesh`` beside ``NAME.glb``."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--navmesh",
        type=Path,
        default=None,
        metavar="FILE",
        help="a Habitat .navmesh of the mesh: navigable space and coarse maps from it, as "
        "Habitat makes them (default: NAME.navmesh beside NAME.glb, where there is one)",
    )
    group.add_argument(
        "--no-navmesh",
        action="store_true",
        help="ignore a navmesh beside the mesh; cut navigable space out of the mesh",
    )


def note_navmesh(world) -> None:
    """Say on stderr which navmesh a world took, and which floor of it."""
    if world.navmesh_note:
        print(world.navmesh_note, file=sys.stderr)


def add_method_options(parser) -> None:
    """The options of the method and the robot that ``evaluate`` and ``navigate`` share: one
    for each field of AgentConfig and EnvConfig that declares one (:func:`cmn_taichi.config.
    option`, where their help lives), ``--protocol``, ``--max-steps`` and ``--geodesic-range``.
    :func:`run_config` reads them into one RunConfig, so that ``navigate`` replays
    ``evaluate``'s episodes with the same settings step for step."""
    parser.add_argument(
        "--protocol",
        choices=PROTOCOLS,
        default="ours",
        help="authors-code: the authors' code's four choices that ours differ from at once "
        "(--lagged-update --path-connectivity 4 --crop-at nearest-free --cell-offset authors; "
        "each option given overrides its own) (default %(default)s)",
    )
    for config in (AgentConfig, EnvConfig):
        for f in fields(config):
            if "help" in f.metadata:
                _add_field_option(parser, f)
    add_max_steps_option(parser)


def _add_field_option(parser, f) -> None:
    """The option of the config field ``f``, default None: a value only where it is given."""
    meta, help = f.metadata, f.metadata["help"]
    flag = meta.get("flag", "--" + f.name.replace("_", "-"))
    if f.type == "bool":
        action = "store_true" if not f.default else "store_false"
        parser.add_argument(flag, dest=f.name, action=action, default=None, help=help)
        return
    kind = {"int": int, "float": float, "str": str}[f.type]
    parse: Callable[[str], Any] = kind
    if "bounds" in meta:
        low, high = meta["bounds"]
        parse = integer(low, high, meta.get("why", "")) if kind is int else number(low, high)
    parser.add_argument(
        flag,
        dest=f.name,
        type=parse,
        choices=meta.get("choices"),
        default=None,
        help=f"{help} (default {f.default})",
    )


def run_config(args: argparse.Namespace) -> RunConfig:
    """The RunConfig of ``add_method_options``: the protocol's, with each option given."""
    base = RunConfig().with_protocol(args.protocol)

    def given(config) -> dict:
        return {
            f.name: getattr(args, f.name)
            for f in fields(config)
            if "help" in f.metadata and getattr(args, f.name) is not None
        }

    scaled = args.max_steps == "scaled"
    env = replace(
        base.env,
        **given(EnvConfig),
        horizon=EnvConfig.horizon if scaled else args.max_steps,
        horizon_scale=HORIZON_SCALE if scaled else 0.0,
        geodesic_range=args.geodesic_range,
    )
    return replace(base, env=env, agent=replace(base.agent, **given(AgentConfig)))


def add_sketch_style_option(
    parser, flag: str = "--sketch-style", what: str = "Task HD's drawings"
) -> None:
    """How the generated houses' drawings are drawn (one of SKETCH_STYLES), under ``flag``."""
    parser.add_argument(
        flag,
        choices=SKETCH_STYLES,
        default=SKETCH_STYLES[0],
        help=f"{what}: thin, pen outlines and furniture as boxes on plain paper; filled, "
        "marker bands and hatched furniture on a notebook page, doorways in the outer wall; "
        "pad, a broad marker's thick streaky walls, desks with chairs and pillars on a squared "
        "pad sheet (default %(default)s)",
    )


def add_coarse_options(parser: argparse.ArgumentParser) -> None:
    """How coarse maps are made (see :class:`cmn_taichi.config.CoarseMapConfig`)."""
    parser.add_argument(
        "--coarse-method",
        choices=COARSE_METHODS,
        default=CoarseMapConfig.method,
        help="point: free where navigable at each cell's centre, as Habitat's get_topdown_view "
        "makes the authors' maps (default); area: occupied where more than --threshold of the "
        "cell's area is",
    )
    parser.add_argument(
        "--threshold",
        type=number(0.0, 1.0),
        default=None,
        help="area method: occupied fraction above which a coarse cell is occupied "
        f"(default {CoarseMapConfig.occupancy_threshold})",
    )
    parser.add_argument(
        "--anchor",
        default=None,
        metavar="X,Y",
        help="point method: world position [m] of the first sample point, e.g. where Habitat's "
        "navmesh bounds start (default: the north-west corner of the navigable bounds); write "
        "--anchor=X,Y when X is negative",
    )


def coarse_config(args: argparse.Namespace) -> CoarseMapConfig:
    """The CoarseMapConfig of the ``add_coarse_options`` options, checked."""
    if args.threshold is not None and args.coarse_method != "area":
        raise CmnError("--threshold applies to --coarse-method area")
    if args.anchor is not None and args.coarse_method != "point":
        raise CmnError("--anchor applies to --coarse-method point")
    threshold = CoarseMapConfig.occupancy_threshold if args.threshold is None else args.threshold
    return CoarseMapConfig(
        method=args.coarse_method,
        occupancy_threshold=threshold,
        anchor=parse_xy(args.anchor, "--anchor"),
    )


def add_arch_option(parser) -> None:
    from cmn_taichi.runtime import ARCHS

    parser.add_argument(
        "--arch", choices=ARCHS, default="cpu", help="Taichi backend (default %(default)s)"
    )


def add_own_map_options(parser, many: bool = False) -> None:
    """``--metric-map`` (``many``: repeatable), its options, ``--coarse-map`` and
    ``--map-origin``: the user's own maps, as navigate and evaluate take them."""
    parser.add_argument(
        "--metric-map",
        type=Path,
        action="append" if many else "store",
        default=[] if many else None,
        help="a metric map instead of a mesh (a ROS map_server .yaml, or a .npy/.png with its "
        ".json sidecar): a 2-D world, Task CG only"
        + (" (repeatable; default: none)" if many else " (default: none)"),
    )
    add_metric_map_options(parser)
    parser.add_argument(
        "--coarse-map",
        type=Path,
        default=None,
        help="your own coarse map (.npy / .png / ROS .yaml; 1 or black = occupied) of the one "
        "house, at the one --mpp (default: the one made from the house)",
    )
    parser.add_argument(
        "--map-origin",
        default=None,
        metavar="X,Y",
        help="world position [m] of --coarse-map's top-left corner (default: its sidecar's, "
        "else the north-west corner of the house's navigable bounds)",
    )


def add_metric_map_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--inflate",
        type=number(0.0),
        default=RobotConfig.radius,
        help="metric maps: grow their obstacles by this much [m], as a robot's SLAM map marks "
        "obstacles where they are (default the robot's radius, %(default)s); 0 takes free "
        "pixels as navigable as they are",
    )
    parser.add_argument(
        "--deskew",
        action="store_true",
        help="metric maps: turn them so that their walls run along the axes (the walls' "
        "direction estimated from the map; the robot's four headings follow the turned axes, "
        "and starts, goals and records stay in the map's frame)",
    )


def parse_xy(text: str | None, option: str) -> tuple[float, float] | None:
    """``"X,Y"`` -> (x, y) [m]; None stays None."""
    if text is None:
        return None
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise CmnError(f"{option} must be X,Y in metres, got {text!r}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise CmnError(f"{option} must be finite, got {text!r}")
    return (x, y)


def parse_pose(text: str, option: str = "--pose") -> tuple[float, float, float]:
    """``"X,Y,HEADING"`` -> (x [m], y [m], heading [deg])."""
    import math

    try:
        x, y, heading_deg = (float(p) for p in text.split(","))
    except ValueError:
        raise CmnError(
            f"{option} must be X,Y,HEADING (metres, metres, degrees), got {text!r}"
        ) from None
    if not all(math.isfinite(v) for v in (x, y, heading_deg)):
        raise CmnError(f"{option} must be finite numbers, got {text!r}")
    return x, y, heading_deg


def load_world_arg(
    args: argparse.Namespace,
    navigable: NavigableConfig = NavigableConfig(),
    coarse: CoarseMapConfig = CoarseMapConfig(),
):
    """The world of the house that ``add_mesh_argument`` options name."""
    from cmn_taichi.sim.world_spec import WorldSpec

    spec = WorldSpec(
        args.house,
        up=args.up,
        units=args.units,
        navigable=navigable,
        coarse=coarse,
        navmesh=getattr(args, "navmesh", None),
        find_navmesh=not getattr(args, "no_navmesh", False),
    )
    world = spec.build()
    note_navmesh(world)
    return world


def emit(args: argparse.Namespace, data: dict, lines: list[str]) -> None:
    """Print ``data`` as JSON with ``--json`` (with ``made_by``: the package's version, commit
    and the date), otherwise the human-readable ``lines``."""
    if getattr(args, "json", False):
        from cmn_taichi.files import dumps
        from cmn_taichi.provenance import made_by

        print(dumps({**data, "made_by": made_by()}, indent=2, sort_keys=True))
    else:
        print("\n".join(lines))


def mpp_list(text: str) -> tuple[float, ...]:
    """argparse type: comma-separated positive meters-per-cell values, e.g. ``0.3,0.4,0.5``,
    each once, in the order given."""
    try:
        values = tuple(dict.fromkeys(float(v) for v in text.split(",") if v.strip()))
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a list of numbers: {text!r}") from None
    if not values or not all(np.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"meters per cell must be positive numbers: {text!r}")
    return values


def add_navigable_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--cell-size",
        type=length,
        default=NavigableConfig.cell_size,
        help="metric-map cell size [m] (default %(default)s)",
    )
    add_floor_height_option(parser)


def add_floor_height_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--floor-height",
        type=number(),
        default=None,
        help="height [m] of the floor of the storey to read, in the mesh's frame (default: the "
        "lowest floor the walls stand on; a house of several storeys is refused without it, "
        "its storeys' floors listed)",
    )


def navigable_config(args: argparse.Namespace):
    """The NavigableConfig of ``add_navigable_options`` (whose types checked the values), or
    of ``add_floor_height_option`` alone (the default cell size)."""
    cell_size = getattr(args, "cell_size", NavigableConfig.cell_size)
    return NavigableConfig(cell_size=cell_size, floor_height=args.floor_height)


def add_executor_options(parser: argparse.ArgumentParser, jobs: str) -> None:
    """--workers and --ray: where ``jobs`` (named for the help) run."""
    from cmn_taichi.evaluation.executors import LOCAL_RAY

    parser.add_argument(
        "--workers",
        type=worker_count,
        default=1,
        help=f"run {jobs} in this many processes on this machine, the cores shared among them "
        "(default %(default)s: in this process); the results are the same either way",
    )
    parser.add_argument(
        "--ray",
        nargs="?",
        const=LOCAL_RAY,
        default=None,
        metavar="ADDRESS",
        help=f"run {jobs} as Ray tasks, one CPU each: on the cluster at ADDRESS (e.g. "
        "10.0.0.1:6379, its head started by `ray start --head`), or without ADDRESS on a Ray "
        "started here; the results are the same as a local run's (needs pip install "
        "'cmn_taichi[ray]'; default: not on Ray)",
    )


def executor(args: argparse.Namespace):
    """The :class:`~cmn_taichi.evaluation.executors.Executor` of ``add_executor_options``:
    --ray and --workers are not given together, and Ray is there when asked for."""
    from cmn_taichi.evaluation.executors import Executor

    return Executor(args.workers, args.ray)

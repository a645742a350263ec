"""``reproduce``: the paper's evaluation (section V) in one command: Tables II-IV as ``evaluate``
runs them, each beside the paper's numbers, in ``tables.md``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cmn_taichi.cli.common import (
    OldSpelling,
    add_arch_option,
    add_executor_options,
    add_force_flag,
    add_json_flag,
    add_seed_option,
    emit,
    executor,
)
from cmn_taichi.evaluation.paper import PAPER_EPISODES, PAPER_SPLIT, PAPER_TABLES
from cmn_taichi.evaluation.reproduction import QUICK_EPISODES, QUICK_HOUSES, paper_tables


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "reproduce",
        help="run the paper's Tables II-IV and write them beside the paper's numbers",
        description="Run the paper's evaluation as section V sets it (Table II: Task CI, RND / "
        "RMN / MCSE / CMN at MPP 0.3 / 0.4 / 0.5; Table III: Task CG, RMN / CMN; Table IV: "
        f"Task HD, RMN / CMN; the {PAPER_SPLIT} split's 9 houses, {PAPER_EPISODES} episodes "
        "each), one evaluate run folder per table in --out, and write tables.md: each table "
        "beside the paper's numbers, with the difference, the episodes behind each cell and "
        "the time of each part. An interrupted reproduction resumes where it stopped; a "
        "finished one, rerun, only rewrites tables.md.",
    )
    parser.add_argument(
        "--tables",
        default=",".join(PAPER_TABLES),
        help="the tables to run, comma-separated, from " + ", ".join(PAPER_TABLES) + " "
        "(default %(default)s); or buildings alone: CMN, RMN, MCSE and RND on the generated "
        "office test split, Tasks CG and CI at MPP 0.3 and 0.5, by trip length (2-10, 10-25 "
        "and 25-100 m), with the horizon scaled to the trip, into buildings.md",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"a reduced version for a first look: the first {QUICK_HOUSES} houses, "
        f"{QUICK_EPISODES} episodes each (default: the paper's size)",
    )
    add_seed_option(parser)
    parser.add_argument(
        "--model",
        type=Path,
        default=None,
        help="a folder of local-occupancy checkpoints for Tables II and IV, as evaluate takes "
        "it (default: the bundled models)",
    )
    parser.add_argument("--models", action=OldSpelling, new="--model", dest="model", type=Path)
    add_arch_option(parser)
    add_executor_options(parser, "the tables' (house, MPP, method) jobs")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cmn_taichi.evaluation.reproduction import (
        TABLES,
        Interrupted,
        Reproduction,
        tables_markdown,
    )

    if args.tables.strip().lower() == "buildings":
        return _buildings(args)
    reproduction = Reproduction(
        args.out, tuple(paper_tables(args.tables)), args.quick, args.seed, args.model, args.force
    )
    try:
        parts, seconds = reproduction.run(executor(args), not args.json, args.arch)
    except Interrupted as stop:
        return _interrupted(stop, args.out)
    text = tables_markdown(parts, seconds, args.quick)
    emit(
        args,
        {"tables": {p["table"]: p for p in parts}, "seconds": seconds, "out": str(args.out)},
        [text.rstrip(), f"wrote {args.out / TABLES}"],
    )
    return 0


def _buildings(args: argparse.Namespace) -> int:
    """``--tables buildings``: the buildings table (see :mod:`cmn_taichi.evaluation.buildings`)."""
    from cmn_taichi.evaluation.buildings import TABLE, Buildings, markdown
    from cmn_taichi.evaluation.reproduction import Interrupted

    buildings = Buildings(args.out, ("CG", "CI"), args.quick, args.seed, args.model, args.force)
    try:
        results, seconds = buildings.run(executor(args), not args.json, args.arch)
    except Interrupted as stop:
        return _interrupted(stop, args.out)
    text = markdown(results, seconds, args.quick)
    data = {"results": results, "seconds": seconds, "out": str(args.out)}
    emit(args, data, [text.rstrip(), f"wrote {args.out / TABLE}"])
    return 0


def _interrupted(stop, out: Path) -> int:
    """Ctrl-C's one line: how many episodes are kept, and how to resume them."""
    print(
        f"error: interrupted; {stop.kept} episodes are kept in {out}: run the same command to "
        "resume",
        file=sys.stderr,
    )
    return 130

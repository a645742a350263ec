"""``reproduce``: the paper's evaluation (section V) in one command: Tables II-IV as ``evaluate``
runs them, each beside the paper's numbers, in ``tables.md``."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from cmn_taichi.cli.common import (
    add_executor_options,
    add_force_flag,
    add_json_flag,
    add_seed_option,
    emit,
    executor,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.paper import PAPER_EPISODES, PAPER_SPLIT, PAPER_TABLES, PaperTable
from cmn_taichi.evaluation.spec import EvaluationSpec
from cmn_taichi.files import read_json, write_atomically
from cmn_taichi.folders import LOCK, check_output_folder, hold, refuse_links
from cmn_taichi.runtime import ARCHS

QUICK_HOUSES, QUICK_EPISODES = 3, 5  # --quick: a first look, in minutes
TABLES, RUN = "tables.md", "reproduction.json"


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
        "(default %(default)s)",
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help=f"a reduced version for a first look: the first {QUICK_HOUSES} houses, "
        f"{QUICK_EPISODES} episodes each (default: the paper's size)",
    )
    add_seed_option(parser)
    parser.add_argument(
        "--models",
        type=Path,
        default=None,
        help="a folder of local-occupancy checkpoints for Tables II and IV, as evaluate takes "
        "it (default: the bundled models)",
    )
    parser.add_argument(
        "--arch", choices=ARCHS, default="cpu", help="Taichi backend (default %(default)s)"
    )
    add_executor_options(parser, "the tables' (house, MPP, method) jobs")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    add_force_flag(parser)
    add_json_flag(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    tables = _tables(args.tables)
    # a table's folder linked elsewhere would take its records out of the reproduction's
    refuse_links(args.out, [TABLES, RUN, *(_table_folder(t) for t in PAPER_TABLES.values())])
    _check_folder(args.out, args.force)
    with hold(args.out):  # for the run's life; each table's folder is held by its experiment
        return _reproduce(args, tables)


def _reproduce(args: argparse.Namespace, tables: list[PaperTable]) -> int:
    from cmn_taichi.evaluation.experiment import Experiment, run_experiments

    experiments = [
        Experiment(_spec(args, table), args.out / _table_folder(table), args.force)
        for table in tables
    ]
    began = time.perf_counter()
    try:
        results = run_experiments(
            experiments, executor(args), not args.json, args.arch, name="reproduce"
        )
    except KeyboardInterrupt:
        _add_time(args.out, time.perf_counter() - began, args, tables)
        kept = sum(len(e.folder.records) for e in experiments if e.folder is not None)
        print(
            f"error: interrupted; {kept} episodes are kept in {args.out}: run the same command "
            "to resume",
            file=sys.stderr,
        )
        return 130
    seconds = _add_time(args.out, time.perf_counter() - began, args, tables)
    parts = [
        _part(table, result.summary, experiment.out)
        for table, result, experiment in zip(tables, results, experiments, strict=True)
    ]
    text = tables_markdown(parts, seconds, args.quick)
    write_atomically(args.out / TABLES, text)
    emit(
        args,
        {"tables": {p["table"]: p for p in parts}, "seconds": seconds, "out": str(args.out)},
        [text.rstrip(), f"wrote {args.out / TABLES}"],
    )
    return 0


def _tables(text: str) -> list[PaperTable]:
    names = list(dict.fromkeys(t.strip().upper() for t in text.split(",") if t.strip()))
    unknown = [n for n in names if n not in PAPER_TABLES]
    if unknown or not names:
        what = ", ".join(unknown) if unknown else repr(text)
        raise CmnError(f"unknown table {what}; choose from {', '.join(PAPER_TABLES)}")
    return [PAPER_TABLES[n] for n in names]


def _check_folder(out: Path, force: bool) -> None:
    """A reproduction's folder: new, empty, or one that holds a reproduction, finished or cut
    short before its first record of time (which resumes; each table's evaluate folder checks
    its own settings)."""
    check_output_folder(out)
    own = {TABLES, RUN, LOCK, *(_table_folder(t) for t in PAPER_TABLES.values())}
    others = [p.name for p in out.iterdir() if p.name not in own] if out.is_dir() else []
    if others and not (out / RUN).is_file() and not force:
        raise CmnError(f"{out} is not empty and holds no reproduction; choose another --out")


def _table_folder(table: PaperTable) -> str:
    return f"table_{table.name}"


def _spec(args: argparse.Namespace, table: PaperTable) -> EvaluationSpec:
    """The evaluation that runs ``table``: every other field the default a separate
    ``evaluate`` run takes."""
    return EvaluationSpec(
        task=table.task,
        methods=tuple(table.methods),
        mpps=None if table.task == "HD" else tuple(table.mpps),
        split=PAPER_SPLIT,
        houses=QUICK_HOUSES if args.quick else None,
        episodes=QUICK_EPISODES if args.quick else PAPER_EPISODES,
        seed=args.seed,
        models=args.models if table.task != "CG" else None,
    )


def _add_time(out: Path, seconds: float, args: argparse.Namespace, tables) -> float:
    """The reproduction's wall-clock time so far: this run's ``seconds`` added to those of the
    earlier runs of the same reproduction (kept in reproduction.json)."""
    settings = {"quick": args.quick, "seed": args.seed, "tables": [t.name for t in tables]}
    try:
        previous = read_json(out / RUN, "reproduction record", {"seconds": float}) or {}
    except CmnError:
        previous = {}  # its time so far is lost; the tables themselves are in their folders
    same = previous.get("settings") == settings
    total = round(float(previous["seconds"]) + seconds if same else seconds, 1)
    write_atomically(out / RUN, json.dumps({"settings": settings, "seconds": total}) + "\n")
    return total


def _part(table: PaperTable, summary: dict, folder: Path) -> dict:
    """One table's rows: ours, the paper's and the difference per method and MPP [%], the
    episodes and houses behind each, and the time its jobs took."""
    from cmn_taichi.evaluation.run_folder import read_times

    results = summary["results"].get(table.task, {})
    rows = []
    for method in table.methods:
        for mpp in table.mpps:
            key = f"{mpp:g}"
            ours = results.get(method, {}).get(key)
            sr, spl = table.numbers[method][key]
            row = {"method": method, "mpp": key, "paper_sr": sr, "paper_spl": spl}
            if ours is not None:
                row |= {
                    "sr": round(100 * ours["sr"], 1),
                    "spl": round(100 * ours["spl"], 1),
                    "episodes": ours["episodes"],
                    "houses": ours["houses"],
                }
            rows.append(row)
    job_seconds = sum(read_times(folder).values())
    return {
        "table": table.name,
        "title": table.title,
        "task": table.task,
        "rows": rows,
        "job_seconds": round(job_seconds, 1),
        "folder": str(folder),
    }


def tables_markdown(parts: list[dict], seconds: float, quick: bool) -> str:
    """tables.md: each table, ours beside the paper's with the difference, per method and
    MPP; the episodes behind each cell; the time of each part and of the whole."""
    from cmn_taichi.evaluation.methods import METHODS

    size = (
        f"the first {QUICK_HOUSES} test houses, {QUICK_EPISODES} episodes each, --quick"
        if quick
        else f"the 9 test houses, {PAPER_EPISODES} episodes each"
    )
    lines = [
        "# The paper's tables, reproduced",
        "",
        f"Generated houses ({size}) against the paper's Gibson test houses; SR and SPL in "
        "percent, averaged over houses; difference = ours - paper.",
        "",
    ]
    for part in parts:
        lines += [
            f"## Table {part['table']}: {part['title']}",
            "",
            "| Method | MPP | SR | paper | diff | SPL | paper | diff | episodes (houses) |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for row in part["rows"]:
            label = METHODS[row["method"]].label
            mpp = "drawn" if part["task"] == "HD" else row["mpp"]
            if "sr" not in row:
                lines.append(
                    f"| {label} | {mpp} | - | {row['paper_sr']:.1f} | - | - | "
                    f"{row['paper_spl']:.1f} | - | 0 |"
                )
                continue
            lines.append(
                f"| {label} | {mpp} | {row['sr']:.1f} | {row['paper_sr']:.1f} | "
                f"{row['sr'] - row['paper_sr']:+.1f} | {row['spl']:.1f} | {row['paper_spl']:.1f} | "
                f"{row['spl'] - row['paper_spl']:+.1f} | {row['episodes']} ({row['houses']}) |"
            )
        lines += ["", f"Its jobs took {_duration(part['job_seconds'])} ({part['folder']}).", ""]
    lines.append(
        f"Wall-clock time of the whole reproduction: {_duration(seconds)} (the jobs' times add up "
        "to more where workers ran them side by side)."
    )
    return "\n".join(lines) + "\n"


def _duration(seconds: float) -> str:
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest} s" if minutes else f"{rest} s"

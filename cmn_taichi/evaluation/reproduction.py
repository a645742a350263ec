"""The paper's evaluation (section V) as one object: :class:`Reproduction` runs Tables II-IV as
separate evaluations would (one run folder per table, each an
:class:`~cmn_taichi.evaluation.experiment.Experiment`), all their jobs in one pool, and writes
``tables.md``: each table beside the paper's numbers.

    Reproduction(Path("paper"), quick=True).run(Executor(workers=2))
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.paper import PAPER_EPISODES, PAPER_SPLIT, PAPER_TABLES, PaperTable
from cmn_taichi.evaluation.spec import EvaluationSpec
from cmn_taichi.files import dumps, read_json, write_atomically
from cmn_taichi.folders import LOCK, check_output_folder, hold, refuse_links

QUICK_HOUSES, QUICK_EPISODES = 3, 5  # quick: a first look, in minutes
TABLES, RUN = "tables.md", "reproduction.json"


def paper_tables(text: str) -> list[PaperTable]:
    """The tables named in ``text`` (comma-separated: II, III, IV).

    Raises:
        CmnError: an unknown table, or none.
    """
    names = list(dict.fromkeys(t.strip().upper() for t in text.split(",") if t.strip()))
    unknown = [n for n in names if n not in PAPER_TABLES]
    if unknown or not names:
        what = ", ".join(unknown) if unknown else repr(text)
        raise CmnError(
            f"unknown table {what}; choose from {', '.join(PAPER_TABLES)} (or buildings, alone)"
        )
    return [PAPER_TABLES[n] for n in names]


class Interrupted(Exception):
    """A reproduction stopped by Ctrl-C, with the episodes its folders keep."""

    def __init__(self, kept: int):
        super().__init__(f"{kept} episodes kept")
        self.kept = kept


@dataclass(frozen=True)
class Reproduction:
    """Tables II-IV (or some of them) into ``out``: ``quick`` runs the first QUICK_HOUSES
    houses, QUICK_EPISODES episodes each; ``model``: the local-occupancy checkpoints of Tables
    II and IV (None: the bundled ones); ``force``: replace a folder holding something else."""

    out: Path
    tables: tuple[PaperTable, ...] = tuple(PAPER_TABLES.values())
    quick: bool = False
    seed: int = 0
    model: Path | None = None
    force: bool = False

    def spec(self, table: PaperTable) -> EvaluationSpec:
        """The evaluation that runs ``table``: every other field the default a separate
        ``evaluate`` run takes."""
        return EvaluationSpec(
            task=table.task,
            methods=tuple(table.methods),
            mpps=None if table.task == "HD" else tuple(table.mpps),
            split=PAPER_SPLIT,
            houses=QUICK_HOUSES if self.quick else None,
            episodes=QUICK_EPISODES if self.quick else PAPER_EPISODES,
            seed=self.seed,
            models=self.model if table.task != "CG" else None,
        )

    def run(self, executor, progress: bool = True, arch: str = "cpu") -> tuple[list[dict], float]:
        """Run the tables' jobs (those not yet in their folders) and write tables.md; each
        table's rows (see :func:`table_rows`) and the reproduction's wall-clock time so far.

        Raises:
            CmnError: ``out`` holds something else, or a table's folder a run of other inputs.
            Interrupted: Ctrl-C; the finished episodes are kept, and the same call resumes.
        """
        from cmn_taichi.evaluation.experiment import Experiment, run_experiments

        # a table's folder linked elsewhere would take its records out of the reproduction's
        refuse_links(self.out, [TABLES, RUN, *(_table_folder(t) for t in PAPER_TABLES.values())])
        _check_folder(self.out, self.force)
        with hold(self.out):  # for the run's life; each table's folder is held by its own
            experiments = [
                Experiment(self.spec(table), self.out / _table_folder(table), self.force)
                for table in self.tables
            ]
            began = time.perf_counter()
            try:
                results = run_experiments(experiments, executor, progress, arch, name="reproduce")
            except KeyboardInterrupt:
                self._add_time(time.perf_counter() - began)
                raise Interrupted(
                    sum(len(e.folder.records) for e in experiments if e.folder is not None)
                ) from None
            seconds = self._add_time(time.perf_counter() - began)
            parts = [
                table_rows(table, result.summary, experiment.out)
                for table, result, experiment in zip(self.tables, results, experiments, strict=True)
            ]
            write_atomically(self.out / TABLES, tables_markdown(parts, seconds, self.quick))
        return parts, seconds

    def _add_time(self, seconds: float) -> float:
        """The reproduction's wall-clock time so far: this run's ``seconds`` added to those of
        the earlier runs of the same reproduction (kept in reproduction.json)."""
        settings = {"quick": self.quick, "seed": self.seed, "tables": [t.name for t in self.tables]}
        try:
            previous = read_json(self.out / RUN, "reproduction record", {"seconds": float}) or {}
        except CmnError:
            previous = {}  # its time so far is lost; the tables themselves are in their folders
        same = previous.get("settings") == settings
        total = round(float(previous["seconds"]) + seconds if same else seconds, 1)
        from cmn_taichi.provenance import made_by

        record = {"settings": settings, "seconds": total, "made_by": made_by()}
        write_atomically(self.out / RUN, dumps(record) + "\n")
        return total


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


def table_rows(table: PaperTable, summary: dict, folder: Path) -> dict:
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
                    **{
                        f"{k}_interval": [round(100 * v, 1) for v in ours[f"{k}_interval"]]
                        for k in ("sr", "spl")
                        if ours.get(f"{k}_interval") is not None
                    },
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
        "percent, averaged over houses; difference = ours - paper; 95 % intervals: a bootstrap "
        "of the houses and of the episodes within each (for SR never narrower than Wilson's "
        "over the cell's episodes).",
        "",
    ]
    for part in parts:
        lines += [
            f"## Table {part['table']}: {part['title']}",
            "",
            "| Method | MPP | SR | paper | diff | SPL | paper | diff | episodes (houses) | "
            "SR 95 % | SPL 95 % |",
            "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for row in part["rows"]:
            label = METHODS[row["method"]].label
            mpp = "drawn" if part["task"] == "HD" else row["mpp"]
            if "sr" not in row:
                lines.append(
                    f"| {label} | {mpp} | - | {row['paper_sr']:.1f} | - | - | "
                    f"{row['paper_spl']:.1f} | - | 0 | - | - |"
                )
                continue
            lines.append(
                f"| {label} | {mpp} | {row['sr']:.1f} | {row['paper_sr']:.1f} | "
                f"{row['sr'] - row['paper_sr']:+.1f} | {row['spl']:.1f} | {row['paper_spl']:.1f} | "
                f"{row['spl'] - row['paper_spl']:+.1f} | {row['episodes']} ({row['houses']}) | "
                f"{_bounds(row.get('sr_interval'))} | {_bounds(row.get('spl_interval'))} |"
            )
        lines += ["", f"Its jobs took {duration(part['job_seconds'])} ({part['folder']}).", ""]
    lines.append(
        f"Wall-clock time of the whole reproduction: {duration(seconds)} (the jobs' times add up "
        "to more where workers ran them side by side)."
    )
    return "\n".join(lines) + "\n"


def _bounds(interval: list[float] | None) -> str:
    return "-" if interval is None else f"{interval[0]:.1f}-{interval[1]:.1f}"


def duration(seconds: float) -> str:
    """``seconds`` as minutes and seconds: "36 min 37 s"."""
    minutes, rest = divmod(round(seconds), 60)
    return f"{minutes} min {rest} s" if minutes else f"{rest} s"

"""CMN beyond houses: the buildings table, CMN against RMN, MCSE and RND on the generated office
test split, by trip length, with the horizon that scales with the trip.

    Buildings(Path("buildings"), quick=True).run(Executor(workers=2))

Each (task, band) is one evaluate run folder (``CG_near``, ``CI_far``, ...): the office test
split, the four methods at MPP 0.3 and 0.5, episodes drawn with their geodesic distance in the
band (``EnvConfig.geodesic_range``) and a horizon of max(500, ceil(13 d / 0.15)) steps
(``EnvConfig.horizon_scale``, :data:`~cmn_taichi.config.HORIZON_SCALE`). All of them run in
one pool, resume as evaluations do, and ``buildings.md`` shows each task's table: a row per
method and band, SR and SPL per MPP with their 95 % intervals and the episodes behind them,
and the time of the run.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

from cmn_taichi.config import HORIZON_SCALE, EnvConfig, RunConfig
from cmn_taichi.evaluation.spec import EvaluationSpec
from cmn_taichi.files import dumps, read_json, write_atomically
from cmn_taichi.folders import check_output_folder, hold

BANDS: dict[str, tuple[float, float]] = {
    "near": (2.0, 10.0),
    "mid": (10.0, 25.0),
    "far": (25.0, 100.0),
}
"""Trip lengths [m] of geodesic distance, as PointNav sets split easy, medium and hard: within
a few rooms (a cellular office is 3-4 m wide), along a corridor, and across the floor plate
(the test offices are 43-85 m long)."""
METHODS = ("rnd", "rmn", "mcse", "cmn")
MPPS = (0.3, 0.5)
SPLIT = "office_test"
EPISODES = 10  # per office, band and MPP: 90 episodes a cell
QUICK_OFFICES, QUICK_EPISODES = 3, 3
TABLE, RUN = "buildings.md", "buildings.json"


@dataclass(frozen=True)
class Buildings:
    """The buildings table into ``out``, for ``tasks`` (CG and CI): ``quick`` runs the first
    QUICK_OFFICES offices, QUICK_EPISODES episodes each; ``model``: the local-occupancy
    checkpoints of Task CI (None: the bundled ones)."""

    out: Path
    tasks: tuple[str, ...] = ("CG", "CI")
    quick: bool = False
    seed: int = 0
    model: Path | None = None
    force: bool = False

    def spec(self, task: str, band: str) -> EvaluationSpec:
        """The evaluation of one task in one band of trip lengths."""
        env = replace(EnvConfig(), horizon_scale=HORIZON_SCALE, geodesic_range=BANDS[band])
        return EvaluationSpec(
            task=task,
            methods=METHODS,
            mpps=MPPS,
            split=SPLIT,
            houses=QUICK_OFFICES if self.quick else None,
            episodes=QUICK_EPISODES if self.quick else EPISODES,
            seed=self.seed,
            run=RunConfig(env=env),
            models=self.model if task != "CG" else None,
        )

    def folders(self) -> list[tuple[str, str, Path]]:
        """(task, band, run folder) of every part."""
        return [(t, b, self.out / f"{t}_{b}") for t in self.tasks for b in BANDS]

    def run(self, executor, progress: bool = True, arch: str = "cpu") -> tuple[dict, float]:
        """Run every part's jobs (those not yet in their folders) and write buildings.md; the
        results (``results[task][band]``, as :func:`~cmn_taichi.evaluation.report.summarise`
        gives a task's) and the wall-clock time so far.

        Raises:
            CmnError: ``out`` is a file or another run holds it, or a part's folder holds a
                run of other inputs.
            Interrupted: Ctrl-C; the finished episodes are kept, and the same call resumes.
        """
        from cmn_taichi.evaluation.experiment import Experiment, run_experiments
        from cmn_taichi.evaluation.reproduction import Interrupted

        check_output_folder(self.out)
        with hold(self.out):
            parts = self.folders()
            experiments = [Experiment(self.spec(t, b), f, self.force) for t, b, f in parts]
            began = time.perf_counter()
            try:
                outcomes = run_experiments(experiments, executor, progress, arch, name="buildings")
            except KeyboardInterrupt:  # as a reproduction says it: the episodes kept
                self._add_time(time.perf_counter() - began)
                kept = sum(len(e.folder.records) for e in experiments if e.folder is not None)
                raise Interrupted(kept) from None
            seconds = self._add_time(time.perf_counter() - began)
            results: dict = {}
            for (task, band, _), outcome in zip(parts, outcomes, strict=True):
                results.setdefault(task, {})[band] = outcome.summary["results"].get(task, {})
            write_atomically(self.out / TABLE, markdown(results, seconds, self.quick))
        return results, seconds

    def _add_time(self, seconds: float) -> float:
        """The wall-clock time of the run so far, kept in buildings.json across resumptions."""
        from cmn_taichi.errors import CmnError
        from cmn_taichi.provenance import made_by

        settings = {"quick": self.quick, "seed": self.seed, "tasks": list(self.tasks)}
        try:
            previous = read_json(self.out / RUN, "buildings record", {"seconds": float}) or {}
        except CmnError:
            previous = {}
        same = previous.get("settings") == settings
        total = round(float(previous["seconds"]) + seconds if same else seconds, 1)
        record = {"settings": settings, "seconds": total, "made_by": made_by()}
        write_atomically(self.out / RUN, dumps(record) + "\n")
        return total


def markdown(results: dict, seconds: float, quick: bool) -> str:
    """buildings.md: per task, a row per method and band, SR and SPL per MPP with their 95 %
    intervals, and the episodes (offices) behind each pair."""
    from cmn_taichi.evaluation.methods import METHODS as TABLE_OF_METHODS
    from cmn_taichi.evaluation.report import result_cells
    from cmn_taichi.evaluation.reproduction import duration

    offices, episodes = (QUICK_OFFICES, QUICK_EPISODES) if quick else (9, EPISODES)
    bands = ", ".join(f"{b} {lo:g}-{hi:g} m" for b, (lo, hi) in BANDS.items())
    lines = [
        "# CMN in office buildings",
        "",
        f"The generated office test split (the first {offices} of office_test_00 .. "
        f"office_test_08), {episodes} episodes per office, band and MPP, seed drawn as evaluate "
        f"draws it; trips by geodesic distance ({bands}); a horizon of max(500, ceil("
        f"{HORIZON_SCALE:g} d / 0.15)) steps. SR and SPL in percent, averaged over offices, "
        "with 95 % intervals (a bootstrap of the offices and of the episodes within each).",
        "",
    ]
    header = " | ".join(f"MPP {m:g} SR | MPP {m:g} SPL | n" for m in MPPS)
    for task, by_band in results.items():
        lines += [f"## Task {task}", "", f"| Method | trips | {header} |"]
        lines.append("|---|---|" + "---:|" * (3 * len(MPPS)))
        for method in METHODS:
            for band in BANDS:
                cells = []
                for mpp in MPPS:
                    cells += result_cells(by_band.get(band, {}).get(method, {}).get(f"{mpp:g}"))
                label = TABLE_OF_METHODS[method].label
                lines.append(f"| {label} | {band} | " + " | ".join(cells) + " |")
        lines.append("")
    lines.append(f"Wall-clock time of the run: {duration(seconds)}.")
    return "\n".join(lines) + "\n"

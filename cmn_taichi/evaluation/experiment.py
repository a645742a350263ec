"""The experiment engine: an :class:`Experiment` runs an :class:`~cmn_taichi.evaluation.spec.
EvaluationSpec` into a run folder, its (house, MPP, method) jobs here, in worker processes or on
Ray, and gives back :class:`Results`; :func:`load_results` reads a finished folder back.

    from cmn_taichi import EvaluationSpec, Experiment
    results = Experiment(EvaluationSpec(task="CG", methods=("cmn",), episodes=5), "out").run()
    print(results.to_markdown())

A job depends on nothing but its arguments (the spec, the house's world spec, the MPP and the
method), so it gives the same records in any process, on any machine, in any order; the folder
keeps each job's records as it finishes, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.executors import Executor
from cmn_taichi.evaluation.methods import METHODS, MethodSpec
from cmn_taichi.evaluation.report import markdown_table, mpp_key, summarise
from cmn_taichi.evaluation.run_folder import (
    RESULTS,
    TABLE,
    RunFolder,
    read_records,
)
from cmn_taichi.evaluation.spec import EvaluationSpec, input_digests
from cmn_taichi.files import dumps, read_json, write_atomically
from cmn_taichi.folders import check_output_folder, hold
from cmn_taichi.sim.world_spec import WorldSpec, cached_world

LOCKSTEP = 256
"""Most episodes of a job stepped at once (a slot takes the next episode as one ends, which
changes no episode): a job of many episodes holds this many beliefs, not one per episode."""


@dataclass(frozen=True)
class House:
    """One house of a run: its world, and the episodes file's episodes on it (if any)."""

    world: WorldSpec
    pointnav: tuple = ()  # PointNavEpisode, the first --episodes of the file's on this scene

    @property
    def name(self) -> str:
        return self.world.name

    def count(self, spec: EvaluationSpec) -> int:
        """Episodes per (MPP, method) job: the file's on this scene, else the spec's."""
        return len(self.pointnav) if self.pointnav else int(spec.episode_count or 0)


@dataclass
class JobResult:
    """What one (house, MPP, method) job gives back: its episodes' records, its figures (file
    name: PNG bytes) and how its mesh was read (:func:`~cmn_taichi.scene.mesh.mesh_frame`'s;
    None for a metric map)."""

    house: str
    mpp: str
    method: str
    records: list[dict]
    figures: dict[str, bytes]
    frame: tuple[dict, str] | None
    seconds: float  # the job's wall-clock time


class Progress:
    """A progress bar over an experiment's episodes, and the lines it writes as jobs finish
    (none where ``shown`` is False). Jobs run in this process tell it as they go: the episodes
    drawn so far (in the bar's text, at most twice a second) and each episode's end; jobs in
    other processes or on Ray move it as each finishes."""

    def __init__(self, total: int, done: int, name: str, shown: bool = True):
        from tqdm import tqdm

        self.bar = tqdm(total=total, initial=done, desc=name, unit="episode", disable=not shown)
        self.shown, self.counted, self.drawn_at = shown, 0, 0.0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc) -> None:
        self.bar.close()  # its line ended before an error is printed

    def write(self, line: str) -> None:
        if self.shown:
            self.bar.write(line)

    def drawn(self, what: str, total: int, done: int) -> None:
        now = time.monotonic()
        if done == total:
            self.bar.set_postfix_str(f"{what}: {total} episodes drawn, running them")
        elif now - self.drawn_at >= 0.5:
            self.bar.set_postfix_str(f"{what}: drawing episodes, {done} of {total}")
            self.drawn_at = now

    def ended(self, count: int) -> None:
        self.counted += count
        self.bar.update(count)

    def finished(self, text: str, count: int) -> None:
        """A job of ``count`` episodes finished (those not yet counted move the bar)."""
        self.bar.set_postfix_str(text)
        self.bar.update(count - self.counted)
        self.counted = 0


_PROGRESS: contextvars.ContextVar[Progress | None] = contextvars.ContextVar(
    "progress", default=None
)  # read by the jobs run in this process only


class Experiment:
    """An evaluation run into the folder ``out``: resumed where an earlier run of the same
    spec and inputs stopped there, refused where the folder holds another run (unless
    ``force``, which replaces it)."""

    def __init__(self, spec: EvaluationSpec, out: str | Path, force: bool = False):
        self.spec, self.out, self.force = spec, Path(out), force
        self.houses: list[House] = []
        self.folder: RunFolder | None = None
        self.jobs: list[tuple[House, float, str]] = []
        self.frames: dict[str, dict] = {}  # how each mesh of the run was read, by house
        self.notes: list[str] = []  # what loading the user's files had to say (a navmesh taken)
        self.exported: int | None = None  # episodes written by export_episodes
        self.settings: dict = {}  # run.json's, as this run made them (prepare)

    @property
    def total(self) -> int:
        """Episodes of the whole evaluation."""
        per_house = sum(house.count(self.spec) for house in self.houses)
        return per_house * len(self.spec.mpp_values) * len(self.spec.methods)

    @property
    def done(self) -> int:
        """Episodes already in the folder."""
        return self.total - sum(house.count(self.spec) for house, _, _ in self.jobs)

    @property
    def resumed(self) -> bool:
        """The run goes on from an earlier run's records in its folder."""
        return self.folder is not None and self.folder.resumed

    def prepare(self) -> None:
        """Check every input (a bad one is refused before anything is written), read the
        folder, and list the jobs it lacks. :meth:`run` calls it; call it first to see
        :attr:`total` and :attr:`done`."""
        spec = self.spec
        self.houses = self._houses()
        settings = spec.settings()
        settings["inputs"] = input_digests(spec, [h.world for h in self.houses])
        self.settings = settings
        own = {m: METHODS[m].own_parameters(spec.run) for m in spec.methods}
        counts = {house.name: house.count(spec) for house in self.houses}
        self.folder = RunFolder(
            self.out, settings, self.force, {m: p for m, p in own.items() if p}, counts
        )
        done = {(r["method"], r["mpp"], r["house"]) for r in self.folder.records}
        self.jobs = [
            (house, mpp, method)
            for house in self.houses
            for mpp in spec.mpp_values
            for method in spec.methods
            if (method, mpp_key(mpp), house.name) not in done
        ]

    def run(
        self,
        executor: Executor = Executor(),
        progress: bool = True,
        arch: str = "cpu",
        export_episodes: Path | None = None,
    ) -> Results:
        """Run the jobs the folder lacks and write results.json and table.md; the results.

        Args:
            executor: where the jobs run (here, N processes, or Ray).
            progress: show a progress bar on stderr.
            arch: Taichi's backend.
            export_episodes: also write the run's episodes there as habitat-lab PointNav.
        """
        return run_experiments([self], executor, progress, arch, export_episodes)[0]

    def add(self, job: JobResult) -> None:
        """A finished job's records and figures, into the folder."""
        assert self.folder is not None
        self.folder.append(job.records, job.figures, job.seconds)
        if job.frame is not None:
            self.frames.setdefault(job.house, job.frame[0])

    def finish(self) -> Results:
        """Write results.json and table.md over the run's houses, MPPs and methods (the
        folder's records put in one order first); the results."""
        assert self.folder is not None
        spec, names = self.spec, [house.name for house in self.houses]
        records = self.folder.finish(names)
        mpps = [mpp_key(m) for m in spec.mpp_values]
        methods = list(spec.methods)
        chosen = [
            r
            for r in records
            if r["method"] in methods and r["mpp"] in mpps and r["house"] in names
        ]
        results = summarise(chosen)
        table = markdown_table(results, spec.task, methods, mpps)
        dropped = [r for r in chosen if "dropped" in r and r["method"] == methods[0]]
        if dropped:
            reasons = sorted({r["dropped"] for r in dropped})
            counts = ", ".join(f"{sum(r['dropped'] == w for r in dropped)} {w}" for w in reasons)
            table += f"\nDropped from the episodes file: {counts}.\n"
        summary = {"results": results, "houses": names, "settings": self.settings}
        write_atomically(self.out / RESULTS, dumps(summary, indent=2) + "\n")
        write_atomically(self.out / TABLE, table)
        return Results(self.out, summary, chosen, table, spec)

    def export_episodes(self, path: Path) -> dict:
        """Write the run's episodes (each (house, MPP)'s, as its first method ran them; an
        episode of the episodes file once, under its own id) to ``path`` as habitat-lab
        PointNav episodes; what was written."""
        from cmn_taichi.sim.pointnav import habitat_heights, to_pointnav, write_episodes

        assert self.folder is not None
        first = self.spec.methods[0]
        out, seen = [], set()
        for house in self.houses:
            world = cached_world(house.world)
            path_of = house.world.path
            scene_id = f"{house.name}.glb" if path_of is None else self._scene_id(path_of)
            for record in self.folder.records:
                if record["house"] != house.name or record["method"] != first:
                    continue
                if "dropped" in record:
                    continue
                episode_id = record.get("episode_id") or (
                    f"{house.name}_mpp{record['mpp']}_{record['episode']:03d}"
                )
                if (scene_id, episode_id) not in seen:
                    seen.add((scene_id, episode_id))
                    heights = habitat_heights(world, [record["start"][:2], record["goal"]])
                    out.append(to_pointnav(episode_id, scene_id, record, tuple(heights)))
        write_episodes(path, out)
        self.exported = len(out)
        return {"file": str(path), "episodes": len(out)}

    def _scene_id(self, path: Path) -> str:
        """A scene's id in an exported file: its path under the scenes folder, else its name."""
        if self.spec.scenes_dir is not None:
            try:
                return path.resolve().relative_to(self.spec.scenes_dir.resolve()).as_posix()
            except ValueError:
                pass
        return path.name

    def _houses(self) -> list[House]:
        """The houses of the meshes, the metric maps, the episodes file or the split; the
        user's files are read here, before anything is written, so that a bad one is refused
        at once."""
        from cmn_taichi.scene.houses import house_names, is_generated

        spec = self.spec
        if spec.task == "HD":
            names = [str(m) for m in spec.meshes] or house_names(spec.split)[: spec.houses]
            unknown = [n for n in names if not is_generated(n)]
            if unknown:
                raise CmnError(
                    "Task HD draws generated houses (train_00 .. test_08, office_train_00 .. "
                    f"office_test_08), not {unknown[0]}"
                )
            return [House(spec.split_world(name)) for name in names]
        if spec.episodes_file is not None:
            return self._scenes()
        if spec.meshes:
            worlds = [spec.world(_mesh_source(m)) for m in spec.meshes]
        elif spec.metric_maps:
            missing = [str(p) for p in spec.metric_maps if not Path(p).is_file()]
            if missing:
                raise CmnError(f"map file not found: {missing[0]}")
            worlds = [spec.world(metric_map=Path(p)) for p in spec.metric_maps]
        else:
            names = house_names(spec.split)[: spec.houses]
            return [House(spec.split_world(name)) for name in names]
        if len({w.name for w in worlds}) != len(worlds):
            raise CmnError("two house files share a name; rename one")
        for world in worlds:
            self._check(world)
        return [House(world) for world in worlds]

    def _scenes(self) -> list[House]:
        """The scenes of the episodes file, each with its episodes (the first ``episodes`` of
        them), in the order they first appear; their meshes are read here."""
        from cmn_taichi.sim.pointnav import find_scene, read_episodes

        spec = self.spec
        assert spec.episodes_file is not None
        items = read_episodes(spec.episodes_file)
        scenes_dir = spec.scenes_dir or spec.episodes_file.parent
        by_scene: dict[str, list] = {}
        for item in items:
            by_scene.setdefault(item.scene_id, []).append(item)
        paths = {scene: find_scene(scene, scenes_dir) for scene in by_scene}
        if len({p.stem for p in paths.values()}) != len(paths):
            raise CmnError("two scenes of the episodes file share a name; rename one")
        houses = []
        for scene, path in paths.items():
            house = House(spec.world(path), tuple(by_scene[scene][: spec.episodes]))
            self._check(house.world)
            houses.append(house)
        return houses

    def _check(self, world: WorldSpec) -> None:
        """Read a user's world now (kept for this process's first job on it)."""
        built = cached_world(world)
        if built.navmesh_note:
            self.notes.append(built.navmesh_note)


def _mesh_source(mesh: Path | str) -> Path | str:
    """A mesh given to a run: a file, or a house name as every command takes it (bundled, or
    one of the generated houses, built on demand)."""
    from cmn_taichi.scene.catalog import resolve_house
    from cmn_taichi.scene.houses import is_generated

    try:
        return resolve_house(mesh)  # a file, or a bundled house read from its file
    except CmnError:
        if Path(mesh).suffix or not is_generated(str(mesh)):
            raise
        return str(mesh)  # one of the generated houses, built on demand


def run_experiments(
    experiments: list[Experiment],
    executor: Executor = Executor(),
    progress: bool = True,
    arch: str = "cpu",
    export_episodes: Path | None = None,
    name: str = "evaluate",
) -> list[Results]:
    """Run several experiments' jobs in one pool (as ``reproduce`` runs the paper's tables),
    each folder held for the run's life; each one's results."""
    from cmn_taichi.runtime import init_taichi

    with contextlib.ExitStack() as held:
        for experiment in experiments:
            check_output_folder(experiment.out)
            held.enter_context(hold(experiment.out))  # a second run into it is refused
            experiment.prepare()
            for note in experiment.notes:
                print(note, file=sys.stderr)
        if any(e.jobs for e in experiments):
            init_taichi(arch)  # warns where it falls back to the CPU
        total = sum(e.total for e in experiments)
        done = sum(e.done for e in experiments)
        with Progress(total, done, name, progress) as bar:
            for e in experiments:
                if e.resumed:
                    bar.write(f"{e.out}: resuming, {e.done} of {e.total} episodes done")
            _execute(experiments, bar, executor, arch)
        results = [e.finish() for e in experiments]
        if export_episodes is not None:
            for e in experiments:
                e.export_episodes(export_episodes)
        return results


def _execute(experiments: list[Experiment], bar: Progress, executor: Executor, arch: str) -> None:
    """Run the jobs of all ``experiments``, and add each job's records to its experiment's
    folder as it finishes."""
    calls = [(e, job) for e in experiments for job in e.jobs]
    jobs = [(e.spec, house, mpp, METHODS[method], arch) for e, (house, mpp, method) in calls]
    token = _PROGRESS.set(bar)
    try:
        for index, job in executor.map(evaluation_job, jobs):
            _finished(calls[index][0], job, bar)
    finally:
        _PROGRESS.reset(token)


def _finished(experiment: Experiment, job: JobResult, bar: Progress) -> None:
    """A job's records into its folder, and onto the bar."""
    first = job.house not in experiment.frames
    experiment.add(job)
    spec = experiment.spec
    told = spec.meshes or spec.episodes_file is not None  # the user's own files
    if first and told and job.frame is not None:
        bar.write(f"{job.house}: {job.frame[1]}")
    kept = [r for r in job.records if "dropped" not in r]
    if len(kept) < len(job.records) and job.method == spec.methods[0]:
        dropped, planned = len(job.records) - len(kept), len(job.records)
        bar.write(f"{job.house} MPP {job.mpp}: {dropped} of {planned} episodes dropped")
    rate = sum(r["success"] for r in kept) / max(len(kept), 1)
    text = f"{spec.task} {job.house} MPP {job.mpp} {job.method}: SR {100 * rate:.0f}%"
    bar.finished(text, len(job.records))


def evaluation_job(
    spec: EvaluationSpec,
    house: House,
    mpp: float,
    method: MethodSpec,
    arch: str,
    threads: int | None,
) -> JobResult:
    """One method on one house's episodes at one MPP, all in lockstep in one vector env, in
    whatever process runs it (``threads``: the CPU threads it may use, None for all). The
    method comes whole, so that one registered in the process that made the job runs in any
    other."""
    from cmn_taichi.evaluation.recorders import BeliefRecorder, EndCounter, TrajectoryRecorder
    from cmn_taichi.evaluation.runs import build_run, episode_set
    from cmn_taichi.runtime import use_threads
    from cmn_taichi.scene.mesh import mesh_frame

    began = time.perf_counter()
    METHODS.setdefault(method.name, method)
    use_threads(arch, threads)
    world = cached_world(house.world)
    configs = spec.run
    common = {"task": spec.task, "method": method.name, "mpp": mpp_key(mpp), "house": world.name}
    progress = _PROGRESS.get()  # set where this process shows the progress bar
    records: list[dict] = []  # a dropped episode of the episodes file's, then every one run
    ids: list[str] = []
    if house.pointnav:
        from cmn_taichi.evaluation.runs import task_map
        from cmn_taichi.sim.pointnav import to_episodes

        converted = to_episodes(world, task_map(world, spec.task, mpp), house.pointnav, configs.env)
        ids = [item.episode_id for item in house.pointnav]
        indices = [i for i, e in enumerate(converted) if not isinstance(e, str)]
        episodes = [e for e in converted if not isinstance(e, str)]
        records = [
            {**common, "episode": i, "episode_id": ids[i], "dropped": why}
            for i, why in enumerate(converted)
            if isinstance(why, str)
        ]
    else:
        count = int(spec.episode_count or 0)
        drawn = None
        if progress is not None:
            drawn = functools.partial(progress.drawn, f"{world.name} MPP {mpp:g}", count)
        episodes = episode_set(world, spec.task, mpp, count, spec.seed, configs, drawn)
        indices = list(range(len(episodes)))
    figures: dict[str, bytes] = {}
    if episodes:
        run = build_run(
            world, spec.task, method.name, mpp, configs, episodes=episodes, seed=spec.seed,
            indices=indices, models=spec.models, batch=LOCKSTEP,
        )  # fmt: skip
        recorders = (TrajectoryRecorder(), BeliefRecorder()) if spec.figures else ()
        results = run.run([*recorders, EndCounter(progress.ended)] if progress else recorders)
        for i, result in zip(indices, results, strict=True):
            named = {"episode_id": ids[i]} if ids else {}
            record = _in_file_frame(world, result.to_dict())
            records.append({**common, "episode": i, **named, **record})
        if spec.figures:
            figures = _figures(run.env, method.name, mpp, results, *recorders)
    records.sort(key=lambda r: r["episode"])
    frame = mesh_frame(world.mesh) if world.mesh is not None else None
    seconds = time.perf_counter() - began
    return JobResult(world.name, mpp_key(mpp), method.name, records, figures, frame, seconds)


def _in_file_frame(world, record: dict) -> dict:
    """An episode record with its start and goal in the mesh file's frame."""
    x, y = world.to_file_frame(record["start"][0], record["start"][1])
    gx, gy = world.to_file_frame(*record["goal"])
    return {**record, "start": [x, y, record["start"][2]], "goal": [gx, gy]}


def _figures(env, method, mpp, results, trajectories, beliefs) -> dict[str, bytes]:
    """A picture of each episode (Fig. 5): file name, PNG bytes."""
    from cmn_taichi.evaluation.figures import episode_figure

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


@dataclass
class Results:
    """A run's results: the records, and SR / SPL per task, method and MPP, house-averaged as
    the paper reports them (V-B).

    Attributes:
        folder: the run folder.
        summary: results.json's content: ``results[task][method][mpp]`` = {sr, spl,
            spl_geodesic, episodes, houses}, the ``houses`` and the run's ``settings``.
        records: every episode's record.
        table: table.md's Markdown.
        spec: the spec it ran (None where read back from a folder).
    """

    folder: Path
    summary: dict
    records: list[dict]
    table: str
    spec: EvaluationSpec | None = None

    @property
    def results(self) -> dict:
        return self.summary["results"]

    def cell(self, method: str, mpp: float | str, task: str | None = None) -> dict:
        """{sr, spl, episodes, houses, ...} of one method at one MPP (Task HD: its "0.3").

        Raises:
            CmnError: the run has no such cell.
        """
        task = task or self.summary["settings"]["task"]
        key = mpp if isinstance(mpp, str) else mpp_key(mpp)
        try:
            return self.results[task][method][key]
        except KeyError:
            raise CmnError(f"the run has no {method} at MPP {key} in Task {task}") from None

    def per_house(self) -> dict:
        """``[house][method][mpp]`` = {sr, spl, episodes}: each house's own means."""
        groups: dict = {}
        for r in self.records:
            if "dropped" not in r:
                methods = groups.setdefault(r["house"], {}).setdefault(r["method"], {})
                methods.setdefault(r["mpp"], []).append(r)
        return {
            house: {
                method: {
                    mpp: {
                        "sr": sum(r["success"] for r in rs) / len(rs),
                        "spl": sum(r["spl"] for r in rs) / len(rs),
                        "episodes": len(rs),
                    }
                    for mpp, rs in by_mpp.items()
                }
                for method, by_mpp in methods.items()
            }
            for house, methods in groups.items()
        }

    def to_markdown(self) -> str:
        return self.table

    def to_json(self) -> dict:
        return self.summary


def load_results(folder: str | Path) -> Results:
    """The results of a finished run folder (``evaluate``'s, an :class:`Experiment`'s).

    Raises:
        CmnError: the folder holds no finished run.
    """
    folder = Path(folder)
    if not (folder / RESULTS).is_file():
        raise CmnError(f"{folder} holds no finished evaluation (no {RESULTS}); run it first")
    summary = read_json(folder / RESULTS, "results", {"results": dict, "settings": dict})
    houses = summary.get("houses", [])
    records = [r for r in read_records(folder) if r["house"] in houses]
    table = (folder / TABLE).read_text() if (folder / TABLE).is_file() else ""
    return Results(folder, summary, records, table)

"""Episodes watched one by one, as ``navigate`` runs them: drawn as an evaluation draws them (so
episode i is episode i of an :class:`~cmn_taichi.evaluation.experiment.Experiment` of the same
seed), run with every step recorded, and written as a JSON record, a trajectory figure and an
animation.

    navigation = Navigation(NavigationSpec(WorldSpec("test_01"), task="CG", episodes=2))
    navigation.prepare()
    runs = navigation.run()
    records = navigation.records(runs)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cmn_taichi.config import HD_MPP, IMAGE_TASKS, MAX_FIRST, CoarseMapConfig, RunConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import METHODS
from cmn_taichi.sim.world_spec import WorldSpec

DEFAULT_MPP = 0.3

if TYPE_CHECKING:
    from collections.abc import Callable

    from cmn_taichi.evaluation.recorders import Recorder, Step, StepRecorder
    from cmn_taichi.evaluation.runner import EpisodeResult
    from cmn_taichi.sim.episodes import Episode


@dataclass(frozen=True)
class NavigationSpec:
    """What ``navigate`` runs, checked at construction.

    Attributes:
        world: where the world comes from (its ``coarse_map_mpp`` is set from ``mpp``).
        task: CG, CI or HD; None: HD with a ``drawing``, CG for a metric map, else CI.
        method: one of :data:`~cmn_taichi.evaluation.methods.METHODS`.
        mpp: the coarse map's cell [m]; None: the user's coarse map's own, else DEFAULT_MPP
            (Task HD: its drawing's, HD_MPP on average).
        episodes: how many, run in lockstep; seed: theirs and the method's.
        first: the first one's index in the seed's set: episodes ``first`` ..
            ``first + episodes - 1`` of an evaluation of the same seed and settings.
        run: the method's and the robot's settings.
        model: the local-occupancy checkpoint, or a folder of them (None: the bundled one).
        start: (x [m], y [m], heading [deg]) in the file's frame; goal: (x, y) [m];
            goal_cell: (row, col) of the coarse map; None: drawn.
        drawing: Task HD: a photo or scan of the user's drawing of the house (its red mark the
            goal unless one is given), imported at ``drawing_cells`` on its long side, or the
            grid (.npy) that ``maps import`` wrote of it; None:
            the generated house's sketch, drawn in ``sketch_style``.
    """

    world: WorldSpec = WorldSpec()
    task: str | None = None
    method: str = "cmn"
    mpp: float | None = None
    episodes: int = 1
    first: int = 0
    seed: int = 0
    run: RunConfig = RunConfig()
    model: Path | None = None
    start: tuple[float, float, float] | None = None
    goal: tuple[float, float] | None = None
    goal_cell: tuple[int, int] | None = None
    drawing: Path | None = None
    drawing_cells: int | None = None
    sketch_style: str = "thin"

    def __post_init__(self) -> None:
        if self.task is None:
            task = "HD" if self.drawing else "CG" if self.world.metric_map is not None else "CI"
            object.__setattr__(self, "task", task)
        self.validate()

    def validate(self) -> None:
        """Every rule that ties the fields together, in ``navigate``'s words.

        Raises:
            CmnError: settings that contradict each other.
        """
        from cmn_taichi.evaluation.spec import check_methods

        task, world = self.task, self.world
        assert task is not None
        if not 0 <= self.first <= MAX_FIRST:
            raise CmnError(f"--episode must be 0 to {MAX_FIRST:,}, got {self.first}")
        if self.method not in METHODS:
            raise CmnError(f"unknown method {self.method!r}; choose from {', '.join(METHODS)}")
        if task in IMAGE_TASKS and world.metric_map is not None:
            raise CmnError(
                f"Task {task} renders panoramas: it needs a mesh, not a metric map (--task CG)"
            )
        sees = METHODS[self.method].sees_images
        if self.model is not None and (task not in IMAGE_TASKS or not sees):
            raise CmnError("--model serves Tasks CI and HD with a method that sees (rnd is blind)")
        if self.drawing is not None and task != "HD":
            raise CmnError("--hand-drawn hands the robot a drawing: that is Task HD")
        if self.drawing_cells is not None and self.drawing is None:
            raise CmnError("--cells sizes a --hand-drawn drawing; give the drawing too")
        if self.sketch_style != "thin" and (task != "HD" or self.drawing is not None):
            raise CmnError(
                "--sketch-style is how Task HD draws a generated house's map; give --task HD "
                "without --hand-drawn (your drawing is read whatever its style)"
            )
        if task == "HD":
            if world.coarse_map is not None or self.mpp is not None:
                raise CmnError("Task HD hands the robot a drawing; drop --coarse-map and --mpp")
            if world.coarse != CoarseMapConfig():
                raise CmnError("the coarse-map options do not apply to Task HD's drawings")
        if self.start is not None:
            from cmn_taichi.actions import heading_index

            heading_index(self.start[2], "--start")  # one of the four headings
        if self.goal is not None and self.goal_cell is not None:
            raise CmnError("give --goal or --goal-cell, not both")
        if world.map_origin is not None and world.coarse_map is None:
            raise CmnError("--map-origin places a --coarse-map; give the map too")
        check_methods(task, (self.method,), self.run)


@dataclass
class Navigation:
    """A :class:`NavigationSpec` run: :meth:`prepare` builds the world, its map and checks the
    model (the files are read there, before any episode); :meth:`run` runs the episodes."""

    spec: NavigationSpec
    world: Any = None
    mpp: float = DEFAULT_MPP
    coarse_map: Any = None
    warnings: list[str] = field(default_factory=list)  # what reading a drawing noticed
    marked_goal: tuple[int, int] | None = None  # the goal cell the drawing's red mark gives
    env: Any = None
    episodes: list = field(default_factory=list)
    task: str = field(init=False)  # the spec's, resolved

    def __post_init__(self) -> None:
        assert self.spec.task is not None  # NavigationSpec resolves it
        self.task = self.spec.task

    def prepare(self) -> None:
        """Build the world (handed its drawing in Task HD, or the user's coarse map), its
        coarse map, and check the model.

        Raises:
            CmnError: a file missing or unreadable, a model of another MPP.
        """
        from cmn_taichi.evaluation.runs import task_map

        spec = self.spec
        source = spec.world
        if source.coarse_map is not None:
            if source.coarse_map.is_dir() or not source.coarse_map.exists():
                raise CmnError(f"coarse map file not found: {source.coarse_map}")
            source = replace(source, coarse_map_mpp=spec.mpp)
        world = source.build()
        if spec.task == "HD":
            self.mpp = HD_MPP
            world = self._with_drawing(world)
        elif source.coarse_map is not None:
            (self.mpp,) = world.own_coarse_map_mpps
        elif spec.mpp is not None:
            self.mpp = spec.mpp
        self.world = world
        self.coarse_map = task_map(world, self.task, self.mpp)
        method = METHODS[spec.method]
        if spec.task in IMAGE_TASKS and method.sees_images:  # another MPP's is refused here
            from cmn_taichi.perception.checkpoint import find, load_checked

            model_mpp = method.model_mpp(self.mpp, spec.run)
            load_checked(find(model_mpp, spec.model), model_mpp)

    def _with_drawing(self, world):
        """``world`` handed the user's drawing, its red mark the goal unless one is given; or,
        without one, the generated house's drawing (drawn from the seed)."""
        from cmn_taichi.scene.houses import is_generated
        from cmn_taichi.sim.drawings import use_photo, use_sketch

        spec = self.spec
        if spec.drawing is None:
            named = spec.world.source
            if not is_generated(world.name) or named not in (None, world.name):
                raise CmnError(
                    "Task HD without --hand-drawn draws a generated house's map (train_00 .. "
                    f"test_08), not {named}; give your drawing with --hand-drawn"
                )
            return use_sketch(world, spec.seed, spec.sketch_style)
        marks, warnings = use_photo(world, spec.drawing, spec.drawing_cells)
        self.warnings = [f"{spec.drawing}: {w}" for w in warnings]
        if "goal" in marks and spec.goal is None and spec.goal_cell is None:
            row, col = (int(v) for v in marks["goal"])
            self.marked_goal = (row, col)
        return world

    def run(
        self, pictures: bool = True, watch: Callable[[StepRecorder], Recorder] | None = None
    ) -> list[NavigatedEpisode]:
        """Draw the episodes and run them (see :func:`navigate`); each as it ran.

        Raises:
            CmnError: a given start, goal or goal cell that no episode can hold.
        """
        from cmn_taichi.evaluation.runs import episode_set
        from cmn_taichi.sim.episodes import Pose

        spec, world = self.spec, self.world
        if world is None:
            self.prepare()
            world = self.world
        start = None
        if spec.start is not None:
            from cmn_taichi.actions import heading_index

            x, y, degrees = spec.start
            start_x, start_y = world.from_file_frame(x, y)
            start = Pose(start_x, start_y, heading_index(degrees, "--start"))
        goal = None
        goal_cell = spec.goal_cell or self.marked_goal
        if spec.goal is not None:
            goal = world.from_file_frame(*spec.goal)
        elif goal_cell is not None:
            goal = goal_in_cell(world, self.coarse_map, *goal_cell)
        count = spec.first + spec.episodes
        drawn = episode_set(
            world, self.task, self.mpp, count, spec.seed, spec.run, None, start, goal
        )
        self.episodes = drawn[spec.first :]
        self.env, runs = navigate(
            world,
            self.task,
            spec.method,
            self.mpp,
            spec.run,
            self.episodes,
            seed=spec.seed,
            indices=range(spec.first, spec.first + spec.episodes),
            models=spec.model,
            pictures=pictures,
            watch=watch,
        )
        return runs

    def records(self, runs: list[NavigatedEpisode]) -> list[dict]:
        """The JSON record of each episode (see :func:`episode_record`)."""
        from cmn_taichi.maps.coarse import NearestFreeCell

        spec = self.spec
        goals = np.array([e.goal for e in self.episodes])
        goal_cells = NearestFreeCell(self.coarse_map)(goals)
        return [
            episode_record(
                self.world,
                self.env,
                spec.first + i,
                run,
                task=self.task,
                method=spec.method,
                mpp=self.mpp,
                seed=spec.seed,
                goal_cell=goal_cells[i],
                hand_drawn=spec.drawing,
            )
            for i, run in enumerate(runs)
        ]

    def output_files(self, out: Path, pictures: bool, force: bool = False) -> list[dict[str, Path]]:
        """The files of each episode in ``out``: its ``record`` and, with ``pictures``, its
        ``figure``, ``gif`` and ``mp4``; checked before any work.

        Raises:
            CmnError: ``out`` not a folder we may write into, or one of the files already there
                (unless ``force``) or a folder.
        """
        from cmn_taichi.files import sweep_partials
        from cmn_taichi.folders import check_output_folder, refuse_run_folder

        check_output_folder(out)
        refuse_run_folder(out)
        files = []
        for i in range(self.spec.first, self.spec.first + self.spec.episodes):
            paths = {"record": out / f"episode_{i:03d}.json"}
            if pictures:
                paths["figure"] = out / f"trajectory_{i:03d}.png"
                paths["gif"] = out / f"animation_{i:03d}.gif"
                paths["mp4"] = out / f"animation_{i:03d}.mp4"
            files.append(paths)
        existing = [p for paths in files for p in paths.values() if p.exists()]
        if existing and not force:
            more = f" (and {len(existing) - 1} more)" if len(existing) > 1 else ""
            raise CmnError(
                f"{existing[0]} exists{more}; pass --force to replace it, or choose another --out"
            )
        folders = [p for p in existing if p.is_dir()]
        if folders:
            raise CmnError(f"{folders[0]} is a folder; choose another --out")
        sweep_partials(p for paths in files for p in paths.values())  # a killed run's
        return files

    def write(
        self, records: list[dict], runs: list[NavigatedEpisode], files: list[dict[str, Path]]
    ) -> list[Path]:
        """Write each episode's record and, where :meth:`output_files` named them, its figure
        and animation; the files written."""

        from cmn_taichi.files import dumps, write_atomically

        written: list[Path] = []
        for record, run, paths in zip(records, runs, files, strict=True):
            paths["record"].parent.mkdir(parents=True, exist_ok=True)
            write_atomically(paths["record"], dumps(record, indent=1) + "\n")
            written.append(paths["record"])
            if "figure" in paths:
                written += write_pictures(
                    self.world, self.env, record, run, paths, self.spec.run.agent.tree_depth
                )
        return written


def goal_in_cell(world, coarse_map, row: int, col: int) -> tuple[float, float]:
    """The world point of the goal given as the free cell (``row``, ``col``) of ``coarse_map``:
    the navigable point of that cell nearest its centre.

    Raises:
        CmnError: the cell is off the map, occupied, or holds no navigable floor.
    """
    spec = coarse_map.spec
    if not (0 <= row < spec.rows and 0 <= col < spec.cols):
        raise CmnError(
            f"--goal-cell ({row}, {col}) is off the map ({spec.rows} rows x {spec.cols} columns)"
        )
    if coarse_map.grid[row, col] != 0:
        raise CmnError(f"--goal-cell ({row}, {col}) is occupied on the map; choose a free cell")
    cells = world.navigable_cells
    x, y = world.space.spec.cell_to_world(cells[:, 0], cells[:, 1])
    rows, cols = spec.world_to_cell(x, y)
    inside = np.flatnonzero((rows == row) & (cols == col))
    if not inside.size:
        raise CmnError(
            f"--goal-cell ({row}, {col}) is free on the map, but no navigable floor of the house "
            "lies in it"
        )
    cx, cy = spec.cell_to_world(row, col)
    best = inside[np.argmin(np.hypot(x[inside] - cx, y[inside] - cy))]
    return float(x[best]), float(y[best])


@dataclass
class NavigatedEpisode:
    """One episode as it ran."""

    result: EpisodeResult
    steps: list[Step]
    trajectory: np.ndarray  # (T + 1, 3) x, y, heading
    panoramas: np.ndarray | None  # (T + 1, 4, h, w, 3) seen before each step and after the last


def navigate(
    world,
    task: str,
    method: str,
    mpp: float,
    configs: RunConfig,
    episodes: list[Episode],
    *,
    seed: int = 0,
    indices: range | None = None,
    models: Path | None = None,
    pictures: bool = True,
    watch: Callable[[StepRecorder], Recorder] | None = None,
) -> tuple[object, list[NavigatedEpisode]]:
    """Run ``episodes`` in lockstep with every step recorded (its belief and arrays too where
    ``pictures``, and the panoramas where the world has a mesh to render); ``watch`` makes a
    recorder told of each step after the step recorder that it is handed (a progress display
    that reads the last step); ``indices``: each episode's index in its set, which keys its
    stream of the method's draws (default 0, 1, ...). The env they ran in, and each episode as
    it ran."""
    from cmn_taichi.evaluation.recorders import FrameRecorder, StepRecorder, TrajectoryRecorder
    from cmn_taichi.evaluation.runs import build_run

    with_panoramas = pictures and world.mesh is not None
    run = build_run(
        world,
        task,
        method,
        mpp,
        configs,
        episodes=episodes,
        seed=seed,
        indices=indices,
        models=models,
        panoramas=with_panoramas,
    )
    steps = StepRecorder(arrays=pictures)
    trajectories = TrajectoryRecorder()
    recorders: list[Recorder] = [steps, trajectories]
    if watch is not None:
        recorders.append(watch(steps))
    frames = None
    if with_panoramas:
        frames = FrameRecorder(("panorama",))
        recorders.append(frames)
    results = run.run(recorders)
    panoramas = [f["panorama"] for f in frames.frames] if frames else [None] * len(episodes)
    runs = zip(results, steps.steps, trajectories.trajectories, panoramas, strict=True)
    return run.env, [NavigatedEpisode(*run) for run in runs]


def episode_record(
    world,
    env,
    index: int,
    run: NavigatedEpisode,
    *,
    task: str,
    method: str,
    mpp: float,
    seed: int,
    goal_cell,
    hand_drawn: Path | None = None,
) -> dict:
    """The JSON record of one episode, poses [x, y, heading in degrees] in the file's frame, as
    ``navigate --start`` takes them; ``goal_cell`` is on the coarse map given, estimates are
    cells of the map the method was handed (``estimate_grid``: for RMN, the rescaled map)."""

    def in_file(pose) -> list:
        x, y = world.to_file_frame(float(pose[0]), float(pose[1]))
        return [x, y, 90 * int(pose[2])]

    result = run.result
    episode = result.episode
    return {
        "house": world.name,
        "task": task,
        "method": method,
        "mpp": mpp,
        "hand_drawn": None if hand_drawn is None else str(hand_drawn),
        "seed": seed,
        "episode": index,
        "start": in_file((episode.start.x, episode.start.y, episode.start.heading)),
        "goal": list(world.to_file_frame(*episode.goal)),
        "goal_cell": [int(v) for v in goal_cell],
        "success": result.success,
        "steps": result.steps,
        "path_length": result.path_length,
        "shortest_path_length": episode.shortest_path_length,
        "geodesic_distance": episode.geodesic_distance,
        "spl": result.spl,
        "final_distance": result.final_distance,
        "final_pose": in_file(run.trajectory[-1]),
        "estimate_grid": env.coarse_map.spec.to_dict(),
        "trajectory": [{**s.to_dict(), "pose": in_file(s.pose)} for s in run.steps],
    }


def outcome(record: dict) -> str:
    """One line of how an episode ended."""
    head = f"episode {record['episode']}: "
    if record["success"]:
        return head + (
            f"success in {record['steps']} steps, path {record['path_length']:.2f} m "
            f"(shortest {record['shortest_path_length']:.2f} m), SPL {record['spl']:.2f}"
        )
    return head + (
        f"failure after {record['steps']} steps, {record['final_distance']:.2f} m from the goal"
    )


def write_pictures(
    world, env, record: dict, run: NavigatedEpisode, paths: dict, tree_depth: int
) -> list[Path]:
    """The trajectory figure (``paths["figure"]``) and the animation (``paths["gif"]``,
    ``paths["mp4"]`` where OpenCV can encode it) of one episode; the files written."""
    from cmn_taichi.evaluation.animation import episode_frames, write_animation
    from cmn_taichi.evaluation.figures import episode_figure

    steps = run.steps
    belief_spec = env.coarse_map.spec if steps and steps[0].belief is not None else None
    estimates = None
    if belief_spec is not None:
        estimates = np.array([s.estimate for s in steps], dtype=np.int64).reshape(-1, 2)
    given = "hand-drawn map" if record["task"] == "HD" else f"MPP {record['mpp']:g}"
    title = f"{record['method'].upper()} on {world.name}, Task {record['task']}, {given}"
    title += f", episode {record['episode']}"
    final_belief = steps[-1].belief if steps else None
    episode_figure(
        run.result,
        run.trajectory,
        world.metric,
        env.coarse_map,
        final_belief,
        belief_spec,
        title,
        paths["figure"],
        estimates,
    )
    frames = episode_frames(
        steps,
        run.trajectory[-1],
        run.result.episode.goal,
        env.coarse_map,
        belief_spec,
        run.panoramas,
        tree_depth,
        title,
        outcome(record).split(": ", 1)[1].replace(", ", "\n"),
    )
    return [paths["figure"], *write_animation(frames, paths["gif"], paths["mp4"])]

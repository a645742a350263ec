"""What an evaluation is, in one frozen object: :class:`EvaluationSpec`. The command line parses
its options into one; a notebook, a script or a cluster job builds one directly. Its
:meth:`~EvaluationSpec.validate` holds every rule that ties its fields together, so that Python
refuses what the command line refuses, with the same one-line messages; its
:meth:`~EvaluationSpec.settings` are what a run folder's ``run.json`` records of it, and
:func:`input_digests` the hashes of what it reads."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from cmn_taichi.config import (
    DEFAULT_MPPS,
    HD_MPP,
    IMAGE_TASKS,
    SKETCH_STYLES,
    TASKS,
    AgentConfig,
    BumpConfig,
    CoarseMapConfig,
    EnvConfig,
    EvaluationConfig,
    MCSEConfig,
    NavigableConfig,
    RobotConfig,
    RunConfig,
)
from cmn_taichi.errors import CmnError
from cmn_taichi.evaluation.methods import METHODS
from cmn_taichi.evaluation.report import mpp_key
from cmn_taichi.files import spec_fields
from cmn_taichi.sim.world_spec import WorldSpec

VARIANT_FIELDS = (
    "crop_at",
    "cell_offset",
    "path_connectivity",
    "lagged_update",
    "transition_p",
    "actuation_noise",
    "actuation_noise_scale",
    "compass",
    "heading",
    "horizon_scale",
    "geodesic_range",
)
"""Options that vary the method, the robot or the episodes (the authors' code's choices, eq. 1's
p, a real robot's terms, a scaled horizon, a band of trip lengths), kept in run.json where a run
takes them (and out of the code's digest, whose defaults they do not change)."""
SPLITS = ("train", "val", "test", "all", "office_train", "office_test")


@dataclass(frozen=True)
class EvaluationSpec:
    """One evaluation: its task, methods, MPPs, houses, episodes, seed and every parameter.

    Attributes:
        task: CG, CI or HD (paper Table I).
        methods: names from :data:`~cmn_taichi.evaluation.methods.METHODS`.
        mpps: coarse-map MPPs [m]; None: the paper's 0.3, 0.4, 0.5 (Task HD: its drawings,
            imported at cells of :data:`~cmn_taichi.config.HD_MPP` on average).
        split: the generated houses run where no ``meshes`` or ``metric_maps`` are given.
        houses: only the split's first N houses; None: all.
        meshes: mesh files, or house names (any of the 45), instead of a split.
        metric_maps: metric map files instead (2-D worlds, Task CG).
        episodes: per house and MPP; None: 50, or with an episodes file all of each scene's.
        episodes_file: habitat-lab PointNav episodes (.json.gz) to run instead of drawing them.
        scenes_dir: where the episodes file's scenes lie; None: the file's folder.
        seed: of the episodes and of every method's draws.
        run: the episode rules and the navigators' parameters.
        models: Tasks CI / HD: a folder of local-occupancy checkpoints; None: the bundled.
        figures: a PNG per episode (Fig. 5).
        up, units, floor_height, navmesh, find_navmesh, coarse, inflate: how every mesh or
            metric map of the run is read (see :class:`~cmn_taichi.sim.world_spec.WorldSpec`).
        coarse_map, map_origin: the user's own coarse map of the run's one house, and where it
            lies.
        sketch_style: Task HD: how the generated houses' drawings are drawn.
        deskew: the metric maps are turned so that their walls run along the axes.
    """

    task: str = "CG"
    methods: tuple[str, ...] = ("cmn", "rmn", "rnd")
    mpps: tuple[float, ...] | None = None
    split: str = "test"
    houses: int | None = None
    meshes: tuple[Path | str, ...] = ()
    metric_maps: tuple[Path, ...] = ()
    episodes: int | None = None
    episodes_file: Path | None = None
    scenes_dir: Path | None = None
    seed: int = EvaluationConfig.seed
    run: RunConfig = RunConfig()
    models: Path | None = None
    figures: bool = False
    up: str = "auto"
    units: str = "m"
    floor_height: float | None = None
    navmesh: Path | None = None
    find_navmesh: bool = True
    coarse: CoarseMapConfig = CoarseMapConfig()
    inflate: float = RobotConfig.radius
    coarse_map: Path | None = None
    map_origin: tuple[float, float] | None = None
    sketch_style: str = SKETCH_STYLES[0]
    deskew: bool = False

    def __post_init__(self) -> None:
        self.validate()

    @property
    def mpp_values(self) -> tuple[float, ...]:
        """The MPPs the run goes through."""
        return (HD_MPP,) if self.task == "HD" else (self.mpps or DEFAULT_MPPS)

    @property
    def episode_count(self) -> int | None:
        """Episodes per house and MPP drawn (None: an episodes file's all)."""
        if self.episodes is None and self.episodes_file is None:
            return EvaluationConfig.episodes
        return self.episodes

    def validate(self) -> None:
        """Every rule that ties the fields together.

        Raises:
            CmnError: one line saying what to change.
        """
        if self.task not in TASKS:
            raise CmnError(f"unknown task {self.task!r}; choose from {', '.join(TASKS)}")
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown or not self.methods:
            what = ", ".join(unknown) or "none given"
            raise CmnError(f"unknown method {what}; choose from {', '.join(METHODS)}")
        if len(set(self.methods)) != len(self.methods):
            raise CmnError(f"a method is named twice in {', '.join(self.methods)}")
        if self.split not in SPLITS:
            raise CmnError(f"unknown split {self.split!r}; choose one of {', '.join(SPLITS)}")
        if self.task == "HD" and self.mpps is not None:
            raise CmnError(
                f"Task HD imports each drawing at cells of {HD_MPP:g} m on average; drop --mpp"
            )
        keys = [mpp_key(m) for m in self.mpp_values]
        if not all(m > 0 for m in self.mpp_values):
            raise CmnError(f"meters per cell must be positive, got {self.mpp_values}")
        if len(set(keys)) != len(keys):
            twice = next(k for k in keys if keys.count(k) > 1)
            raise CmnError(f"two MPPs are both {twice} as results name them; give each once")
        if self.deskew and not self.metric_maps:
            raise CmnError("--deskew turns a metric map; give it with --metric-map")
        if self.meshes and self.metric_maps:
            raise CmnError("give houses or --metric-map, not both")
        if self.episodes_file is not None:
            if self.meshes or self.metric_maps or self.houses is not None or self.task == "HD":
                raise CmnError(
                    "--episodes-file names its own scenes; drop HOUSE, --metric-map, --houses "
                    "(and Task HD, whose drawings are of the generated houses)"
                )
            if self.coarse_map is not None:
                raise CmnError("--coarse-map needs one HOUSE; give the episodes' scenes no map")
            if self.run.env.geodesic_range is not None:
                raise CmnError(
                    "--geodesic-range draws episodes of a band; --episodes-file gives its own"
                )
        elif self.scenes_dir is not None:
            raise CmnError("--scenes-dir is where --episodes-file's scenes lie; give the file")
        if self.navmesh is not None and len(self.meshes) != 1:
            raise CmnError(
                "--navmesh is one mesh's; give exactly one HOUSE (a navmesh beside each mesh, "
                "NAME.navmesh by NAME.glb, is taken without it)"
            )
        own = len(self.meshes) + len(self.metric_maps)
        if own and self.houses is not None:
            raise CmnError("--houses counts the split's houses; drop it with HOUSE or --metric-map")
        if self.coarse_map is not None and (own != 1 or len(self.mpp_values) != 1):
            raise CmnError(
                "--coarse-map needs exactly one HOUSE or --metric-map and one --mpp (the map's own)"
            )
        if self.map_origin is not None and self.coarse_map is None:
            raise CmnError("--map-origin places a --coarse-map; give the map too")
        if self.task == "HD":
            if self.metric_maps or self.coarse_map is not None:
                raise CmnError("Task HD draws the generated houses' maps; give no map of your own")
            if self.coarse.method != "point" or self.coarse.anchor is not None:
                raise CmnError("the coarse-map options do not apply to Task HD's drawings")
        elif self.sketch_style != SKETCH_STYLES[0]:
            raise CmnError("--sketch-style is how Task HD's drawings are drawn; give --task HD")
        if self.sketch_style not in SKETCH_STYLES:
            styles = ", ".join(SKETCH_STYLES)
            raise CmnError(f"unknown sketch style {self.sketch_style!r}; choose from {styles}")
        if self.task in IMAGE_TASKS and self.metric_maps:
            raise CmnError(f"Task {self.task} renders panoramas: it needs a mesh, not a metric map")
        if self.task not in IMAGE_TASKS and self.models is not None:
            raise CmnError(f"--model serves the image tasks ({', '.join(IMAGE_TASKS)})")
        check_methods(self.task, self.methods, self.run)

    def world(self, source: str | Path | None = None, metric_map: Path | None = None) -> WorldSpec:
        """The world of one house the run names (a mesh file or house name, or a metric map),
        read as the run reads each of them."""
        if self.task == "HD":
            return WorldSpec(source, sketch=(self.seed, self.sketch_style))
        return WorldSpec(
            source,
            metric_map,
            up=self.up,
            units=self.units,
            navigable=NavigableConfig(floor_height=self.floor_height),
            coarse=self.coarse,
            navmesh=self.navmesh,
            find_navmesh=self.find_navmesh,
            inflate=self.inflate,
            coarse_map=self.coarse_map,
            coarse_map_mpp=self.mpp_values[0] if self.coarse_map is not None else None,
            map_origin=self.map_origin,
            deskew=self.deskew and metric_map is not None,
        )

    def split_world(self, name: str) -> WorldSpec:
        """The world of one house of the split (a generated or bundled house, as it is)."""
        if self.task == "HD":
            return WorldSpec(name, sketch=(self.seed, self.sketch_style))
        return WorldSpec(name, coarse=self.coarse)

    def settings(self) -> dict:
        """What the run is, as run.json records it: a folder holding a run of other settings is
        not resumed. Options a run made before them did not have are kept only where given,
        so that such a run resumes as it was."""
        coarse, env, agent = self.coarse, self.run.env, self.run.agent
        settings: dict[str, Any] = {
            "task": self.task,
            "episodes": self.episode_count,
            "seed": self.seed,
            "tree_depth": agent.tree_depth,
            "likelihood": agent.likelihood,
            "sliding": env.sliding,
            "spl_reference": env.spl_reference,
            "coarse_map_config": {
                "method": coarse.method,
                "threshold": coarse.occupancy_threshold if coarse.method == "area" else None,
                "anchor": list(coarse.anchor) if coarse.anchor else None,
            },
            "coarse_map": str(self.coarse_map) if self.coarse_map else None,
            "map_origin": list(self.map_origin) if self.map_origin else None,
            "up": self.up,
            "units": self.units,
            "metric_maps": [str(p) for p in self.metric_maps],
            "inflate": self.inflate if self.metric_maps else None,
            # records before 0.2 gave the start heading as an index 0-3: such a folder is a run
            # of other settings, so that one folder never holds both
            "record_headings": "degrees",
        }
        optional = {
            "episodes_file": self.episodes_file,
            "floor_height": self.floor_height,
            "navmesh": self.navmesh,
            "no_navmesh": None if self.find_navmesh else True,
            "sketch_style": None if self.sketch_style == SKETCH_STYLES[0] else self.sketch_style,
            "deskew": self.deskew or None,
            "max_steps": None if env.horizon == EnvConfig.horizon else env.horizon,
            **{
                name: getattr(config, name)
                for config, defaults in ((env, EnvConfig()), (agent, AgentConfig()))
                for name in VARIANT_FIELDS
                if hasattr(config, name) and getattr(config, name) != getattr(defaults, name)
            },
        }
        settings.update(
            {k: str(v) if isinstance(v, Path) else v for k, v in optional.items() if v is not None}
        )
        return settings

    def to_json(self) -> dict:
        """The spec as JSON (paths as strings, tuples as lists); :meth:`from_json` reads it."""
        configs = (RunConfig, CoarseMapConfig)
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = dataclasses.asdict(value) if isinstance(value, configs) else value
        return json.loads(json.dumps(out, default=str))

    @classmethod
    def from_json(cls, data: dict) -> EvaluationSpec:
        """The spec that :meth:`to_json` wrote, validated.

        Raises:
            CmnError: an unknown field, or a value of the wrong kind.
        """
        values = spec_fields(data, cls, "evaluation spec")
        try:
            if "run" in values:
                run = values["run"]
                values["run"] = RunConfig(
                    env=EnvConfig(**run.get("env", {})),
                    agent=AgentConfig(**run.get("agent", {})),
                    mcse=_mcse(run.get("mcse", {})),
                    bump=BumpConfig(
                        free_ahead=tuple(
                            tuple(p)
                            for p in run.get("bump", {}).get("free_ahead", BumpConfig.free_ahead)
                        )
                    ),
                )
            if "coarse" in values:
                coarse = dict(values["coarse"])
                if coarse.get("anchor") is not None:
                    coarse["anchor"] = tuple(coarse["anchor"])
                values["coarse"] = CoarseMapConfig(**coarse)
            for name in ("methods", "meshes"):
                if name in values:
                    values[name] = tuple(values[name])
            if "metric_maps" in values:
                values["metric_maps"] = tuple(Path(p) for p in values["metric_maps"])
            if values.get("mpps") is not None:
                values["mpps"] = tuple(float(m) for m in values["mpps"])
            if values.get("map_origin") is not None:
                values["map_origin"] = tuple(values["map_origin"])
            for name in ("episodes_file", "scenes_dir", "models", "navmesh", "coarse_map"):
                if values.get(name) is not None:
                    values[name] = Path(values[name])
        except (TypeError, AttributeError, ValueError) as exc:
            raise CmnError(f"not an evaluation spec: {exc}") from None
        return cls(**values)


def check_methods(task: str, methods: tuple[str, ...], run: RunConfig) -> None:
    """The rules that tie methods to the task and the run's parameters, for ``evaluate`` and
    ``navigate`` alike.

    Raises:
        CmnError: a method without a form for the task or the robot, or a parameter that
            does not apply.
    """
    for name in methods:
        if task not in METHODS[name].tasks:
            raise CmnError(
                f"{name} has no Task {task} form (it runs Task "
                f"{', '.join(METHODS[name].tasks)}); drop it"
            )
    if task in IMAGE_TASKS and run.agent.likelihood != AgentConfig.likelihood:
        raise CmnError(
            "--likelihood scores grid observations; a prediction is scored by the authors' "
            "rounded eq. 2 in Task CI"
        )
    for name in methods:
        METHODS[name].check_heading(run)
    if run.agent.lagged_update and "mcse" in methods:
        raise CmnError("the lagged update is the authors' CMN code's; drop it or MCSE")


def _mcse(values: dict) -> MCSEConfig:
    values = dict(values)
    if "scale_range" in values:
        values["scale_range"] = tuple(values["scale_range"])
    return MCSEConfig(**values)


def input_digests(spec: EvaluationSpec, worlds: list[WorldSpec]) -> dict:
    """What the run's results depend on besides its settings: a content hash of every input
    file (mesh, metric map, coarse map, with the files they name), the generator version and
    seed of each generated house, the models' hashes, and the code's version and defaults."""
    from cmn_taichi import __version__, config
    from cmn_taichi.evaluation.methods import METHODS_VERSION
    from cmn_taichi.evaluation.seeds import STREAMS_VERSION
    from cmn_taichi.scene.catalog import resolve_house
    from cmn_taichi.scene.houses import GENERATOR_VERSION, generator_version, house_seed

    def digest(*paths: Path) -> str:
        h = hashlib.sha256()
        for path in paths:
            if path.is_file():
                h.update(path.read_bytes())
        return h.hexdigest()

    inputs: dict = {}
    for world in worlds:
        if world.path is not None and world.sketch is None:
            inputs[world.name] = digest(world.path, *_companions(world.path))
    if spec.navmesh is not None:
        inputs["navmesh"] = digest(spec.navmesh)
    if spec.episodes_file is not None:
        inputs["episodes_file"] = digest(spec.episodes_file)
    for world in worlds:
        if world.name in inputs:
            continue
        try:
            inputs[world.name] = digest(resolve_house(world.name))  # a bundled house
        except CmnError:
            version, seed = generator_version(world.name), house_seed(world.name)
            inputs[world.name] = f"generated v{version} seed {seed}"
    if spec.coarse_map is not None:
        inputs["coarse_map"] = digest(spec.coarse_map, *_companions(spec.coarse_map))
    models = model_paths(spec)
    for mpp, path in models.items():
        inputs[f"model_{mpp:g}"] = digest(path)
    if models:  # its runtime rounds otherwise, which may tip a rounded prediction
        from cmn_taichi.perception.inference import runtime_version

        inputs["predictor"] = runtime_version()
    defaults = [
        {k: v for k, v in dataclasses.asdict(cls()).items() if k not in VARIANT_FIELDS}
        for cls in (
            config.RobotConfig,
            config.NavigableConfig,
            config.EnvConfig,
            config.AgentConfig,
            config.PanoramaCamera,
        )
    ]
    if spec.task == "HD":  # how its drawings are made and read
        from cmn_taichi.maps.hand_drawn import IMPORTER_VERSION
        from cmn_taichi.maps.sketch_styles import named_style

        defaults.append(dataclasses.asdict(named_style(spec.sketch_style)))
        defaults.append({"importer": IMPORTER_VERSION})
    code = json.dumps(
        [__version__, GENERATOR_VERSION, STREAMS_VERSION, METHODS_VERSION, defaults],
        sort_keys=True,
        default=str,
    )
    inputs["code"] = hashlib.sha256(code.encode()).hexdigest()
    return inputs


def model_paths(spec: EvaluationSpec) -> dict[float, Path]:
    """The local-occupancy checkpoint each MPP of an image task needs, by MPP: each coarse
    map's, and for rmn-step-model the forward step's (its map's cells), checked to exist and to
    be of that MPP."""
    if spec.task not in IMAGE_TASKS:
        return {}  # (before torch is loaded: a Task CG run never needs it)
    from cmn_taichi.perception.checkpoint import find, load_checked

    seeing = [METHODS[m] for m in spec.methods if METHODS[m].sees_images]
    mpps = [method.model_mpp(mpp, spec.run) for method in seeing for mpp in spec.mpp_values]
    paths = {mpp: find(mpp, spec.models) for mpp in dict.fromkeys(mpps)}
    for mpp, path in paths.items():
        load_checked(path, mpp)  # a checkpoint for another MPP is refused before any work
    return paths


def _companions(path: Path) -> list[Path]:
    """The files a map or mesh file brings along: a map's .json sidecar, a ROS map's image, a
    mesh's navmesh beside it."""
    from cmn_taichi.maps.io import map_sidecar

    if path.suffix.lower() == ".yaml":
        try:
            import yaml

            image = yaml.safe_load(path.read_text()).get("image")
            return [path.parent / str(image)] if image else []
        except Exception:  # the map loader reports a bad yaml in its own words
            return []
    return [map_sidecar(path), path.with_suffix(".navmesh")]

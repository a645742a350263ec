"""Where a world comes from, in one description: :class:`WorldSpec`, whose :meth:`~WorldSpec.
build` every command, the experiment engine and a user's script call to make a world.

A world is a house by name (bundled, or one of the 45 generated ones, built on demand), a mesh
file with its up axis, units, navmesh and floor, a navmesh alone, or a metric map (a robot's
SLAM map); it may be handed the user's own coarse map, or in Task HD its hand-drawn map."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cmn_taichi.config import CoarseMapConfig, NavigableConfig, RobotConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.sim.world import World


@dataclass(frozen=True)
class WorldSpec:
    """One world's source and how it is read.

    Attributes:
        source: a house name (``test_00``, any of the generated ``train_00`` .. ``test_08``),
            a mesh file (.glb/.gltf/.obj/.ply) or a Habitat .navmesh alone; None: the default
            bundled house. Ignored where ``metric_map`` is given.
        metric_map: a metric map (a ROS map_server .yaml, or a .npy/.png with its .json
            sidecar) for a 2-D world without a mesh.
        up: the mesh file's up axis (auto, x, y or z).
        units: the mesh file's length unit (m, cm or mm).
        navigable: how navigable space is cut out of the mesh (its cell size and floor).
        coarse: how the coarse maps are made.
        navmesh: a Habitat .navmesh of the mesh, whose navigable space the world then takes.
        find_navmesh: take NAME.navmesh beside NAME.glb where there is one.
        inflate: metric maps: their obstacles grown by this [m].
        metric_cell_size: a .npy/.png metric map without a sidecar: its cell size [m].
        metric_origin: such a map's top-left corner (x, y) [m]; None: its sidecar's, else 0, 0.
        coarse_map: the user's own coarse map (.npy/.png/ROS .yaml), handed to the robot.
        coarse_map_mpp: its cell size [m]; None: as its sidecar or yaml says.
        map_origin: world (x, y) [m] of its top-left corner, in the file's frame; None: as its
            sidecar says, else the north-west corner of the navigable bounds.
        sketch: Task HD: (seed, style) of the generated house's hand-drawn map, handed over.
        deskew: a metric map is turned so that its walls run along the axes
            (:func:`cmn_taichi.maps.deskew.deskew`); poses stay in the map's frame.
    """

    source: str | Path | None = None
    metric_map: Path | None = None
    up: str = "auto"
    units: str = "m"
    navigable: NavigableConfig = NavigableConfig()
    coarse: CoarseMapConfig = CoarseMapConfig()
    navmesh: Path | None = None
    find_navmesh: bool = True
    inflate: float = RobotConfig.radius
    metric_cell_size: float | None = None
    metric_origin: tuple[float, float] | None = None
    coarse_map: Path | None = None
    coarse_map_mpp: float | None = None
    map_origin: tuple[float, float] | None = None
    sketch: tuple[int, str] | None = None
    deskew: bool = False

    def __post_init__(self) -> None:
        if self.deskew and self.metric_map is None:
            raise CmnError("--deskew turns a metric map; give it with --metric-map")

    @property
    def name(self) -> str:
        """The world's name, as records and tables write it: a file's stem, or the house's."""
        if self.metric_map is not None:
            return Path(self.metric_map).stem
        if self.source is None:
            from cmn_taichi.scene.catalog import DEFAULT_HOUSE

            return DEFAULT_HOUSE
        return Path(self.source).stem

    @property
    def path(self) -> Path | None:
        """The user's file it is read from (mesh, navmesh or metric map); None for a house by
        name."""
        if self.metric_map is not None:
            return Path(self.metric_map)
        if self.source is not None and Path(self.source).suffix:
            return Path(self.source)
        return None

    def build(self) -> World:
        """The world, read and checked.

        Raises:
            CmnError: a file is missing or cannot be read, a house name is unknown, or a map
                does not fit the house.
        """
        from cmn_taichi.sim.world import load_world

        if self.sketch is not None:  # drawings are made from the generated houses' layouts
            from cmn_taichi.sim.drawings import use_sketch

            return use_sketch(load_world(str(self.source)), *self.sketch)
        if self.metric_map is not None:
            from cmn_taichi.maps.io import load_map

            ros = Path(self.metric_map).suffix.lower() == ".yaml"
            if ros and self.metric_origin is not None:
                raise CmnError(
                    "a ROS map says where it lies; --map-origin is for .npy and .png maps"
                )
            metric = load_map(
                self.metric_map,
                meters_per_cell=None if ros else self.metric_cell_size,
                origin=self.metric_origin,
            )
            if self.deskew:
                from cmn_taichi.maps.deskew import deskew

                metric = deskew(metric)
            world = World.from_metric_map(self.name, metric, self.inflate, self.coarse)
        else:
            world = load_world(
                self.source,
                self.up,
                self.units,
                navigable_config=self.navigable,
                coarse_config=self.coarse,
                navmesh=self.navmesh,
                find_navmesh=self.find_navmesh,
            )
        if self.coarse_map is not None:
            use_own_coarse_map(world, self.coarse_map, self.coarse_map_mpp, self.map_origin)
        return world

    def key(self) -> tuple:
        """What its world depends on, for caches: the spec and the stamps (path, size, time)
        of every file it reads, so that an edited file makes another key."""
        beside = None if self.path is None else self.path.with_suffix(".navmesh")
        files = (self.path, self.coarse_map, self.navmesh, beside)
        return (self, *(_stamp(f) for f in files))


def _stamp(path: Path | None) -> tuple | None:
    if path is None or not Path(path).is_file():
        return None
    stat = Path(path).stat()
    return (str(Path(path).resolve()), stat.st_size, stat.st_mtime_ns)


_last: tuple[tuple, World] | None = None  # cached_world's, per process


def cached_world(spec: WorldSpec) -> World:
    """``spec.build()``, kept for this process's next call with the same key (a run's jobs on
    one house share its world); the world kept before goes before the next is built."""
    global _last
    key = spec.key()
    if _last is not None and _last[0] == key:
        return _last[1]
    _last = None
    world = spec.build()
    _last = (key, world)
    return world


def use_own_coarse_map(world: World, path: Path, mpp: float | None, origin=None):
    """Hand ``world``'s robot the user's coarse map ``path`` (.npy / .png / ROS .yaml) of ``mpp``
    m cells (None: as its sidecar or yaml says) and return it. It lies at ``origin`` (its
    top-left corner, in the file's frame) if given, else where its sidecar or yaml says, else at
    the north-west corner of the house's navigable bounds."""
    from cmn_taichi.maps.io import load_map, map_sidecar

    path = Path(path)
    placed = path.suffix.lower() == ".yaml" or map_sidecar(path).is_file()
    if origin is None and not placed:
        x_min, _, _, y_max = world.space.navigable_bounds()
        origin = world.to_file_frame(x_min, y_max)
    coarse_map = load_map(path, meters_per_cell=mpp, origin=origin)
    if not _same_turn(world.turn, coarse_map.turn):  # a map on other axes than the robot's
        raise CmnError(
            f"coarse map {path} is {_turned(coarse_map.turn)} and the world "
            f"{_turned(world.turn)}: make both with maps --metric (--deskew for both, or "
            "neither)"
        )
    world.use_coarse_map(coarse_map.spec.cell_size, coarse_map)
    return coarse_map


def _turned(turn) -> str:
    return "not turned" if turn is None else f"turned by {turn.angle_deg:+.2f} degrees"


def _same_turn(a, b) -> bool:
    """Two maps' turns (or None) that put them on the same axes, up to rounding [deg, m]."""
    if a is None or b is None:
        return a is b
    shift = max(abs(a.shift[0] - b.shift[0]), abs(a.shift[1] - b.shift[1]))
    return abs(a.angle_deg - b.angle_deg) < 1e-6 and shift < 1e-6

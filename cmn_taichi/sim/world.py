"""One house ready for episodes: its mesh, navigable space, geodesic distance, metric and coarse
maps, and a panorama renderer, each computed when first needed and then kept.

:func:`load_world` reads a mesh world: a bundled house, one of the fixed set of generated
houses (built in memory from its seed) or a user's own mesh or navmesh;
:meth:`World.from_metric_map` makes a 2-D world of a metric map. Commands and experiments build
worlds through :class:`~cmn_taichi.sim.world_spec.WorldSpec`, which calls one or the other.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cmn_taichi.config import CoarseMapConfig, NavigableConfig, PanoramaCamera
from cmn_taichi.errors import CmnError
from cmn_taichi.maps.coarse import OccupancyMap, coarse_grid_map, sample_grid_spec
from cmn_taichi.scene.geodesic import GeodesicDistance
from cmn_taichi.scene.mesh import TriangleMesh
from cmn_taichi.scene.navigable import (
    NavigableSpace,
    compute_navigable_space,
    floor_height_of,
    navigable_space_of_map,
)
from cmn_taichi.scene.navmesh import NavmeshFloor

if TYPE_CHECKING:
    from cmn_taichi.maps.deskew import FrameTurn


@dataclass(eq=False)
class World:
    """A house and everything derived from it.

    Attributes:
        name: the house's name (a generated house's, or the mesh file's stem).
        mesh: the z-up triangle mesh; None for a world made from a navigable grid alone
            (:meth:`from_navigable_space`), which has no renderer.
        navigable_config: how navigable space is cut out of the mesh.
        coarse_config: how coarse maps are made from the metric map.
        navmesh_floor: the floor of a Habitat navmesh the house comes with, or None. With one,
            navigable space is the navmesh's, and point-sampled coarse maps are its
            ``get_topdown_view`` (see :mod:`cmn_taichi.scene.navmesh`).
        navmesh_note: where the navmesh came from and which floor was taken, for the user.

    A world may also hold a hand-drawn map of the house (:meth:`use_drawing`, Task HD), kept
    apart from its coarse maps.
    """

    name: str
    mesh: TriangleMesh | None
    navigable_config: NavigableConfig = NavigableConfig()
    coarse_config: CoarseMapConfig = CoarseMapConfig()
    navmesh_floor: NavmeshFloor | None = None
    navmesh_note: str = ""
    turn: FrameTurn | None = None  # from this world's frame to its file's (a turned map's)
    _coarse_maps: dict[float, OccupancyMap] = field(default_factory=dict, init=False, repr=False)
    _own_maps: set[float] = field(default_factory=set, init=False, repr=False)
    _drawing: OccupancyMap | None = field(default=None, init=False, repr=False)
    _renderers: dict[PanoramaCamera, object] = field(default_factory=dict, init=False, repr=False)

    @classmethod
    def from_navigable_space(
        cls, name: str, space: NavigableSpace, coarse_config: CoarseMapConfig = CoarseMapConfig()
    ) -> World:
        """A world of a navigable grid without a mesh (e.g. a metric map of a real place)."""
        world = cls(name, None, NavigableConfig(cell_size=space.spec.cell_size), coarse_config)
        world.__dict__["space"] = space  # what the cached property would have computed
        return world

    @classmethod
    def from_metric_map(
        cls,
        name: str,
        metric: OccupancyMap,
        inflate: float = NavigableConfig().robot.radius,
        coarse_config: CoarseMapConfig = CoarseMapConfig(),
    ) -> World:
        """A 2-D world of a metric occupancy map (a ROS map, a 0/1 grid), whose obstacles grow
        by ``inflate`` [m] (default the robot's radius)."""
        space = navigable_space_of_map(metric.grid, metric.spec, inflate, source=name)
        world = cls.from_navigable_space(name, space, coarse_config)
        world.turn = metric.turn  # a turned map's poses go back to the frame it was read in
        return world

    @cached_property
    def space(self) -> NavigableSpace:
        """Navigable space on the fine grid: the navmesh's where the house has one, else cut
        out of the mesh."""
        if self.navmesh_floor is not None:
            from cmn_taichi.scene.navmesh import navigable_space_of_navmesh

            offset = (0.0, 0.0, 0.0) if self.mesh is None else tuple(self.mesh.offset)
            return navigable_space_of_navmesh(
                self.navmesh_floor, self.navigable_config.cell_size, offset
            )
        # A world without a mesh is made with its space (from_navigable_space), never computed.
        assert self.mesh is not None
        return compute_navigable_space(self.mesh, self.navigable_config)

    @cached_property
    def floor_height(self) -> float:
        """Height of the floor the robot stands on [m] (found without cutting navigable space,
        by the same rule)."""
        if self.navigable_config.floor_height is not None:
            return self.navigable_config.floor_height
        if self.mesh is None:
            return self.space.floor_height
        return floor_height_of(self.mesh)

    @cached_property
    def geodesic(self) -> GeodesicDistance:
        """Shortest-path distances over navigable space (l of SPL)."""
        return GeodesicDistance(self.space.navigable, self.space.spec)

    @cached_property
    def metric(self) -> OccupancyMap:
        """The metric occupancy map: 1 where not navigable."""
        return OccupancyMap(self.space.metric_map, self.space.spec)

    @cached_property
    def navigable_cells(self) -> np.ndarray:
        """(N, 2) (row, col) of every navigable fine cell, row-major."""
        return np.argwhere(self.space.navigable)

    @property
    def offset(self) -> tuple[float, float]:
        """Where this world's origin lies in the mesh file's frame [m]: non-zero for a house
        recentred from far away (:attr:`TriangleMesh.offset`). Positions a user gives or is
        given are in the file's frame; :meth:`to_file_frame` and :meth:`from_file_frame` move
        between the two."""
        if self.mesh is None:
            return (0.0, 0.0)
        return (float(self.mesh.offset[0]), float(self.mesh.offset[1]))

    def to_file_frame(self, x, y):
        """World point(s) in the file's frame (a turned map's: in the frame it was read in)."""
        x, y = x + self.offset[0], y + self.offset[1]
        return (x, y) if self.turn is None else self.turn.to_original(x, y)

    def from_file_frame(self, x, y):
        """Point(s) of the file's frame in this world."""
        if self.turn is not None:
            x, y = self.turn.from_original(x, y)
        return x - self.offset[0], y - self.offset[1]

    def map_in_file_frame(self, occupancy: OccupancyMap, to_file: bool = True) -> OccupancyMap:
        """``occupancy`` placed in the file's frame (or, with ``to_file=False``, from it). A
        turned world's maps stay on its axes: placed in the file's frame they carry its
        ``turn``."""
        if self.offset == (0.0, 0.0):
            placed = occupancy
        else:
            sign = 1.0 if to_file else -1.0
            moved = occupancy.spec.moved(sign * self.offset[0], sign * self.offset[1])
            placed = OccupancyMap(occupancy.grid, moved, occupancy.turn)
        if to_file and self.turn is not None:
            placed = OccupancyMap(placed.grid, placed.spec, self.turn)
        return placed

    def coarse_map(self, meters_per_cell: float) -> OccupancyMap:
        """The coarse-grid map at ``meters_per_cell`` (the paper's MPP), or the user's own map
        if one was given for it (:meth:`use_coarse_map`). An ``anchor`` of the coarse config is
        in the file's frame."""
        if meters_per_cell not in self._coarse_maps:
            config = self.coarse_config
            if (
                self.navmesh_floor is not None
                and config.method == "point"
                and config.anchor is None
            ):
                self._coarse_maps[meters_per_cell] = self._topdown_map(meters_per_cell)
                return self._coarse_maps[meters_per_cell]
            if config.anchor is not None:
                config = replace(config, anchor=self.from_file_frame(*config.anchor))
            self._coarse_maps[meters_per_cell] = coarse_grid_map(
                self.metric, meters_per_cell, self.space.navigable_bounds(), config
            )
        return self._coarse_maps[meters_per_cell]

    def _topdown_map(self, meters_per_cell: float) -> OccupancyMap:
        """The navmesh's ``get_topdown_view`` at ``meters_per_cell`` and the floor's sampling
        height, as a coarse map: occupied where not navigable, its cell centres the sample
        points, and the config's occupied border around it.

        Raises:
            CmnError: the view has no sample or no free one.
        """
        assert self.navmesh_floor is not None
        floor = self.navmesh_floor
        view, xs, zs = floor.navmesh.topdown_view(meters_per_cell, floor.height)
        if not view.any():
            raise CmnError(
                f"the navmesh's top-down view at {meters_per_cell:g} m per cell has no free "
                f"cell (sampled at y = {floor.height:.2f} m)"
            )
        b = self.coarse_config.border_cells
        grid = np.pad((~view).astype(np.uint8), b, constant_values=1)
        dx, dy, _ = (0.0, 0.0, 0.0) if self.mesh is None else self.mesh.offset
        first = (float(xs[0]) - dx, -float(zs[0]) - dy)  # the first sample, in our frame
        rows, cols = view.shape
        return OccupancyMap(grid, sample_grid_spec(first, meters_per_cell, rows, cols, b))

    def use_coarse_map(self, meters_per_cell: float, coarse_map: OccupancyMap) -> None:
        """Hand the robot ``coarse_map`` (made elsewhere, placed in the file's frame) instead of
        the one made here."""
        self._coarse_maps[meters_per_cell] = self.map_in_file_frame(coarse_map, to_file=False)
        self._own_maps.add(meters_per_cell)

    def has_own_coarse_map(self, meters_per_cell: float) -> bool:
        """Whether the coarse map at ``meters_per_cell`` was given (:meth:`use_coarse_map`)
        rather than made here."""
        return meters_per_cell in self._own_maps

    @property
    def own_coarse_map_mpps(self) -> tuple[float, ...]:
        """The cell sizes [m] of the coarse maps given (:meth:`use_coarse_map`)."""
        return tuple(sorted(self._own_maps))

    def use_drawing(self, drawing: OccupancyMap) -> None:
        """Hand the robot ``drawing``, a hand-drawn map of the house placed in the file's frame
        (Task HD); the coarse maps stay as they are."""
        self._drawing = self.map_in_file_frame(drawing, to_file=False)

    @property
    def drawing(self) -> OccupancyMap:
        """The hand-drawn map of :meth:`use_drawing`.

        Raises:
            CmnError: the world was handed none.
        """
        if self._drawing is None:
            raise CmnError(f"{self.name} has no hand-drawn map; hand it one first")
        return self._drawing

    def renderer(self, camera: PanoramaCamera = PanoramaCamera()):
        """The panorama renderer of this house for ``camera``, built on first use (it
        initialises Taichi on the CPU if nothing did before)."""
        if self.mesh is None:
            raise CmnError(f"{self.name} has no mesh to render panoramas from")
        if camera not in self._renderers:
            from cmn_taichi.runtime import ensure_taichi

            ensure_taichi()
            from cmn_taichi.render.panorama import PanoramaRenderer

            self._renderers[camera] = PanoramaRenderer(
                self.mesh, camera, floor_height=self.floor_height
            )
        return self._renderers[camera]


def load_world(
    ref: str | Path | None = None,
    up: str = "auto",
    units: str = "m",
    navigable_config: NavigableConfig = NavigableConfig(),
    coarse_config: CoarseMapConfig = CoarseMapConfig(),
    search_dirs: Sequence[Path] = (),
    navmesh: str | Path | None = None,
    find_navmesh: bool = True,
) -> World:
    """The world of a house.

    Args:
        ref: a mesh file (.glb/.gltf/.obj/.ply); or a house name, looked up as ``NAME.glb`` in
            ``search_dirs`` and then among the bundled houses, and otherwise, for a house or an
            office of the fixed generated sets (``train_00`` .. ``test_08``,
            ``office_train_00`` .. ``office_test_08``), built in memory from its seed;
            None for the default bundled house.
        up: the mesh file's up axis (see :func:`cmn_taichi.scene.loading.load_mesh`).
        units: the mesh file's length unit (m, cm or mm).
        navmesh: a Habitat ``.navmesh`` of the house, whose navigable space and top-down views
            the world then takes (see :mod:`cmn_taichi.scene.navmesh`); ``ref`` may also be a
            ``.navmesh`` alone, for a world without a mesh (maps, Task CG).
        find_navmesh: take ``NAME.navmesh`` beside a mesh file ``NAME.glb`` where one lies there
            and no ``navmesh`` is given.

    Raises:
        CmnError: no such file or house, a file cannot be read, or the navmesh does not lie
            on the mesh.
    """
    from cmn_taichi.scene.catalog import DEFAULT_HOUSE, resolve_house
    from cmn_taichi.scene.houses import is_generated
    from cmn_taichi.scene.loading import load_mesh

    ref = DEFAULT_HOUSE if ref is None else ref
    if Path(ref).suffix.lower() == NAVMESH_SUFFIX:
        if navmesh is not None:
            raise CmnError(f"{ref} is a navmesh already; give --navmesh with a mesh")
        world = World(Path(ref).stem, None, navigable_config, coarse_config)
        return _with_navmesh(world, Path(ref), "given")
    try:
        path = resolve_house(ref, search_dirs)
    except CmnError:
        if Path(ref).suffix or not is_generated(str(ref)):
            raise
        world = World(str(ref), generated_mesh(str(ref)), navigable_config, coarse_config)
        return world if navmesh is None else _with_navmesh(world, Path(navmesh), "given")
    world = World(path.stem, load_mesh(path, up=up, units=units), navigable_config, coarse_config)
    beside = path.with_suffix(NAVMESH_SUFFIX)
    if navmesh is not None:
        return _with_navmesh(world, Path(navmesh), "given")
    if find_navmesh and beside.is_file():
        return _with_navmesh(world, beside, f"found beside {path.name}")
    return world


NAVMESH_SUFFIX = ".navmesh"


def _with_navmesh(world: World, path: Path, how: str) -> World:
    """``world`` on the navmesh ``path``: its floor nearest the configured floor height (in the
    file's frame; else the largest), checked to lie on the world's mesh."""
    from cmn_taichi.scene.habitat_frame import from_habitat
    from cmn_taichi.scene.navmesh import choose_floor, read_navmesh

    navmesh = read_navmesh(path)
    height = world.navigable_config.floor_height  # our z in the file's frame is Habitat's y
    floor = choose_floor(navmesh, height)
    if world.mesh is not None:
        corners = np.concatenate([p.corners for p in navmesh.polygons])
        xy = from_habitat(corners)[:, :2] - world.mesh.offset[:2]
        (x0, y0, _), (x1, y1, _) = world.mesh.bounds
        centre = (xy.min(axis=0) + xy.max(axis=0)) / 2
        if not (x0 - 0.5 <= centre[0] <= x1 + 0.5 and y0 - 0.5 <= centre[1] <= y1 + 0.5):
            raise CmnError(
                f"navmesh {path} does not lie on mesh {world.mesh.source} (its centre "
                f"({centre[0]:.1f}, {centre[1]:.1f}) is outside the mesh's bounds; is the mesh's "
                f"--up right? it took {world.mesh.up_axis})"
            )
    world.navmesh_floor = floor
    world.navmesh_note = f"navigable space from the navmesh {path} ({how}): {floor.reason}"
    return world


def generated_mesh(name: str) -> TriangleMesh:
    """A house or office of the fixed generated sets, built in memory from its seed."""
    from cmn_taichi.scene.houses import generate_named
    from cmn_taichi.scene.loading import mesh_from_scene

    house = generate_named(name)
    return mesh_from_scene(house.scene, up="z", source=name)

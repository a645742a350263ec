"""Navigable space of a house on a fine grid: floor, obstacles at robot height, free components."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np
from scipy import ndimage

from cmn_taichi.config import MAX_GRID_CELLS, NavigableConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.scene.loading import STOREY
from cmn_taichi.scene.mesh import TriangleMesh

_SUBPIXEL_BITS = 4  # cv2 fixed-point precision for polygon corners
UPWARD = 0.7  # a face whose normal's z is above this faces up (floor, table top)


@dataclass
class NavigableSpace:
    """The fine grids derived from a mesh (all share ``spec``; True = has the property).

    Attributes:
        spec: placement of the fine grid (cell size ``NavigableConfig.cell_size``).
        floor_height: height of the floor [m].
        floor: cells covered by floor (upward faces at the floor height).
        obstacles: cells touched by geometry between the obstacle slab's bottom and top.
        free: floor cells farther than the robot radius from any obstacle.
        navigable: the largest 4-connected component of ``free``.
    """

    spec: GridSpec
    floor_height: float
    floor: np.ndarray
    obstacles: np.ndarray
    free: np.ndarray
    navigable: np.ndarray

    @property
    def metric_map(self) -> np.ndarray:
        """The metric occupancy map: uint8, 1 = occupied (not navigable), 0 = free."""
        return (~self.navigable).astype(np.uint8)

    @property
    def largest_component_fraction(self) -> float:
        """Share of the free floor that the navigable component holds."""
        return float(self.navigable.sum()) / max(int(self.free.sum()), 1)

    @cached_property
    def clearance(self) -> np.ndarray:
        """Distance, centre to centre and in cells, from each cell to the nearest cell off
        navigable space (or off the grid); 0 off navigable space."""
        return ndimage.distance_transform_edt(np.pad(self.navigable, 1))[1:-1, 1:-1]

    def navigable_bounds(self) -> tuple[float, float, float, float]:
        """World bounds (x_min, x_max, y_min, y_max) of the navigable cells [m]."""
        rows, cols = np.nonzero(self.navigable)
        cs = self.spec.cell_size
        return (
            self.spec.origin_x + cols.min() * cs,
            self.spec.origin_x + (cols.max() + 1) * cs,
            self.spec.origin_y - (rows.max() + 1) * cs,
            self.spec.origin_y - rows.min() * cs,
        )

    def is_navigable(self, x, y) -> np.ndarray:
        """Whether world point(s) (x, y) lie on navigable cells."""
        return self.spec.value_at(self.navigable, x, y, outside=False)


def compute_navigable_space(
    mesh: TriangleMesh, config: NavigableConfig = NavigableConfig()
) -> NavigableSpace:
    """Cut the navigable space out of a z-up mesh, on the floor of ``config.floor_height``, or
    without one on the house's one floor (:func:`estimate_floor_height`).

    Raises:
        CmnError: the mesh has no floor, several storeys and no floor height to choose one, a
            fine grid of more than :data:`~cmn_taichi.config.MAX_GRID_CELLS` cells, or no free
            space at robot height.
    """
    triangles = mesh.triangles().astype(np.float64)
    normal_z = mesh.face_normals()[:, 2]
    upward = normal_z > UPWARD
    floor_height = config.floor_height
    if floor_height is None:
        try:
            floor_height = estimate_floor_height(triangles, normal_z, config.robot.height)
        except CmnError as exc:
            raise CmnError(f"mesh {mesh.source or '<mesh>'}: {exc}") from None
    margin = 2 * config.cell_size
    (x_min, y_min, _), (x_max, y_max, _) = mesh.bounds.astype(np.float64)
    spec = GridSpec.covering(
        x_min - margin, x_max + margin, y_min - margin, y_max + margin, config.cell_size
    )
    if spec.rows * spec.cols > MAX_GRID_CELLS:
        raise CmnError(
            f"mesh {mesh.source or '<mesh>'}: its {x_max - x_min:.1f} x {y_max - y_min:.1f} m at "
            f"{config.cell_size:g} m cells make {spec.rows:,} x {spec.cols:,} cells, more than "
            f"the {MAX_GRID_CELLS:,} a grid may hold; use larger cells"
        )
    tol = config.floor_tolerance
    floor = rasterize_slab(triangles[upward], floor_height - tol, floor_height + tol, spec)
    obstacles = rasterize_slab(
        triangles,
        floor_height + config.obstacle_min_height,
        floor_height + config.robot.height,
        spec,
    )
    free = floor & ~dilate_disk(obstacles, config.robot.radius / config.cell_size)
    if not free.any():
        raise CmnError(
            f"mesh {mesh.source or '<mesh>'} has no free floor at robot height "
            f"(floor found at z = {floor_height:.2f} m)"
        )
    return NavigableSpace(spec, float(floor_height), floor, obstacles, free, largest_part(free))


def navigable_space_of_map(
    occupied: np.ndarray, spec: GridSpec, inflate: float, source: str = "<map>"
) -> NavigableSpace:
    """Navigable space of a metric occupancy map (e.g. a robot's SLAM map) instead of a mesh:
    the free cells farther than ``inflate`` [m] from every occupied one (the robot's radius, as
    obstacles on such maps are marked where they are; 0 where they are grown already), then the
    largest 4-connected part.

    Raises:
        CmnError: nothing is left free.
    """
    obstacles = occupied.astype(bool)
    free = ~obstacles
    if inflate > 0:
        free &= ~dilate_disk(obstacles, inflate / spec.cell_size)
    if not free.any():
        raise CmnError(f"{source} has no free cell once obstacles grow by {inflate:g} m")
    return NavigableSpace(spec, 0.0, ~obstacles, obstacles, free, largest_part(free))


def largest_part(free: np.ndarray) -> np.ndarray:
    """The largest 4-connected part of ``free`` (which holds a free cell)."""
    labels, _ = ndimage.label(free)
    sizes = np.bincount(labels.ravel())[1:]
    return labels == (1 + int(np.argmax(sizes)))


def floor_height_of(mesh: TriangleMesh) -> float:
    """The floor's height [m] of a z-up house mesh (see :func:`estimate_floor_height`)."""
    return estimate_floor_height(
        mesh.triangles().astype(np.float64),
        mesh.face_normals()[:, 2],
        NavigableConfig().robot.height,
    )


def estimate_floor_height(triangles: np.ndarray, normal_z: np.ndarray, headroom: float) -> float:
    """The floor's height [m] of a one-storey house of (F, 3, 3) triangles with normals whose
    z is ``normal_z``: the one of :func:`storey_floors`.

    Raises:
        CmnError: no floor, or several storeys (their floors' heights listed): which one is
            the robot's is for the user to say (``--floor-height``).
    """
    floors = storey_floors(triangles, normal_z, headroom)
    if len(floors) > 1:
        heights = ", ".join(f"{h:.2f}" for h in floors[:-1]) + f" and {floors[-1]:.2f}"
        raise CmnError(
            f"{len(floors)} storeys, their floors at {heights} m; choose one with --floor-height"
        )
    return floors[0]


def storey_floors(
    triangles: np.ndarray, normal_z: np.ndarray, headroom: float, bin_size: float = 0.02
) -> list[float]:
    """The floors' heights [m] of a z-up house, one per storey, lowest first.

    Candidates are the heights with at least ``headroom`` of the house above them that hold at
    least a third of the upward-facing area of the fullest one (tables, beds and wall tops hold
    less than the floor; a roof seen from outside, or the tops of walls without a floor, have
    nothing above them). The ground floor is the lowest candidate that the walls stand on:
    where they go on below it beside it (:func:`walls_go_on_below`), it is a table or a bed in
    a room without a floor. Each storey above has its floor at the lowest candidate a storey
    (:data:`~cmn_taichi.scene.loading.STOREY`) or more above the floor below it, whatever
    walls run through it.

    Raises:
        CmnError: no candidate, or none that the walls stand on.
    """
    upward = triangles[normal_z > UPWARD]
    top = float(triangles[:, :, 2].max())
    area = _areas(upward)
    z = upward[:, :, 2].mean(axis=1)
    keep = (z <= top - headroom) & (area > 0)
    area, z = area[keep], z[keep]
    if len(z) == 0:
        raise CmnError(
            f"no floor: no upward-facing surface has {headroom:g} m of the house above it (a "
            "box seen from outside, walls without a floor, or the wrong --up?)"
        )
    _, inverse = np.unique(np.floor(z / bin_size).astype(np.int64), return_inverse=True)
    area_per_bin = np.bincount(inverse, weights=area)
    candidates = [
        float(np.average(z[inverse == b], weights=area[inverse == b] + 1e-12))
        for b in np.flatnonzero(area_per_bin >= area_per_bin.max() / 3.0)
    ]
    sides = triangles[np.abs(normal_z) <= UPWARD]
    upward_z = upward[:, :, 2].mean(axis=1)

    def stood_on(height: float) -> bool:
        at = np.abs(upward_z - height) <= NavigableConfig.floor_tolerance
        return not walls_go_on_below(sides, upward[at], height)

    ground = next((h for h in candidates if stood_on(h)), None)
    if ground is None:
        raise CmnError(
            f"no floor: the walls go on below every large upward-facing surface (the lowest at "
            f"z = {candidates[0]:.2f} m: a table or a bed?), so none is the floor they stand on"
        )
    floors = [ground]
    for height in candidates:
        if height >= floors[-1] + STOREY[0]:
            floors.append(height)
    return floors


def walls_go_on_below(
    sides: np.ndarray,
    surface: np.ndarray,
    height: float,
    step: float = NavigableConfig.obstacle_min_height,
    band: float = 0.4,
) -> bool:
    """Whether the walls go on below the ``surface`` (upward-facing triangles) at ``height``
    beside it: whether more of ``sides`` (the triangles facing neither up nor down) lies in the
    ``band`` [m] from ``step`` [m] below it, away from the surface, than half of what lies in
    the band from ``step`` above it. Below a table top in a room lie the walls around it, as
    above it. Below a floor lie only what the floor covers or edges: its slab's own sides, and
    walls modelled through the slab (habitat-sim's test room: a 0.2 m slab under 114 m² of
    floor), at most :data:`WALL_REACH` from it."""
    above = _area_between(sides, height + step, height + step + band)
    beside = ~_under(surface, sides.mean(axis=1)[:, :2])
    below = _area_between(sides[beside], height - step - band, height - step)
    return below > 0.5 * above and below > 0


WALL_REACH = 0.5
"""[m] How far from a floor's edge a wall through its slab may stand (half the thickest
walls, with room to spare): geometry below a floor as near to it as this is the floor's own."""


def _under(surface: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Whether each point ``xy`` (N, 2) [m] lies under the (F, 3, 3) ``surface`` triangles, or
    within :data:`WALL_REACH` of them, seen from above (on a grid of at most 2,000 cells a side
    and at least 0.1 m cells)."""
    if len(surface) == 0 or len(xy) == 0:
        return np.zeros(len(xy), bool)
    low = surface[:, :, :2].reshape(-1, 2).min(axis=0) - 2 * WALL_REACH
    high = surface[:, :, :2].reshape(-1, 2).max(axis=0) + 2 * WALL_REACH
    cell = max(0.1, float((high - low).max()) / 2000.0)
    spec = GridSpec.covering(low[0], high[0], low[1], high[1], cell)
    flat = surface.copy()
    flat[:, :, 2] = 0.0
    footprint = dilate_disk(rasterize_slab(flat, -1.0, 1.0, spec), WALL_REACH / cell)
    return spec.value_at(footprint, xy[:, 0], xy[:, 1], outside=False)


def _areas(triangles: np.ndarray) -> np.ndarray:
    edge1 = triangles[:, 1] - triangles[:, 0]
    edge2 = triangles[:, 2] - triangles[:, 0]
    return 0.5 * np.linalg.norm(np.cross(edge1, edge2), axis=1)


def _area_between(triangles: np.ndarray, z_low: float, z_high: float) -> float:
    """The area of (F, 3, 3) ``triangles`` between heights ``z_low`` and ``z_high``, exactly:
    the share of a triangle below a height is quadratic in it from its lowest corner to its
    middle one, and from there to its highest (where it is whole)."""
    z0, z1, z2 = np.sort(triangles[:, :, 2], axis=1).T
    area = _areas(triangles)

    def below(h: float) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            rising = (h - z0) ** 2 / ((z1 - z0) * (z2 - z0))
            falling = 1.0 - (z2 - h) ** 2 / ((z2 - z1) * (z2 - z0))
        share = np.where(h <= z1, rising, falling)
        return np.where(h <= z0, 0.0, np.where(h >= z2, 1.0, share))

    return float(np.sum(area * (below(z_high) - below(z_low))))


def rasterize_slab(
    triangles: np.ndarray, z_low: float, z_high: float, spec: GridSpec
) -> np.ndarray:
    """Cells that the parts of ``triangles`` between heights ``z_low`` and ``z_high`` project onto.

    Each triangle is clipped to the slab; the top-down footprint of the clipped polygon is the
    convex hull of the triangle's corners inside the slab and its edges' crossings of the slab's
    two planes. Footprints are filled, and their outlines drawn so that vertical faces (walls,
    whose footprints are segments) mark the cells they pass through.
    """
    grid = np.zeros(spec.shape, dtype=np.uint8)
    z = triangles[:, :, 2]
    hits = (z.min(axis=1) <= z_high) & (z.max(axis=1) >= z_low)
    triangles = triangles[hits]
    if len(triangles) == 0:
        return grid.astype(bool)
    points = [triangles[:, i, :2] for i in range(3)]
    valid = [(triangles[:, i, 2] >= z_low) & (triangles[:, i, 2] <= z_high) for i in range(3)]
    for i, j in ((0, 1), (1, 2), (2, 0)):
        a, b = triangles[:, i], triangles[:, j]
        dz = b[:, 2] - a[:, 2]
        for plane in (z_low, z_high):
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (plane - a[:, 2]) / dz
            crosses = (dz != 0) & (t >= 0) & (t <= 1)
            t = np.where(crosses, t, 0.0)[:, None]
            points.append(a[:, :2] + t * (b[:, :2] - a[:, :2]))
            valid.append(crosses)
    xy = np.stack(points, axis=1)  # (F, 9, 2) world x, y
    is_valid = np.stack(valid, axis=1)
    scale = float(1 << _SUBPIXEL_BITS)
    pixel = np.empty_like(xy)
    pixel[..., 0] = (xy[..., 0] - spec.origin_x) / spec.cell_size - 0.5
    pixel[..., 1] = (spec.origin_y - xy[..., 1]) / spec.cell_size - 0.5
    fixed = np.round(pixel * scale).astype(np.int32)
    for corners, ok in zip(fixed, is_valid, strict=True):
        hull = cv2.convexHull(corners[ok])
        cv2.fillConvexPoly(grid, hull, 1, lineType=cv2.LINE_8, shift=_SUBPIXEL_BITS)
        cv2.polylines(grid, [hull], True, 1, lineType=cv2.LINE_8, shift=_SUBPIXEL_BITS)
    return grid.astype(bool)


def dilate_disk(mask: np.ndarray, radius_cells: float) -> np.ndarray:
    """Cells within ``radius_cells`` (centre to centre) of a True cell."""
    k = int(np.floor(radius_cells))
    if k <= 0:
        return mask.copy()
    offsets = np.arange(-k, k + 1)
    disk = (offsets[:, None] ** 2 + offsets[None, :] ** 2) <= radius_cells**2
    return cv2.dilate(mask.astype(np.uint8), disk.astype(np.uint8)).astype(bool)

"""Navigable space of a house on a fine grid: floor, obstacles at robot height, free components."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np
from scipy import ndimage

from cmn_taichi.config import NavigableConfig
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.scene.mesh import TriangleMesh

_SUBPIXEL_BITS = 4  # cv2 fixed-point precision for polygon corners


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
    """Cut the navigable space out of a z-up mesh.

    Raises:
        CmnError: the mesh has no floor or no free space at robot height.
    """
    triangles = mesh.triangles().astype(np.float64)
    upward = mesh.face_normals()[:, 2] > 0.7
    floor_height = config.floor_height
    if floor_height is None:
        try:
            floor_height = estimate_floor_height(
                triangles[upward], float(triangles[:, :, 2].max()), config.robot.height
            )
        except CmnError as exc:
            raise CmnError(f"mesh {mesh.source or '<mesh>'}: {exc}") from None
    margin = 2 * config.cell_size
    (x_min, y_min, _), (x_max, y_max, _) = mesh.bounds.astype(np.float64)
    spec = GridSpec.covering(
        x_min - margin, x_max + margin, y_min - margin, y_max + margin, config.cell_size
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
    triangles = mesh.triangles().astype(np.float64)
    return estimate_floor_height(
        triangles[mesh.face_normals()[:, 2] > 0.7],
        float(triangles[:, :, 2].max()),
        NavigableConfig().robot.height,
    )


def estimate_floor_height(
    upward_triangles: np.ndarray, top: float, headroom: float, bin_size: float = 0.02
) -> float:
    """The floor's height [m]: of the heights with at least ``headroom`` of the house (whose
    highest point is ``top``) above them, the lowest that holds at least a third of the
    upward-facing area of the fullest one (tables, beds and wall tops lie above the floor; a
    roof seen from outside, or the tops of walls without a floor, have nothing above them).

    Raises:
        CmnError: no upward-facing surface has that headroom.
    """
    if len(upward_triangles):
        edge1 = upward_triangles[:, 1] - upward_triangles[:, 0]
        edge2 = upward_triangles[:, 2] - upward_triangles[:, 0]
        area = 0.5 * np.linalg.norm(np.cross(edge1, edge2), axis=1)
        z = upward_triangles[:, :, 2].mean(axis=1)
        keep = (z <= top - headroom) & (area > 0)
        area, z = area[keep], z[keep]
    if len(upward_triangles) == 0 or len(z) == 0:
        raise CmnError(
            f"no floor: no upward-facing surface has {headroom:g} m of the house above it (a "
            "box seen from outside, walls without a floor, or the wrong --up?)"
        )
    _, inverse = np.unique(np.floor(z / bin_size).astype(np.int64), return_inverse=True)
    area_per_bin = np.bincount(inverse, weights=area)
    lowest = int(np.flatnonzero(area_per_bin >= area_per_bin.max() / 3.0)[0])
    in_bin = inverse == lowest
    return float(np.average(z[in_bin], weights=area[in_bin] + 1e-12))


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
